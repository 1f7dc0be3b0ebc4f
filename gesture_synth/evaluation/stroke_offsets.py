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

"""When strokes fall relative to the speech's intensity peaks: median offset and spread.

Written apart from the synthesis: nothing here comes from the stroke retiming
(:mod:`gesture_synth.synthesis.beat_alignment`), whose own detectors would score their own
output. Conventions as :mod:`gesture_synth.evaluation.follow` (speech at ``sr``, angles in
radians at ``fps``).

- Strokes: peaks of the kinetic energy (:func:`~gesture_synth.evaluation.follow.kinetic_energy`,
  eq. 23) smoothed by a Gaussian of σ = :data:`SMOOTH_S`, found by ``scipy.signal.find_peaks``
  at least :data:`MIN_GAP_S` apart, rising to at least the clip's median energy, inside
  speech (:func:`~gesture_synth.evaluation.follow.pause_mask`).
- Intensity peaks: peaks of the intensity envelope
  (:func:`~gesture_synth.evaluation.follow.intensity_envelope`) at least :data:`MIN_GAP_S`
  apart and :data:`PEAK_PROMINENCE_DB` prominent, inside speech.
- Offset of a stroke: its time minus the nearest intensity peak's [s], negative when the
  stroke leads; strokes farther than :data:`MAX_OFFSET_S` from every peak are not timed to
  one and are left out.
"""

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

from gesture_synth.evaluation import follow

#: Smoothing of the kinetic energy before its peaks are taken [s].
SMOOTH_S = 0.05
#: Shortest time between two strokes, or between two intensity peaks [s].
MIN_GAP_S = 0.2
#: Smallest prominence of an intensity peak [dB].
PEAK_PROMINENCE_DB = 3.0
#: Farthest a stroke may lie from its intensity peak to count [s].
MAX_OFFSET_S = 0.5


def stroke_times(angles, fps: float, speech: np.ndarray) -> np.ndarray:
    """Return the stroke times [s]: kinetic-energy peaks in speech (module docstring)."""
    ke = gaussian_filter1d(follow.kinetic_energy(angles, fps=fps), SMOOTH_S * fps,
                           mode='nearest')
    idx, _ = find_peaks(ke, distance=max(1, int(round(MIN_GAP_S * fps))),
                        height=np.median(ke))
    return idx[speech[idx]] / fps


def intensity_peak_times(audio, sr: float, n_frames: int, fps: float,
                         speech: np.ndarray) -> np.ndarray:
    """Return the times of the prominent intensity peaks in speech [s]."""
    env = follow.intensity_envelope(audio, sr, n_frames, fps=fps)
    idx, _ = find_peaks(env, distance=max(1, int(round(MIN_GAP_S * fps))),
                        prominence=PEAK_PROMINENCE_DB)
    return idx[speech[idx]] / fps


def stroke_offsets(audio, sr: float, angles, fps: float) -> np.ndarray:
    """Return each stroke's offset to its nearest intensity peak [s], within MAX_OFFSET_S."""
    y, theta, n = follow.validate(audio, sr, angles, fps)
    speech = ~follow.pause_mask(follow.intensity_db(y, sr, n, fps=fps), fps=fps)
    strokes = stroke_times(theta, fps, speech)
    peaks = intensity_peak_times(y, sr, n, fps, speech)
    if not len(strokes) or not len(peaks):
        return np.zeros(0)
    nearest = peaks[np.argmin(np.abs(strokes[:, None] - peaks[None, :]), axis=1)]
    offsets = strokes - nearest
    return offsets[np.abs(offsets) <= MAX_OFFSET_S]


def offset_summary(offsets) -> dict:
    """Return the median, the interquartile range and the count of offsets [s]."""
    x = np.asarray(offsets, dtype=float)
    if not len(x):
        return {'median_s': float('nan'), 'iqr_s': float('nan'), 'n': 0}
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    return {'median_s': float(med), 'iqr_s': float(q3 - q1), 'n': int(len(x))}
