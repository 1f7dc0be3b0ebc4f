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

"""Real FFTs along the rows of a 2-D array, without ``numpy.fft``'s per-call wrapper.

The live chain transforms a few short rows per 25 ms frame (YIN's two hop-long blocks and
its cross-correlation, the rhythm vector of a span at each unit selection). At those sizes
``np.fft.rfft`` / ``np.fft.irfft`` spend two thirds of their time in the Python wrapper
around the transform (~23 µs a call, the pocketfft ufunc alone ~7 µs on an 800-point row;
bench_streaming, issue 22). These call numpy's own pocketfft ufuncs directly, with the
arguments the wrapper gives them, so the result is the same to the bit; where a numpy
lacks them (before 2.0) they are ``np.fft`` itself.
"""

import numpy as np

try:                                    # numpy >= 2.0: the ufuncs behind np.fft
    from numpy.fft import _pocketfft_umath as _pfu
    _UFUNCS = all(hasattr(_pfu, f) for f in ('rfft_n_even', 'rfft_n_odd', 'irfft'))
except ImportError:                     # pragma: no cover (numpy 1.x)
    _pfu, _UFUNCS = None, False

_AXES = [(-1,), (), (-1,)]


def rfft_rows(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Return ``np.fft.rfft(x, axis=-1)`` of float64 rows [shape=(..., n // 2 + 1)].

    Written into ``out`` (complex128, C order) if given. Another dtype goes to
    ``np.fft.rfft`` itself (numpy 2 transforms float32 in float32).
    """
    if not _UFUNCS or x.dtype != np.float64:
        return _into(np.fft.rfft(x, axis=-1), out)
    n = x.shape[-1]
    if out is None:
        out = np.empty(x.shape[:-1] + (n // 2 + 1,), dtype=np.complex128)
    ufunc = _pfu.rfft_n_even if n % 2 == 0 else _pfu.rfft_n_odd
    return ufunc(x, 1, axes=_AXES, out=out)


def irfft_rows(spec: np.ndarray, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """Return ``np.fft.irfft(spec, n, axis=-1)`` of complex128 rows [shape=(..., n)].

    Written into ``out`` (float64, C order) if given. Another dtype goes to
    ``np.fft.irfft`` itself.
    """
    if not _UFUNCS or spec.dtype != np.complex128:
        return _into(np.fft.irfft(spec, n, axis=-1), out)
    if out is None:
        out = np.empty(spec.shape[:-1] + (int(n),), dtype=np.float64)
    return _pfu.irfft(spec, 1.0 / n, axes=_AXES, out=out)


def _into(result: np.ndarray, out: np.ndarray | None) -> np.ndarray:
    """Return result, copied into out if one is given."""
    if out is None:
        return result
    out[...] = result
    return out
