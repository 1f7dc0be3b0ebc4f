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

"""Every gesture class holds at least two phrases: lone classes go to their nearest class.

Not in the paper, whose hours of motion fill every class. Unit selection (§5, eq. 18–21)
chooses among a class's pool phrases; a class of one phrase leaves it no choice, and a long
decoded phrase of that class, cut into units of its typical length
(:func:`~gesture_synth.synthesis.unit_selection.unit_count`), plays the one recording back to
back (a whole-take ZEGGS model: one 0.73 s phrase looped 4 times at 236 °/s, 3× the speaker's
mean speed). Its duration pmf (eq. 16) would be counted from one phrase too.

The nearest class is the one the gesture clusterer itself prefers for those frames: the
branch of the class is removed from Λ^g (:meth:`ParallelBranchHMM.without_branches`, the
model conditioned on never entering it) and the motion is decoded again (eq. 5's Viterbi),
so the frames go to whichever remaining branches explain them best. This repeats, the class
with the fewest phrases first, until every class has :data:`MIN_PHRASES` or one is left.
"""

import logging
from typing import Callable

import numpy as np

from gesture_synth.model.clustering import ParallelBranchHMM

log = logging.getLogger(__name__)

#: Fewest phrases a gesture class keeps: one gives unit selection no choice.
MIN_PHRASES = 2


def phrase_counts(segments: list, n_classes: int) -> np.ndarray:
    """Return the number of phrases of each class over all takes [shape=(n_classes,)]."""
    labels = [int(label) for take in segments for label, _, _ in take]
    return np.bincount(np.asarray(labels, dtype=int), minlength=n_classes)


def absorb_lone_classes(hmm: ParallelBranchHMM, names: list, segment: Callable, *,
                        min_phrases: int = MIN_PHRASES) -> tuple:
    """Remove classes of fewer than ``min_phrases`` phrases; decode their frames again.

    Parameters
    ----------
    hmm : ParallelBranchHMM
        The fitted gesture clusterer Λ^g.
    names : list of str
        The class names, one per branch.
    segment : callable
        ``segment(hmm)`` returns each take's gesture phrases (label, start, n) under a
        clusterer (training's decoding, repeats of a branch joined).

    Returns
    -------
    (hmm, names, segments, absorbed) : tuple
        The clusterer without the lone branches, the names kept, each take's phrases under
        it, and {name: phrases it had} of the classes removed, in the order removed.
    """
    absorbed = {}
    while True:
        segments = segment(hmm)
        counts = phrase_counts(segments, len(names))
        lone = int(np.argmin(counts))
        if counts[lone] >= min_phrases or len(names) == 1:
            return hmm, names, segments, absorbed
        absorbed[names[lone]] = int(counts[lone])
        log.info('gesture class %s has %d phrase(s): its frames go to the nearest classes',
                 names[lone], counts[lone])
        keep = [k for k in range(len(names)) if k != lone]
        hmm = hmm.without_branches(keep)
        names = [names[k] for k in keep]
