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

"""Energy sub-classes: each gesture class split into its calm and its vivid phrases.

Not in the paper. Its gesture classes (§2.2) are clusters of arm *poses and their deltas*;
the phrases of one class differ several-fold in motion energy (ZEGGS, 3-fold CV: log KE of
a class's phrases spans ±1 nat around its median), and which of them unit selection plays
is left to eq. 21's rhythm term. So the HSMM's decoding (eq. 17) says *what* gesture comes
when, but barely *how much* motion: the ablations that destroy the decoding and keep every
later stage scored within speech nearly what the system scored (issue 20).

Here each class with enough phrases is split at the median of its phrases' log kinetic
energy (equally populated halves, no threshold to tune) into two HSMM states, class·calm
and class·vivid. Their emissions B (eq. 14), durations D (eq. 16) and transitions A are
counted from the training speaker's own phrases as for any class, so the speech decides
between them by what the speaker did: where the speaker's vivid phrases went with other
prosodic units (and, with the level stream, louder speech) than the calm ones, the decoder
chooses the vivid half there, and unit selection draws only from that half's pool phrases.
A class keeps its phrases whole when a half would hold fewer than
:data:`~gesture_synth.model.lone_classes.MIN_PHRASES` (unit selection needs a choice).
"""

import numpy as np

from gesture_synth.model.lone_classes import MIN_PHRASES

#: Name suffixes of the two halves of a split class, calm first.
HALVES = ('calm', 'vivid')


def phrase_log_energy(angles: np.ndarray, start: int, n: int) -> float:
    """Return the log mean squared joint step of frames start..start+n-1 [log rad²]."""
    x = np.asarray(angles, dtype=float).reshape(len(angles), -1)[start:start + n]
    if len(x) < 2:
        return float(np.log(1e-12))
    return float(np.log(np.mean(np.sum(np.diff(x, axis=0) ** 2, axis=1)) + 1e-12))


def split_by_energy(segments: list, angles: list, names: list, *,
                    min_phrases: int = MIN_PHRASES) -> tuple:
    """Split each class's phrases at its median log kinetic energy into two classes.

    Parameters
    ----------
    segments : list of list of (label, start, n)
        Each take's gesture phrases on its motion grid.
    angles : list of np.ndarray
        Each take's arm angles [frames, ...] on the same grid.
    names : list of str
        Class names, one per label.

    Returns
    -------
    (segments, names, parent) : tuple
        The phrases relabelled, the new class names (``name·calm``, ``name·vivid``, or the
        name of a class kept whole) and, per new class, the index of its original class.
    """
    energy = [[phrase_log_energy(a, s, n) for _, s, n in segs]
              for segs, a in zip(segments, angles)]
    labels = np.array([int(lab) for segs in segments for lab, _, _ in segs], dtype=int)
    flat = np.array([e for take in energy for e in take])
    new_names, parent, mapping = [], [], {}
    for c, name in enumerate(names):
        mine = flat[labels == c]
        if len(mine) < 2 * min_phrases:
            mapping[c] = (len(new_names), None)
            new_names.append(name)
            parent.append(c)
            continue
        mapping[c] = (len(new_names), float(np.median(mine)))
        new_names += [f'{name}·{h}' for h in HALVES]
        parent += [c, c]
    out = []
    for segs, take_energy in zip(segments, energy):
        relabelled = []
        for (lab, s, n), e in zip(segs, take_energy):
            first, median = mapping[int(lab)]
            relabelled.append((first + int(median is not None and e > median), s, n))
        out.append(relabelled)
    return out, new_names, np.array(parent, dtype=int)
