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

"""YIN against a pure tone, a loop-based eq. 2/3, librosa's yin and Praat on real speech."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gesture_synth.audio_io import load_audio
from gesture_synth.errors import ParameterError
from gesture_synth.pitch import difference_function, lag_range, yin
from gesture_synth.timing import prosody_frame_times

SR = 16000


def harmonic(f0, seconds=1.0, n_harmonics=5, sr=SR):
    """Return a harmonic complex with 1/h amplitudes [shape=(seconds·sr,)]."""
    t = np.arange(int(seconds * sr)) / sr
    return sum(np.sin(2 * np.pi * f0 * h * t) / h for h in range(1, n_harmonics + 1)) / 3


@pytest.mark.parametrize('f0', [100.0, 220.0, 137.5])
@pytest.mark.parametrize('n_harmonics', [1, 6])
def test_known_f0_within_one_percent(f0, n_harmonics):
    track = yin(harmonic(f0, n_harmonics=n_harmonics))
    assert track.voiced.all()
    assert_allclose(track.f0_hz, f0, rtol=0.01)
    assert (track.confidence > 0.9).all()


def loop_difference(x, tau, win):
    """Eq. 2 straight from its definition for one frame x."""
    return sum((x[j] - x[j + tau]) ** 2 for j in range(win))


@pytest.mark.parametrize('frame_length,hop,win', [(800, 400, 400), (600, 250, 320)])
def test_difference_function_matches_loop(rng, frame_length, hop, win):
    y = rng.standard_normal(frame_length + 3 * hop) + harmonic(180.0, 0.2)[:frame_length + 3 * hop]
    tau_max = 150
    got = difference_function(y, 4, tau_max=tau_max, frame_length=frame_length,
                              hop_length=hop, win_length=win)
    for k in range(4):
        x = y[k * hop:k * hop + frame_length]
        want = [loop_difference(x, tau, win) for tau in range(tau_max + 1)]
        assert_allclose(got[k], want, rtol=1e-9, atol=1e-9)


def test_confidence_is_eq3_by_loop(rng):
    y = harmonic(160.0, 0.3) + 0.05 * rng.standard_normal(int(0.3 * SR))
    track = yin(y)
    tau_min, tau_max = lag_range(SR, 60.0, 500.0)
    for k in (0, 3, 7):
        x = y[k * 400:k * 400 + 800]
        e = [loop_difference(x, i, 400) for i in range(tau_max + 1)]
        tau = int(track.lag[k])
        assert tau_min <= tau <= tau_max
        want = 1 - e[tau] / (sum(e[1:tau + 1]) / tau)
        assert_allclose(track.confidence[k], want, rtol=1e-9)
        assert_allclose(SR / tau, 160.0, rtol=0.02)


def test_silence_is_unvoiced():
    track = yin(np.zeros(SR))
    assert not track.voiced.any()
    assert_allclose(track.f0_hz, 0.0)
    assert_allclose(track.confidence, 0.0)


def test_noise_is_mostly_unvoiced(rng):
    assert yin(rng.standard_normal(SR)).voiced.mean() < 0.1


def test_frame_count_without_padding():
    assert len(yin(np.zeros(799)).f0_hz) == 0
    assert len(yin(np.zeros(800)).f0_hz) == 1
    assert len(yin(np.zeros(1199)).f0_hz) == 1
    assert len(yin(np.zeros(1200)).f0_hz) == 2


@pytest.mark.parametrize('kwargs,match', [
    ({'fmin': 20.0}, 'fmin >= 40'),
    ({'fmin': 300.0, 'fmax': 200.0}, 'fmin < fmax'),
    ({'threshold': 1.5}, 'threshold'),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        yin(np.zeros(SR), **kwargs)


@pytest.mark.slow
def test_against_librosa_and_praat_on_real_speech(zeggs):
    librosa = pytest.importorskip('librosa')
    parselmouth = pytest.importorskip('parselmouth')
    y, sr = load_audio(zeggs['wav'])
    ours = yin(y, sr=sr, fmin=60.0, fmax=500.0)
    times = prosody_frame_times(len(ours.f0_hz))
    ref = librosa.yin(y, fmin=60.0, fmax=500.0, sr=sr, frame_length=800, hop_length=400,
                      center=False)
    assert len(ref) == len(ours.f0_hz)
    pitch = parselmouth.Sound(y.astype(np.float64), sr).to_pitch(
        time_step=0.025, pitch_floor=60.0, pitch_ceiling=500.0)
    praat_t, praat_f0 = pitch.xs(), pitch.selected_array['frequency']
    idx = np.clip(np.rint((times - praat_t[0]) / 0.025).astype(int), 0, len(praat_t) - 1)
    aligned = np.abs(praat_t[idx] - times) <= 0.0125
    praat = np.where(aligned, praat_f0[idx], 0.0)
    voiced = ours.voiced & (praat > 0) & (ref > 0)
    assert voiced.sum() > 300
    for other in (ref, praat):
        gross = np.abs(ours.f0_hz[voiced] / other[voiced] - 1) > 0.2
        assert gross.mean() < 0.05
