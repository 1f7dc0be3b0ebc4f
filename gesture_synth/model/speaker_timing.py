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

"""The training speaker's timing, measured at training: stroke offsets and pause energy.

Not in the paper. The two rules after unit selection reproduce these instead of idealising
the speaker (issue 20: the retiming put strokes on intensity peaks at lag 0 with an IQR of
0.07 s where the ZEGGS speaker leads them with an IQR of 0.19 s; the rest stage left 0.07
of the speech's kinetic energy in pauses where the speaker keeps 0.20):

- **Stroke offsets**: each training stroke's time minus its nearest prosodic peak's, for
  strokes within :data:`~gesture_synth.synthesis.beat_alignment.MAX_SHIFT_S` of one, found
  by the retiming's own detectors (the rule acts on what they find). Kept as quantiles at
  :data:`LEVELS`: the retiming aims a planned stroke at the quantile of its rank.
- **Pause ÷ speech kinetic energy**: mean squared joint step in pauses ÷ in speech, with the
  rest stage's own pause definition (:mod:`gesture_synth.audio.speech_activity`).

Every number comes from the training data given; none is fitted to a take.
"""

import numpy as np

from gesture_synth.audio import rhythm
from gesture_synth.audio.speech_activity import activity_threshold, envelope_levels, pause_mask
from gesture_synth.motion.beats import MAX_SHIFT_S, motion_beats, prosodic_peaks
from gesture_synth.timing import HOP_S, WORKING_SR

#: Quantile levels of the stored offset distributions.
LEVELS = np.linspace(0.0, 1.0, 21)
#: Fewest offsets a distribution is kept from; fewer leave the retiming at the peaks.
MIN_OFFSETS = 10


def nearest_offsets(strokes_s: np.ndarray, peaks_s: np.ndarray, *,
                    max_offset_s: float = MAX_SHIFT_S) -> np.ndarray:
    """Return stroke − nearest peak [s] of the strokes within ``max_offset_s`` of a peak."""
    strokes, peaks = np.asarray(strokes_s, dtype=float), np.asarray(peaks_s, dtype=float)
    if not len(strokes) or not len(peaks):
        return np.zeros(0)
    d = strokes[:, None] - peaks[None, :]
    off = d[np.arange(len(strokes)), np.argmin(np.abs(d), axis=1)]
    return off[np.abs(off) <= max_offset_s]


def take_offsets(angles: np.ndarray, fps: float, intensity: np.ndarray) -> np.ndarray:
    """Return the offsets [s] of one take's strokes to its prosodic peaks."""
    x = np.asarray(angles, dtype=float).reshape(len(angles), -1)
    return nearest_offsets(motion_beats(x, fps), prosodic_peaks(intensity, hop_s=HOP_S))


def pause_energy(envelope: np.ndarray, rate: float, angles: np.ndarray, fps: float) -> tuple:
    """Return (Σ squared step in pauses, pause steps, Σ in speech, speech steps) of a take."""
    x = np.asarray(angles, dtype=float).reshape(len(angles), -1)
    if len(x) < 2:
        return 0.0, 0, 0.0, 0
    levels = envelope_levels(envelope, rate, fps, 0, len(x))
    pause = pause_mask(levels > activity_threshold(levels), hop_s=1.0 / fps)[1:]
    sq = np.sum(np.diff(x, axis=0) ** 2, axis=1)
    return float(sq[pause].sum()), int(pause.sum()), float(sq[~pause].sum()), int((~pause).sum())


def speaker_timing(takes: list) -> dict:
    """Measure the timing statistics of training takes (model component ``timing``).

    Returns
    -------
    dict of np.ndarray
        ``levels`` and ``offset_quantiles`` [s] (empty when fewer than :data:`MIN_OFFSETS`
        strokes lie near a peak), and ``pause_ke_ratio`` (NaN without pauses or without
        speech).
    """
    offsets, energy = [], np.zeros(4)
    for t in takes:
        offsets.append(take_offsets(t.motion.angles, t.motion.fps, t.frames.intensity))
        env, rate = rhythm.rhythm_envelope(t.audio, sr=WORKING_SR)
        energy += pause_energy(env, rate, t.motion.angles, t.motion.fps)
    offsets = np.concatenate(offsets)
    enough = len(offsets) >= MIN_OFFSETS
    ratio = (energy[0] / energy[1]) / (energy[2] / energy[3]) \
        if energy[1] and energy[3] and energy[2] > 0 else float('nan')
    return {'levels': LEVELS.copy(),
            'offset_quantiles': np.quantile(offsets, LEVELS) if enough else np.zeros(0),
            'pause_ke_ratio': np.array(float(ratio))}
