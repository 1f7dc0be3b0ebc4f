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

"""Strokes moved onto the prosodic peaks: known-answer beats and the warp's constraints."""

import numpy as np

import pytest

from gesture_synth.audio import prosody
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.timing import frame_centres_s, WORKING_SR
from gesture_synth.synthesis.beat_alignment import (align_strokes, beat_anchors, local_peaks,
                                                    MAX_RATE, motion_beats, prosodic_peaks,
                                                    reach_s, StrokeAligner)

FPS, HOP = 30.0, 0.025


def strokes_at(times, duration_s):
    """Motion whose speed peaks at ``times``: a smooth step per stroke on 12 channels."""
    t = np.arange(int(duration_s * FPS)) / FPS
    x = sum(np.tanh((t - c) / 0.06) for c in times)
    return np.repeat(0.2 * x[:, None], 12, axis=1)


def intensity_peaks_at(times, duration_s):
    """Eq. 1-like intensity (natural log) with 10 dB syllable peaks at ``times``."""
    t = frame_centres_s(np.arange(int(duration_s / HOP)))
    return -8.0 + sum(2.3 * np.exp(-0.5 * ((t - c) / 0.04) ** 2) for c in times)


def test_peaks_and_beats_are_found_where_they_are():
    peaks = [0.5, 1.3, 2.2, 3.0]
    np.testing.assert_allclose(prosodic_peaks(intensity_peaks_at(peaks, 3.5)), peaks,
                               atol=HOP)
    np.testing.assert_allclose(motion_beats(strokes_at(peaks, 3.5), FPS), peaks,
                               atol=1.5 / FPS)


def test_a_peak_of_the_speech_is_timed_where_the_sound_peaks():
    # eq. 1 on real samples (a 200 Hz tone swelling at known times): a frame's time is its
    # window's centre, k·hop + 25 ms; (k + 0.5)·hop put every peak 12.5 ms early
    sr = WORKING_SR
    t = np.arange(int(3.0 * sr)) / sr
    swells = [0.512, 1.237, 2.081]
    y = sum(np.exp(-0.5 * ((t - c) / 0.03) ** 2) for c in swells) * np.sin(2 * np.pi * 200 * t)
    frames = prosody.extract_frames(0.5 * y + 1e-4 * np.sin(2 * np.pi * 97 * t), sr=sr)
    got = prosodic_peaks(frames.intensity)
    assert len(got) == len(swells)
    np.testing.assert_allclose(got, swells, atol=HOP / 2 + 1e-9)
    np.testing.assert_allclose(frame_centres_s(np.arange(3)), frames.time_s[:3], atol=1e-12)


def test_strokes_move_onto_the_peaks():
    speech = [0.6, 1.4, 2.3, 3.1]
    motion = [0.7, 1.5, 2.2, 3.2]               # each stroke 0.1 s off its syllable
    planned = strokes_at(motion, 4.0)
    aligned = align_strokes(planned, FPS, intensity_peaks_at(speech, 4.0))
    np.testing.assert_allclose(motion_beats(aligned, FPS), speech, atol=1.5 / FPS)
    np.testing.assert_allclose(aligned[[0, -1]], planned[[0, -1]])        # same length
    lo, hi = planned.min(axis=0), planned.max(axis=0)
    assert np.all(aligned >= lo - 1e-12) and np.all(aligned <= hi + 1e-12)


def test_far_strokes_stay_and_the_warp_keeps_its_rate_bounds(rng):
    beats = np.sort(rng.uniform(0.2, 9.8, 25))
    peaks = np.sort(rng.uniform(0.2, 9.8, 30))
    out, src = beat_anchors(beats, peaks, 10.0)
    assert out[0] == src[0] == 0 and out[-1] == src[-1]      # back on real time at the end
    assert np.all(np.diff(out) > 0) and len(out) > 3
    rate = np.diff(src) / np.diff(out)
    assert np.all(rate >= 1 / MAX_RATE - 1e-12) and np.all(rate <= MAX_RATE + 1e-12)
    anchors = [(o, u) for o, u in zip(out, src) if o in set(peaks)]
    assert anchors and all(u in set(beats) for _, u in anchors)
    assert np.all(np.abs(out - src) <= 0.25 + 1e-12)
    # a stroke with no syllable within reach is not moved
    out, src = beat_anchors([1.0], [2.0], 3.0)
    np.testing.assert_array_equal(out, [0.0])


def test_no_peaks_leaves_the_motion_as_planned():
    planned = strokes_at([0.5, 1.5], 2.0)
    flat = np.full(80, -8.0)
    np.testing.assert_allclose(align_strokes(planned, FPS, flat), planned)


def test_local_peaks_by_brute_force(rng):
    x = rng.standard_normal(200).cumsum()
    got = local_peaks(x, 5, 1.0)
    want = [p for p in range(1, 199)
            if x[p] > x[max(0, p - 5):p].max() and x[p] >= x[p + 1:p + 6].max()
            and x[p] - max(x[max(0, p - 5):p].min(), x[p + 1:p + 6].min()) >= 1.0]
    np.testing.assert_array_equal(got, want)


def test_a_shift_is_taken_up_within_the_reach():
    # one stroke 0.2 s late: outside its reach before and after, the motion is as planned
    planned = strokes_at([2.2], 5.0)
    aligned = align_strokes(planned, FPS, intensity_peaks_at([2.0], 5.0))
    np.testing.assert_allclose(motion_beats(aligned, FPS), [2.0], atol=1.5 / FPS)
    t = np.arange(len(planned)) / FPS
    far = np.abs(t - 2.0) > reach_s() + 1 / FPS
    np.testing.assert_array_equal(aligned[far], planned[far])


