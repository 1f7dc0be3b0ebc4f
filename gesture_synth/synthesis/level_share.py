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

"""The level share λ of unit selection's speech term, chosen from the speaker's own phrases.

Unit selection's speech term (eq. 21's 1 − β) matches the speech under a request against
the speech each candidate was recorded with: by rhythm (eq. 20) and by level
(:mod:`gesture_synth.synthesis.unit_selection`). Which of the two says more about the motion
depends on the speaker, so λ is chosen from the training pairs, never from held-out speech:

    λ* = argmin_λ mean_i | log E(j_λ(i)) − log E(i) |

over the pool's phrases i, where j_λ(i) is the phrase of i's class, other than i, that the
speech term with share λ ranks first for i's recorded speech (leave one out), and E is a
phrase's motion energy (mean squared joint speed, eq. 23's kinetic energy). That is: the
share whose retrieval best predicts, from its speech alone, how energetically the speaker
moved. Ties go to the smaller λ (nearer the paper's eq. 21); a pool without recorded levels,
or without a class of two phrases, gets λ = 0.
"""

import numpy as np

from gesture_synth.model.pool import GesturePool
from gesture_synth.synthesis.unit_selection import minmax

#: Candidate shares λ, from eq. 20 alone (0) to the level alone (1).
LEVEL_SHARE_GRID = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Added to the mean squared joint speed before the logarithm: (1°/s)² [rad²/s²].
ENERGY_FLOOR = np.deg2rad(1.0) ** 2


def phrase_log_energy(pool: GesturePool) -> np.ndarray:
    """Return log(mean Σ_channels (dθ/dt)² + floor) of every phrase [shape=(n_phrases,)]."""
    out = np.empty(len(pool))
    for i in range(len(pool)):
        steps = np.diff(pool.phrase(i), axis=0) * pool.fps
        energy = float(np.mean(np.sum(steps ** 2, axis=1))) if len(steps) else 0.0
        out[i] = np.log(energy + ENERGY_FLOOR)
    return out


def retrieval_error(pool: GesturePool, share: float, log_energy: np.ndarray) -> float:
    """Return the leave-one-out mean |log E(j_λ(i)) − log E(i)| of the module docstring."""
    errors = []
    for i in range(len(pool)):
        others = np.flatnonzero(pool.labels == pool.labels[i])
        others = others[others != i]
        if not len(others):
            continue
        d_rhythm = np.linalg.norm(pool.rhythm[others] - pool.rhythm[i], axis=1)
        d_level = np.abs(pool.speech_level[others] - pool.speech_level[i])
        cost = (1 - share) * minmax(d_rhythm) + share * minmax(d_level)
        errors.append(abs(log_energy[others[int(np.argmin(cost))]] - log_energy[i]))
    return float(np.mean(errors)) if errors else float('nan')


def fit_level_share(pool: GesturePool, grid=LEVEL_SHARE_GRID) -> float:
    """Return λ* of the module docstring (0 without recorded levels or comparable phrases)."""
    if not np.all(np.isfinite(pool.speech_level)):
        return 0.0
    energy = phrase_log_energy(pool)
    errors = np.array([retrieval_error(pool, float(s), energy) for s in grid])
    if not np.isfinite(errors).any():
        return 0.0
    return float(grid[int(np.nanargmin(errors))])
