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

"""Strokes on the speech's beats: a constrained time warp after unit selection.

Goes beyond the paper, whose unit selection matches a phrase's *speech* rhythm (eq. 20) but
leaves where its strokes fall to chance. Here the kinematic beats of the synthesized motion
(peaks of the joint speed: the strokes) are moved onto the prosodic peaks of the speech
under them (peaks of eq. 1's intensity: the syllable nuclei), by a monotone piecewise-linear
retiming of the motion:

* anchors pair each motion beat with the nearest prosodic peak within
  :data:`MAX_SHIFT_S`, one to one and in order;
* between anchors the motion plays at a constant rate kept within
  [1 / :data:`MAX_RATE`, :data:`MAX_RATE`] of real time (an anchor that would need more is
  dropped), so a phrase keeps its shape and its speed changes by at most that factor;
* the first and last sample stay where they are, so the motion keeps its length.

Only the timing changes: every output pose is a pose of the planned motion, so joint ranges
are kept, and the speed is bounded by MAX_RATE times the planned speed (the synthesizer's
slew limit is applied after the warp).
"""

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.signal import find_peaks

from gesture_synth.timing import HOP_S

#: Farthest a stroke is moved to meet a prosodic peak [s].
MAX_SHIFT_S = 0.25
#: Largest speed-up (and, inverted, slow-down) of the motion between two anchors.
MAX_RATE = 1.5
#: Shortest time between two prosodic peaks, or between two strokes [s].
MIN_BEAT_GAP_S = 0.2
#: Smallest prominence of a prosodic peak: 3 dB in eq. 1's natural-log units.
PEAK_PROMINENCE = 0.3 * np.log(10.0)


def prosodic_peaks(intensity: np.ndarray, *, hop_s: float = HOP_S) -> np.ndarray:
    """Return the times of the prominent intensity peaks [s] (frame centres).

    Parameters
    ----------
    intensity : np.ndarray [shape=(n_frames,)]
        Eq. 1 per 25 ms frame. Peaks in pauses are harmless: the rest stage holds the
        motion there.
    """
    x = uniform_filter1d(np.asarray(intensity, dtype=float), 3, mode='nearest')
    peaks, _ = find_peaks(x, prominence=PEAK_PROMINENCE,
                          distance=max(1, int(round(MIN_BEAT_GAP_S / hop_s))))
    return (peaks + 0.5) * hop_s


def motion_beats(positions: np.ndarray, fps: float) -> np.ndarray:
    """Return the times of the strokes (peaks of the joint speed) of a trajectory [s]."""
    x = np.asarray(positions, dtype=float)
    if len(x) < 3:
        return np.zeros(0)
    speed = np.linalg.norm(np.diff(x, axis=0), axis=1) * fps
    speed = uniform_filter1d(speed, 3, mode='nearest')
    prominence = 0.25 * float(np.median(speed)) + 1e-9
    peaks, _ = find_peaks(speed, prominence=prominence,
                          distance=max(1, int(round(MIN_BEAT_GAP_S * fps))))
    return (peaks + 0.5) / fps


def beat_anchors(beats_s: np.ndarray, peaks_s: np.ndarray, duration_s: float, *,
                 max_shift_s: float = MAX_SHIFT_S, max_rate: float = MAX_RATE) -> tuple:
    """Pair strokes with prosodic peaks into the anchors of a monotone time warp.

    Returns
    -------
    (out_s, src_s) : tuple of np.ndarray
        Output times (where a stroke will fall) and source times (where it is in the
        planned motion), including the fixed end points (0, 0) and (duration, duration);
        both strictly increasing, with every slope in [1 / max_rate, max_rate].
    """
    beats = np.asarray(beats_s, dtype=float)
    peaks = np.asarray(peaks_s, dtype=float)
    pairs = {}
    if peaks.size:
        for m in beats:
            i = int(np.argmin(np.abs(peaks - m)))
            if abs(peaks[i] - m) <= max_shift_s and (
                    i not in pairs or abs(peaks[i] - m) < abs(peaks[i] - pairs[i])):
                pairs[i] = m
    out, src = [0.0], [0.0]
    for i in sorted(pairs):
        s, m = float(peaks[i]), float(pairs[i])
        if _slope_ok(out[-1], src[-1], s, m, max_rate) and s < duration_s and m < duration_s:
            out.append(s)
            src.append(m)
    while len(out) > 1 and not _slope_ok(out[-1], src[-1], duration_s, duration_s, max_rate):
        out.pop()
        src.pop()
    out.append(float(duration_s))
    src.append(float(duration_s))
    return np.array(out), np.array(src)


def _slope_ok(t0: float, u0: float, t1: float, u1: float, max_rate: float) -> bool:
    """Whether the warp segment (t0, u0)–(t1, u1) plays between 1/max_rate and max_rate."""
    if t1 <= t0 or u1 <= u0:
        return False
    rate = (u1 - u0) / (t1 - t0)
    return 1.0 / max_rate <= rate <= max_rate


def retime(positions: np.ndarray, fps: float, out_s: np.ndarray,
           src_s: np.ndarray) -> np.ndarray:
    """Resample a trajectory so that source time ``src_s[i]`` plays at ``out_s[i]``."""
    x = np.asarray(positions, dtype=float)
    t = np.arange(len(x)) / fps
    u = np.interp(t, out_s, src_s)
    return np.stack([np.interp(u, t, x[:, j]) for j in range(x.shape[1])], axis=1)


def align_strokes(positions: np.ndarray, fps: float, intensity: np.ndarray, *,
                  hop_s: float = HOP_S) -> np.ndarray:
    """Retime a planned trajectory so that its strokes fall on the prosodic peaks."""
    x = np.asarray(positions, dtype=float)
    if len(x) < 3:
        return x.copy()
    duration = (len(x) - 1) / fps
    out_s, src_s = beat_anchors(motion_beats(x, fps),
                                prosodic_peaks(intensity, hop_s=hop_s), duration)
    return retime(x, fps, out_s, src_s)