def random_take(rng, duration_s):
    """Noisy strokes and syllables, each stroke up to 0.3 s from a syllable."""
    t = np.arange(int(duration_s * FPS)) / FPS
    strokes = np.sort(rng.uniform(0.3, duration_s - 0.3, int(1.3 * duration_s)))
    x = sum(np.tanh((t - c) / 0.06) * rng.uniform(0.5, 1.5) for c in strokes)
    x = 0.2 * x[:, None] + 0.01 * rng.standard_normal((len(t), 4)).cumsum(axis=0)
    syl = strokes + rng.uniform(-0.3, 0.3, len(strokes))
    ti = (np.arange(int(duration_s / HOP)) + 0.5) * HOP
    intensity = -8.0 + sum(2.3 * np.exp(-0.5 * ((ti - c) / 0.04) ** 2) for c in syl)
    return t, x, intensity + 0.05 * rng.standard_normal(len(ti))


def stream_randomly(aligner, t, x, intensity, rng) -> list:
    """Push motion and intensity through ``aligner`` in random chunks, each on its own."""
    parts, i, j = [], 0, 0
    while i < len(x):
        b = int(rng.integers(0, 40))
        aligner.push_intensity(intensity[j:j + b])
        j += b
        a = int(rng.integers(0, 25))
        parts.append(aligner.push(Trajectory(list('abcd'), t[i:i + a], x[i:i + a])))
        i += a
    aligner.push_intensity(intensity[j:])
    parts.append(aligner.flush())
    return parts


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_streamed_alignment_equals_the_whole_signal_for_any_chunking(seed):
    # oracle: align_strokes on the whole signal; the stream (20 s, past the aligner's
    # memory) is cut at random, motion and intensity independently
    rng = np.random.default_rng(seed)
    t, x, intensity = random_take(rng, 20.0)
    want = align_strokes(x, FPS, intensity)
    assert np.abs(want - x).max() > 0.1                  # something was moved
    for _ in range(3):
        parts = stream_randomly(StrokeAligner(FPS), t, x, intensity, rng)
        got = np.concatenate([p.positions for p in parts])
        np.testing.assert_array_equal(np.concatenate([p.times for p in parts]), t)
        np.testing.assert_array_equal(got, want)


def reference_warp_at(t, anchors, start=(0.0, 0.0), *, reach):
    """Return warp_at as it was before it was vectorised: a mask per anchor."""
    from gesture_synth.synthesis.beat_alignment import _approach, _ramp
    t = np.asarray(t, dtype=float)
    S = np.array([start[0]] + [a[0] for a in anchors])
    M = np.array([start[1]] + [a[1] for a in anchors])
    k = np.clip(np.searchsorted(S, t, side='right') - 1, 0, len(S) - 1)
    u = np.empty(len(t))
    for j in np.unique(k):
        sel = k == j
        u[sel] = _ramp(S[j], M[j], t[sel], reach)
        if j + 1 < len(S):
            p, q = _approach((S[j], M[j]), S[j + 1], reach)
            on = sel & (t >= p)
            u[on] = q + (t[on] - p) * (M[j + 1] - q) / (S[j + 1] - p)
    return u


def test_vectorised_warp_is_bit_identical_to_the_masked_loop(rng):
    from gesture_synth.synthesis.beat_alignment import accept_anchors, warp_at
    for trial in range(20):
        s = np.cumsum(rng.uniform(0.05, 1.5, int(rng.integers(0, 12))))
        pairs = list(zip(s, s + rng.normal(scale=0.1, size=len(s))))
        if trial % 3 == 0 and pairs:
            pairs[0] = (pairs[0][0], pairs[0][0])           # an anchor on real time
        start = (0.0, 0.0) if trial % 2 else (0.3, 0.25)
        anchors = accept_anchors(pairs, start, reach=0.4) if trial % 4 else pairs
        t = np.sort(rng.uniform(start[0], (s[-1] if len(s) else 1.0) + 1.0, 300))
        t = np.concatenate([t, s])                         # on the anchors themselves
        np.testing.assert_array_equal(warp_at(t, anchors, start, reach=0.4),
                                      reference_warp_at(t, anchors, start, reach=0.4))


def reference_stroke_indices(speed, fps):
    """Return stroke_indices as it was before its medians were vectorised: one a candidate."""
    from gesture_synth.motion.beats import MIN_BEAT_GAP_S, SPEED_WINDOW_S, STROKE_PROMINENCE
    window = max(1, int(round(SPEED_WINDOW_S * fps)))

    def threshold(cand):
        return np.array([STROKE_PROMINENCE * np.median(speed[max(0, p - window + 1):p + 1])
                         for p in cand]) + 1e-9
    return local_peaks(speed, int(round(MIN_BEAT_GAP_S * fps)), threshold)


@pytest.mark.parametrize('n', [3, 20, 90, 2000])
def test_vectorised_stroke_thresholds_are_the_per_candidate_medians(rng, n):
    from gesture_synth.motion.beats import stroke_indices
    speed = np.abs(rng.normal(size=n)).cumsum() % 3.0        # many peaks, ties rare
    speed[n // 3:n // 3 + 5] = 1.0                           # a plateau
    np.testing.assert_array_equal(stroke_indices(speed, FPS),
                                  reference_stroke_indices(speed, FPS))
