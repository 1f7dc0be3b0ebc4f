# Copyright 2026 gesture_synth maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The live chain's row FFTs give exactly what numpy.fft gives (audio.fft)."""

import numpy as np
import pytest

from gesture_synth.audio import fft


@pytest.mark.parametrize('shape', [(2, 800), (1, 1024), (3, 2048), (2, 801), (1, 7), (4,)])
def test_rfft_rows_is_numpys_rfft_to_the_bit(shape):
    x = np.random.default_rng(sum(shape)).standard_normal(shape)
    want = np.fft.rfft(x, axis=-1)
    got = fft.rfft_rows(x)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want)


@pytest.mark.parametrize('rows,n', [(1, 800), (2, 800), (1, 1024), (3, 801), (1, 6)])
def test_irfft_rows_is_numpys_irfft_to_the_bit(rows, n):
    rng = np.random.default_rng(n + rows)
    spec = rng.standard_normal((rows, n // 2 + 1)) + 1j * rng.standard_normal(
        (rows, n // 2 + 1))
    want = np.fft.irfft(spec, n)
    got = fft.irfft_rows(spec, n)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want)


def test_zero_padded_rows_as_yin_and_rhythm_use_them():
    padded = np.zeros((2, 800))
    padded[:, :400] = np.random.default_rng(0).standard_normal((2, 400))
    assert np.array_equal(fft.rfft_rows(padded), np.fft.rfft(padded, axis=1))
    cross = fft.rfft_rows(padded)[:1] * np.conj(fft.rfft_rows(padded)[1:])
    assert np.array_equal(fft.irfft_rows(cross, 800), np.fft.irfft(cross, 800))


def test_numpy_2_takes_the_ufuncs():
    if int(np.__version__.split('.')[0]) >= 2:
        assert fft._UFUNCS


def test_other_dtypes_are_numpys_own():
    x = np.random.default_rng(1).standard_normal((2, 64)).astype(np.float32)
    want = np.fft.rfft(x, axis=-1)
    got = fft.rfft_rows(x)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    spec = want.astype(np.complex64)
    assert np.array_equal(fft.irfft_rows(spec, 64), np.fft.irfft(spec, 64))
