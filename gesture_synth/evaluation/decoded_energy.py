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

"""How much motion the decoding asks for, before any unit is chosen (a diagnostic).

The interior-speech r of :mod:`~gesture_synth.evaluation.follow` judges the motion at the
end of the chain: decoding (eq. 17), unit selection (eq. 18–21), smoothing and the rules.
When a model fails to follow some speech, this says whether the HSMM's decisions already
failed: each frame gets the energy its decoded class stands for, the mean log kinetic
energy of that class's pool phrases (:func:`~gesture_synth.model.energy_classes.
phrase_log_energy`, the measure the energy sub-classes are split by), and that series is
correlated with the intensity envelope on interior speech, as the motion's log KE is.

A decoding that puts the vivid classes under loud speech scores near the motion's own r; one
that puts them under quiet speech scores below zero, whatever unit selection does after.
"""

import numpy as np

from gesture_synth.evaluation import follow
from gesture_synth.model.energy_classes import phrase_log_energy
from gesture_synth.timing import HOP_S


def class_energies(pool, n_classes: int) -> np.ndarray:
    """Return each class's mean pool-phrase log energy [log rad²]; NaN for an empty class."""
    out = np.full(int(n_classes), np.nan)
    for c in range(int(n_classes)):
        members = pool.members(c)
        if len(members):
            out[c] = np.mean([phrase_log_energy(p, 0, len(p))
                              for p in (pool.phrase(int(i)) for i in members)])
    return out


def decoded_energy(segments, energies: np.ndarray, n_frames: int, fps: float) -> np.ndarray:
    """Return the decoded class's energy at each of ``n_frames`` motion frames.

    ``segments`` are the HSMM's (class, start, n) phrases on the 25 ms grid; a motion frame
    takes the phrase under its time, frames past the last phrase the last phrase's.
    """
    segs = [(int(c), int(a), int(n)) for c, a, n in segments]
    if not segs or n_frames < 1:
        return np.full(max(int(n_frames), 0), np.nan)
    grid = np.full(max(a + n for _, a, n in segs), np.nan)
    for c, a, n in segs:
        grid[a:a + n] = energies[c]
    k = np.minimum((np.arange(int(n_frames)) / float(fps) / HOP_S).astype(int), len(grid) - 1)
    return grid[k]


def decoded_energy_correlation(audio, sr: float, segments, energies: np.ndarray,
                               n_frames: int, fps: float) -> float:
    """Return r(intensity envelope, decoded class energy) on interior speech (NaN: too little).

    The frames and the interior mask are :func:`follow.interior_frames`, as for the motion's
    interior r, so the value stands beside it on the same speech.
    """
    inside, env = follow.interior_frames(audio, sr, n_frames, fps)
    series = decoded_energy(segments, energies, n_frames, fps)
    inside &= np.isfinite(series)
    if inside.sum() < 3:
        return float('nan')
    return follow.pearson(env[inside], series[inside])
