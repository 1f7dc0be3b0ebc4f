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

"""Within-speech scores: interior speech, pooled r, strokes against intensity peaks (issue 20).

Every reference is computed here by brute force (loops, scipy.stats), not by the module.
"""

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy import stats

from gesture_synth.evaluation import follow as mf

SR = 16000
FPS = 30.0


def test_interior_speech_is_every_frame_half_a_second_from_any_pause(rng):
    pauses = np.zeros(300, dtype=bool)
    for a, b in ((0, 20), (100, 140), (200, 216), (290, 300)):
        pauses[a:b] = True
    pauses |= rng.random(300) < 0.01                # a few scattered pause frames too
    inside = mf.interior_speech(pauses, fps=FPS)
    margin = 0.5 * FPS
    for k in range(300):                            # brute force: every pair of frames
        far = all(abs(k - p) >= margin for p in range(300) if pauses[p])
        assert inside[k] == far, k
    assert not np.any(inside & pauses)
    assert mf.interior_speech(np.zeros(50, dtype=bool), fps=FPS).all()


def test_pooled_r_zscores_each_series_before_joining(rng):
    x1 = rng.normal(size=200)
    y1 = x1 + rng.normal(size=200)
    x2 = 40.0 + 3.0 * rng.normal(size=150)        # another level and spread: another fold
    y2 = -5.0 + 0.1 * (x2 - 40.0) + rng.normal(size=150)
    ref = stats.pearsonr(np.concatenate([stats.zscore(x1), stats.zscore(x2)]),
                         np.concatenate([stats.zscore(y1), stats.zscore(y2)]))[0]
    assert mf.pooled_correlation([(x1, y1), (x2, y2)]) == pytest.approx(ref, abs=1e-12)
    # a constant or too short pair is left out; nothing left is NaN
    assert mf.pooled_correlation([(x1, y1), (np.ones(9), y1[:9]), (x2[:2], y2[:2])]) == \
        pytest.approx(stats.pearsonr(x1, y1)[0], abs=1e-12)
    assert np.isnan(mf.pooled_correlation([(np.ones(9), np.arange(9.0))]))


def _beats(peaks_s, duration_s, *, base=0.05, depth=0.3):
    """Return a tone that never pauses, louder at each peak time (bumps of σ = 40 ms)."""
    t = np.arange(int(duration_s * SR)) / SR
    amp = base + depth * sum(np.exp(-0.5 * ((t - p) / 0.04) ** 2) for p in peaks_s)
    return amp * np.sin(2 * np.pi * 200 * t)


def _strokes(times_s, duration_s):
    """Return one joint whose speed has a bump (σ = 50 ms) at each time, one still [rad]."""
    t = np.arange(int(duration_s * FPS)) / FPS
    speed = sum(np.exp(-0.5 * ((t - s) / 0.05) ** 2) for s in times_s) * 3.0   # rad/s
    angle = np.cumsum(speed) / FPS
    out = np.zeros((len(t), 2, 3))
    out[:, 0, 0] = angle
    return out


@pytest.mark.parametrize('lead_s', [0.05, 0.0, -0.2])
def test_strokes_a_fixed_time_from_each_peak_give_that_offset(lead_s):
    peaks = np.arange(1.0, 11.0, 0.7)
    scores = mf.stroke_alignment(_beats(peaks, 12.0), SR, _strokes(peaks - lead_s, 12.0), FPS)
    assert scores['n_strokes'] == len(peaks)
    # frame grid (1/30 s) and the envelopes' smoothing move each time by a frame at most
    assert scores['stroke_offset_median_s'] == pytest.approx(-lead_s, abs=1.01 / FPS)
    assert scores['stroke_offset_iqr_s'] <= 1.01 / FPS
    assert scores['strokes_on_peak'] == (1.0 if abs(lead_s) < 0.1 else 0.0)
    # chance: the share of speech frames within 0.1 s of a peak, counted frame by frame
    n = int(12.0 * FPS)
    found = mf.intensity_peak_frames(mf.intensity_envelope(_beats(peaks, 12.0), SR, n, fps=FPS),
                                     np.ones(n, dtype=bool), fps=FPS) / FPS
    assert_allclose(found, peaks, atol=1.01 / FPS)
    near = [min(abs(k / FPS - p) for p in found) <= 0.1 + 1e-9 for k in range(n)]
    assert scores['strokes_on_peak_chance'] == pytest.approx(np.mean(near))


def test_no_strokes_in_a_still_motion_and_interior_r_is_nan():
    peaks = np.arange(1.0, 5.0, 0.7)
    still = np.zeros((int(6 * FPS), 2, 3))
    scores = mf.evaluate_follow(_beats(peaks, 6.0), SR, still, FPS)
    assert scores['n_strokes'] == 0 and np.isnan(scores['stroke_offset_median_s'])
    assert np.isnan(scores['interior_logke_r'])
    assert scores['interior_fraction'] == 1.0            # the tone never pauses


def test_interior_r_ignores_what_happens_near_pauses(rng):
    """Moving only in speech lifts the whole-clip r; inside speech it is what it is."""
    spans = [(0.5, 3.5), (4.5, 7.5), (8.5, 12.0)]
    t = np.arange(int(12 * SR)) / SR
    on = np.zeros_like(t, dtype=bool)
    for a, b in spans:
        on |= (t >= a) & (t < b)
    audio = 0.3 * np.sin(2 * np.pi * 220 * t) * on * (1.0 + 0.5 * np.sin(2 * np.pi * 0.7 * t))
    tm = np.arange(int(12 * FPS)) / FPS
    gate = np.zeros_like(tm)
    for a, b in spans:
        gate[(tm >= a) & (tm < b)] = 1.0
    # in speech a circle at a random speed unrelated to the level; still in the pauses
    speed = gate * (1.0 + 0.5 * rng.random(len(tm)))
    phase = 2 * np.pi * 1.3 * tm
    angles = np.zeros((len(tm), 1, 3))
    angles[:, 0, 0] = np.cumsum(speed * np.cos(phase)) / FPS
    angles[:, 0, 1] = np.cumsum(speed * np.sin(phase)) / FPS
    scores = mf.evaluate_follow(audio, SR, angles, FPS)
    assert scores['intensity_logke_r'] > 0.5
    assert abs(scores['interior_logke_r']) < 0.3
    env, log_ke = mf.interior_series(audio, SR, angles, FPS)
    assert len(env) == pytest.approx(scores['interior_fraction'] * len(tm))
    assert scores['interior_logke_r'] == pytest.approx(stats.pearsonr(env, log_ke)[0])
