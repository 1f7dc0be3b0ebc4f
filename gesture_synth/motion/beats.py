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

"""The beats the stroke retiming pairs: strokes of the motion, prominent peaks of the speech.

Strokes are the peaks of the joint speed, prosodic peaks those of eq. 1's intensity (the
syllable nuclei). Both are local (a peak depends on a window of the signal around it), so
that the live timing finds on a window of the stream what the utterance timing finds on
the whole. The retiming (:mod:`gesture_synth.synthesis.beat_alignment`) moves strokes onto
peaks; training (:mod:`gesture_synth.model.speaker_timing`) measures where the speaker's own
strokes fall relative to them, with the same detectors.
"""

import numpy as np

from gesture_synth.timing import frame_centres_s, HOP_S, WORKING_SR

#: Farthest a stroke is moved to meet a prosodic peak [s].
MAX_SHIFT_S = 0.25
#: Shortest time between two prosodic peaks, or between two strokes [s].
MIN_BEAT_GAP_S = 0.2
#: Smallest prominence of a prosodic peak: 3 dB in eq. 1's natural-log units.
PEAK_PROMINENCE = 0.3 * np.log(10.0)
#: Trailing window of the joint-speed median that sets a stroke's prominence threshold [s].
SPEED_WINDOW_S = 10.0
#: A stroke's speed peak must rise this share of that median above its surroundings.
STROKE_PROMINENCE = 0.25


def _smooth3(x: np.ndarray) -> np.ndarray:
    """Three-tap moving mean with the edges held, elementwise (the same on any window)."""
    if len(x) < 2:
        return x.copy()
    pad = np.concatenate([x[:1], x, x[-1:]])
    return (pad[:-2] + pad[1:-1] + pad[2:]) / 3.0


def local_peaks(x: np.ndarray, gap: int, threshold) -> np.ndarray:
    """Return the indices of the peaks of ``x``: highest within ``gap`` samples, prominent enough.

    p (not an end sample) is a peak if x[p] exceeds every sample of the ``gap`` before it
    and is at least every sample of the ``gap`` after it, and x[p] − max(min before, min
    after), both within that window, is at least ``threshold`` (a number, or a callable of
    the candidate indices giving one each). The result at p depends on x[p − gap .. p + gap]
    only, which lets the live timing find the same peaks on a window of the stream.
    """
    x = np.asarray(x, dtype=float)
    n, gap = len(x), max(1, int(gap))
    if n < 3:
        return np.zeros(0, dtype=int)
    lo_pad, hi_pad = np.full(gap, np.inf), np.full(gap, -np.inf)
    win = np.lib.stride_tricks.sliding_window_view
    before_max = win(np.concatenate([hi_pad, x]), gap)[:n].max(axis=1)
    after_max = win(np.concatenate([x, hi_pad]), gap)[1:n + 1].max(axis=1)
    cand = np.flatnonzero((x > before_max) & (x >= after_max))
    cand = cand[(cand > 0) & (cand < n - 1)]
    if not len(cand):
        return cand
    before_min = win(np.concatenate([lo_pad, x]), gap)[cand].min(axis=1)
    after_min = win(np.concatenate([x, lo_pad]), gap)[cand + 1].min(axis=1)
    prominence = x[cand] - np.maximum(before_min, after_min)
    limit = threshold(cand) if callable(threshold) else threshold
    return cand[prominence >= limit]


def prosodic_peak_frames(intensity: np.ndarray, *, hop_s: float = HOP_S) -> np.ndarray:
    """Return the frame indices of the prominent intensity peaks (see :func:`local_peaks`)."""
    x = _smooth3(np.asarray(intensity, dtype=float))
    return local_peaks(x, int(round(MIN_BEAT_GAP_S / hop_s)), PEAK_PROMINENCE)


def prosodic_peaks(intensity: np.ndarray, *, hop_s: float = HOP_S) -> np.ndarray:
    """Return the times of the prominent intensity peaks [s] (their frames' window centres).

    Parameters
    ----------
    intensity : np.ndarray [shape=(n_frames,)]
        Eq. 1 per 25 ms frame. Peaks in pauses are harmless: the rest stage holds the
        motion there.
    """
    return frame_times(prosodic_peak_frames(intensity, hop_s=hop_s), hop_s=hop_s)


def frame_times(frames, *, hop_s: float = HOP_S) -> np.ndarray:
    """Return the times [s] of intensity frames ``frames`` (indices): their windows' centres."""
    return frame_centres_s(frames, hop_length=int(round(hop_s * WORKING_SR)))


def joint_speed(positions: np.ndarray, fps: float) -> np.ndarray:
    """Smoothed joint speed between consecutive samples [rad/s], row by row."""
    d = np.diff(np.asarray(positions, dtype=float), axis=0)
    sq = np.zeros(len(d))
    for j in range(d.shape[1]):           # one column at a time: the same sum on any window
        sq += d[:, j] * d[:, j]
    return _smooth3(np.sqrt(sq) * fps)


def stroke_indices(speed: np.ndarray, fps: float) -> np.ndarray:
    """Return the indices of the strokes in a smoothed joint-speed series."""
    window = max(1, int(round(SPEED_WINDOW_S * fps)))

    def threshold(cand):        # the median of the window up to each candidate, all at once
        med = np.empty(len(cand))
        full = cand >= window - 1
        if full.any():
            rows = np.lib.stride_tricks.sliding_window_view(speed, window)
            med[full] = np.median(rows[cand[full] - window + 1], axis=1)
        for i in np.flatnonzero(~full):                 # the first window - 1 samples
            med[i] = np.median(speed[:cand[i] + 1])
        return STROKE_PROMINENCE * med + 1e-9
    return local_peaks(speed, int(round(MIN_BEAT_GAP_S * fps)), threshold)


def motion_beats(positions: np.ndarray, fps: float) -> np.ndarray:
    """Return the times of the strokes (peaks of the joint speed) of a trajectory [s]."""
    x = np.asarray(positions, dtype=float)
    if len(x) < 3:
        return np.zeros(0)
    return (stroke_indices(joint_speed(x, fps), fps) + 0.5) / fps
