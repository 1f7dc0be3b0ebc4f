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

"""Settings chosen from the training data, each by a stated principle (departures from §3).

**Number of gesture classes M_g** (unsupervised clustering, §2.2.2). The paper's M_g = 40
suits hours of motion; on a minute of it the clustering leaves one or two phrases per class,
so the HSMM counts a duration pmf from one phrase and unit selection has one candidate to
stretch (on a 46 s ZEGGS fold: 57 phrases over 40 classes, stretched 0.26–3.9×). M_g is the
candidate with the highest held-out log-likelihood per frame of the gesture clusterer,
fitted on the first two thirds of every take and scored on the last third.

**Emission weight w** (eq. 17). Eq. 17 multiplies one emission probability per 25 ms frame,
but consecutive prosody labels are strongly correlated, so the frames' evidence is counted
many times over and outweighs the duration pmfs: decoded phrases come out too short (w = 1)
or, if w is set from the prosodic-unit length alone, far too long (on the real ZEGGS take w
= 1/8.4 gave 22 decoded phrases where the clustering found 57, median 1.5 s vs 0.67 s). How
strongly the labels are correlated *relative to the phrases* depends on the speaker, so w is
fitted, not fixed:

    w* = argmin_w | log( N_decoded(w) / N_training ) |

where N_decoded(w) is the number of phrases the Viterbi path (eq. 17 with b^w) finds in the
training speech and N_training the number the gesture clustering found in it. Both tile the
same frames, so matching the count matches the mean phrase duration: the decoder then cuts
phrases as often as the speaker made them. N_decoded grows with w (more weight on the labels
means more label-driven boundaries), so the search is a bisection over a log-spaced grid.
"""

import numpy as np

from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.errors import ParameterError
from gesture_synth.model.hsmm import HSMM

#: Candidate numbers of gesture classes, up to the paper's 40.
CLASS_GRID = (3, 5, 8, 12, 20, 40)
#: Fraction of every take the class-count fit is scored on (its last part).
HELD_OUT_FRACTION = 1.0 / 3.0

#: Candidate weights: quarter-octave steps from 1/64 to 4.
WEIGHT_GRID = 2.0 ** np.arange(-6.0, 2.001, 0.25)


def with_weight(hsmm: HSMM, weight: float) -> HSMM:
    """Return the same Λ = (A, B, D, Π) decoded with emission weight ``weight``."""
    return HSMM(hsmm.pi, hsmm.A, hsmm.B, hsmm.D, emission_weight=weight)


def decoded_phrase_count(hsmm: HSMM, label_sequences) -> int:
    """Return how many phrases the exact Viterbi path (eq. 17) finds in all the sequences."""
    return sum(len(hsmm.decode(lab)[0]) for lab in label_sequences if len(lab))


def choose_emission_weight(hsmm: HSMM, label_sequences, n_phrases: int, *,
                           grid=WEIGHT_GRID) -> float:
    """Return the weight of ``grid`` whose decoding of the training labels gives ``n_phrases``.

    Parameters
    ----------
    hsmm : HSMM
        The counted model (its own emission weight is ignored).
    label_sequences : list of np.ndarray of int
        The training speech's prosody labels, one array per take.
    n_phrases : int
        Number of gesture phrases the clustering found in the same takes.
    grid : array_like of float
        Increasing candidate weights.

    Returns
    -------
    float
        The candidate minimising |log(N_decoded / n_phrases)| (the smaller one on a tie).
    """
    grid = np.asarray(grid, dtype=float)
    if grid.ndim != 1 or grid.size == 0 or np.any(grid <= 0) or np.any(np.diff(grid) <= 0):
        raise ParameterError('grid must be a non-empty increasing list of positive weights.')
    if int(n_phrases) < 1:
        raise ParameterError(f'n_phrases = {n_phrases!r}: the clustering found no phrase to '
                             'match; train on recordings with motion.')
    counts = {}

    def count(i: int) -> int:
        if i not in counts:
            counts[i] = decoded_phrase_count(with_weight(hsmm, grid[i]), label_sequences)
        return counts[i]

    lo, hi = 0, len(grid) - 1                 # first index whose count reaches n_phrases
    while lo < hi:
        mid = (lo + hi) // 2
        if count(mid) >= n_phrases:
            hi = mid
        else:
            lo = mid + 1
    candidates = [i for i in (lo - 1, lo) if 0 <= i < len(grid)]
    miss = [abs(np.log(max(count(i), 1) / n_phrases)) for i in candidates]
    return float(grid[candidates[int(np.argmin(miss))]])


def split_takes(x: np.ndarray, lengths, held_out: float = HELD_OUT_FRACTION) -> tuple:
    """Split every take into its first part (fit) and its last ``held_out`` part (score).

    Returns
    -------
    (x_fit, lengths_fit, x_score, lengths_score)
    """
    fit, score, start = [], [], 0
    for n in lengths:
        cut = start + int(round(n * (1.0 - held_out)))
        fit.append(x[start:cut])
        score.append(x[cut:start + n])
        start += n
    keep = [(a, b) for a, b in zip(fit, score) if len(a) and len(b)]
    if not keep:
        raise ParameterError('The recordings are too short to hold out a part of each take; '
                             'set the number of gesture classes (--gesture-branches).')
    fit, score = zip(*keep)
    return (np.concatenate(fit), [len(a) for a in fit], np.concatenate(score),
            [len(b) for b in score])


def choose_gesture_classes(x: np.ndarray, lengths, *, n_states: int, n_iter: int, seed: int,
                           grid=CLASS_GRID, progress=None) -> int:
    """Return the number of gesture classes with the best held-out likelihood per frame.

    Parameters
    ----------
    x : np.ndarray [shape=(n_frames, n_features)]
        Gesture features (eq. 6–7) of all the takes, concatenated.
    lengths : list of int
        Frames of each take.
    n_states, n_iter, seed
        As for :class:`ParallelBranchHMM`.
    grid : sequence of int
        Candidate class counts; those with fewer fit frames than ``n_states`` per branch
        state are skipped.
    progress : callable, optional
        Called with each (M_g, held-out log-likelihood per frame) as it is scored.
    """
    x_fit, len_fit, x_score, len_score = split_takes(x, lengths)
    best, best_ll = None, -np.inf
    for m in grid:
        if m * n_states > len(x_fit):
            continue
        hmm = ParallelBranchHMM(m, n_states, n_iter=n_iter, random_state=seed)
        hmm.fit(x_fit, lengths=len_fit)
        ll = hmm.score(x_score, lengths=len_score) / len(x_score)
        if progress is not None:
            progress(m, ll)
        if ll > best_ll:
            best, best_ll = int(m), ll
    if best is None:
        raise ParameterError(f'{len(x_fit)} frames of motion are too few for any of '
                             f'{list(grid)} gesture classes; record more motion.')
    return best
