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


"""Unit selection (§5, eq. 18–21): which recorded phrase realises each decoded phrase.

For every decoded gesture phrase (class, duration κ_l, rhythm r_l of its speech) the
candidates are the pool's phrases of that class. Three penalties score a candidate: joint
continuity with the phrase chosen before it (eq. 18), duration mismatch (eq. 19) and
speech-rhythm mismatch (eq. 20); each is min-max normalised over the candidates and they are
mixed by α and β (eq. 21). Because continuity depends on the previous choice, the best
sequence is a Viterbi search over the candidate lattice. :class:`CausalSelector` is the same
search with the past fixed, for streaming, where a phrase once played cannot be revised.

The speech term of eq. 21 may also match the speech's *level* (vocal effort): the level of
the speech under the request against the level of the speech each candidate was recorded
with (:mod:`gesture_synth.audio.speech_level`; not in the paper), as eq. 20 matches their
rhythm. ``level_share`` λ splits eq. 21's (1 − β) between the two: (1 − β)((1 − λ) D̄_r +
λ D̄_e); λ = 0 is eq. 21 as printed.

A decoded phrase much longer than its class's typical phrase is realised by several units
of the class, not by one unit slowed down (:func:`unit_count`; not in the paper). The paper
warps one unit to every decoded duration; with its hours of motion the class pools hold
phrases of every length, so the warp stays near 1. A minute of motion leaves a few phrases
per class, and on held-out ZEGGS speech the one-unit warp slowed the last fold's units by
1.1–3.8× (time-weighted, training seeds 0–4): the kinetic energy fell to 0.34 × the
speaker's, and unit selection's duration term favoured the class's longest, calmest
phrases.
"""

from dataclasses import dataclass
import math
import warnings

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.model.pool import GesturePool

#: Paper defaults for (α, β) (§6.4): speaker-dependent, rhythm emphasised.
DEFAULT_ALPHA = 0.2
DEFAULT_BETA = 0.5
#: Share λ of eq. 21's speech term given to the level match (0: eq. 20 alone, as printed).
DEFAULT_LEVEL_SHARE = 0.0
#: A class of more candidates than this is pruned per request (:func:`prune`) ...
MAX_CANDIDATES = 256
#: ... to this many, the ones of lowest eq. 19–20 cost.
KEPT_CANDIDATES = 64
#: Largest table of eq. 18 a class keeps for the live selector (:meth:`CandidateSets.continuity`)
#: [pool phrases × candidates]; a larger pool is scored at each request instead.
MAX_CONTINUITY_TABLE = 250_000


@dataclass
class PhraseRequest:
    """A decoded gesture phrase that unit selection has to realise.

    Attributes
    ----------
    label : int
        Gesture class (HSMM state).
    start_s, duration_s : float
        Where the phrase lies in the speech [s].
    rhythm : np.ndarray [shape=(n_bands,)]
        Speech-rhythm vector of the speech under the phrase (eq. 8).
    level_db : float
        Level of the speech under the phrase relative to the speech's level [dB]
        (:func:`gesture_synth.audio.speech_level.span_levels`); NaN when not known.
    """

    label: int
    start_s: float
    duration_s: float
    rhythm: np.ndarray
    level_db: float = float('nan')


def check_weights(alpha: float, beta: float) -> None:
    """Raise ParameterError unless both mixture weights of eq. 21 lie in [0, 1]."""
    for name, value in (('alpha', alpha), ('beta', beta)):
        if not (np.isfinite(value) and 0.0 <= value <= 1.0):
            raise ParameterError(f'{name} = {value!r} is outside [0, 1]; the paper uses '
                                 f'(alpha, beta) = ({DEFAULT_ALPHA}, {DEFAULT_BETA}).')


def check_level_share(level_share: float) -> float:
    """Return λ as a float, or raise ParameterError unless it lies in [0, 1]."""
    if not (np.isfinite(level_share) and 0.0 <= level_share <= 1.0):
        raise ParameterError(f'level_share = {level_share!r} is outside [0, 1]; 0 matches the '
                             'rhythm alone (eq. 20), as the paper does.')
    return float(level_share)


def minmax(x: np.ndarray) -> np.ndarray:
    """Min-max normalise ``x`` to [0, 1] (all zeros where it is constant), as eq. 21 asks."""
    x = np.asarray(x, dtype=float)
    if not x.size:
        return np.zeros_like(x)
    low = x.min()
    span = x.max() - low
    return (x - low) / span if span > 0 else np.zeros_like(x)


def minmax_rows(x: np.ndarray) -> np.ndarray:
    """:func:`minmax` of each row of a 2-D ``x``, to the bit (its min and max are exact)."""
    low = x.min(axis=1, keepdims=True)
    span = x.max(axis=1, keepdims=True) - low
    spread = span > 0
    return np.where(spread, (x - low) / np.where(spread, span, 1.0), 0.0)


def angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return ``b - a`` wrapped into [-π, π), so that 2π apart counts as no gap [rad]."""
    return np.mod(np.asarray(b) - np.asarray(a) + np.pi, 2 * np.pi) - np.pi


def continuity_cost(prev_end: np.ndarray, first_pose: np.ndarray) -> np.ndarray:
    """Eq. 18: distance from each previous closing pose to each candidate's opening pose.

    Parameters
    ----------
    prev_end : np.ndarray [shape=(m, n_channels), rad]
    first_pose : np.ndarray [shape=(n, n_channels), rad]

    Returns
    -------
    np.ndarray [shape=(m, n)]
    """
    gap = angle_gap(prev_end[:, None, :], first_pose[None, :, :])
    return np.sqrt(np.sum(gap ** 2, axis=-1))


def level_cost(pool: GesturePool, request: PhraseRequest, candidates: np.ndarray) -> np.ndarray:
    """Return |request level − each candidate's recorded speech level| [dB].

    A candidate without a recorded level gets the largest gap of the others (never the
    best match); without any level to compare, every gap is 0.
    """
    return level_gap(pool.speech_level[candidates], request.level_db)


def level_gap(levels_db: np.ndarray, level_db: float) -> np.ndarray:
    """:func:`level_cost` from the candidates' recorded levels ``levels_db`` [dB]."""
    gap = np.abs(levels_db - level_db)
    known = np.isfinite(gap)
    return np.where(known, gap, gap[known].max() if known.any() else 0.0)


def unary_cost(pool: GesturePool, request: PhraseRequest, candidates: np.ndarray,
               alpha: float, beta: float, level_share: float = 0.0) -> np.ndarray:
    """Return the part of eq. 21 that does not depend on the previous choice (eq. 19, 20).

    With ``level_share`` λ > 0 the speech term is (1 − λ) D̄_r + λ D̄_e (module docstring),
    where the level is known (the request's, and some candidate's recorded one); elsewhere
    it is D̄_r alone, as printed.
    """
    levels = pool.speech_level[candidates] if level_share > 0 else None
    return candidate_cost(pool.durations_s[candidates], pool.rhythm[candidates], levels,
                          request, alpha, beta, level_share)


def candidate_cost(durations_s: np.ndarray, rhythm: np.ndarray, levels_db, request,
                   alpha: float, beta: float, level_share: float = 0.0) -> np.ndarray:
    """:func:`unary_cost` from the candidates' own durations, rhythm vectors and levels.

    ``levels_db`` (their recorded speech levels) is read only when λ > 0. The live
    selector keeps these arrays per class (:class:`CausalSelector`), not gathered from the
    pool at each request.
    """
    d_kappa = np.abs(durations_s - request.duration_s)
    gap = rhythm - np.asarray(request.rhythm)[None, :]
    d_rhythm = np.sqrt(np.add.reduce(gap * gap, axis=1))     # np.linalg.norm's own sum
    speech = minmax(d_rhythm)
    if level_share > 0 and np.isfinite(request.level_db) and np.isfinite(levels_db).any():
        speech = (1 - level_share) * speech + level_share * minmax(
            level_gap(levels_db, request.level_db))
    return beta * (1 - alpha) * minmax(d_kappa) + (1 - beta) * speech


def fallback_order(pool: GesturePool, n_classes: int, durations_pmf: np.ndarray = None):
    """Rank, for each class, every class from most to least similar.

    Similarity is the symmetric KL divergence of the classes' duration pmfs where they are
    given (HSMM ``D``), else the difference of the pools' mean durations.
    """
    if durations_pmf is not None:
        p = np.asarray(durations_pmf, dtype=float) + 1e-12
        p /= p.sum(axis=1, keepdims=True)
        logp = np.log(p)
        dist = ((p[:, None, :] - p[None, :, :]) * (logp[:, None, :] - logp[None, :, :])).sum(-1)
    else:
        present = np.array([np.any(pool.labels == c) for c in range(n_classes)])
        mean = np.array([pool.durations_s[pool.labels == c].mean() if present[c] else 0.0
                         for c in range(n_classes)])
        dist = np.where(present[None, :], np.abs(mean[:, None] - mean[None, :]), np.inf)
    return [list(np.argsort(dist[c], kind='stable')) for c in range(n_classes)]


def unit_count(duration_s: float, typical_s: float) -> int:
    """Return how many units realise a phrase of ``duration_s``: each as long as ``typical_s``.

    The count k ≥ 1 minimises |log(duration_s / (k · typical_s))|, the warp of a
    typical-length unit stretched to a k-th of the phrase, so that the motion keeps the
    speed the speaker made it with. A phrase up to √2 × the typical length keeps one unit.
    """
    if not (math.isfinite(duration_s) and duration_s > 0 and math.isfinite(typical_s)
            and typical_s > 0):
        return 1
    x = duration_s / typical_s
    k = max(1, math.floor(x))
    return k + 1 if x > math.sqrt(k * (k + 1)) else k


def split_span(label: int, start_s: float, end_s: float, typical_s: float) -> list:
    """Cut a decoded phrase [start_s, end_s) into :func:`unit_count` equal (label, a, b).

    Plain floats (the edges of ``np.linspace``): the live timing cuts its phrases at
    every frame.
    """
    k = unit_count(end_s - start_s, typical_s)
    step = (end_s - start_s) / k
    edges = [i * step + start_s for i in range(k)] + [end_s]
    return [(int(label), float(a), float(b)) for a, b in zip(edges[:-1], edges[1:])]


class CandidateSets:
    """The pool's phrases of each class, with the fallback to the nearest non-empty class."""

    def __init__(self, pool: GesturePool, n_classes: int, durations_pmf: np.ndarray = None):
        if len(pool) == 0:
            raise ParameterError('The gesture pool is empty: train on recordings that contain '
                                 'at least one gesture phrase.')
        self.pool = pool
        self._order = fallback_order(pool, n_classes, durations_pmf)
        self._warned = set()
        self._typical = {}
        self._continuity = {}

    def __call__(self, label: int) -> np.ndarray:
        """Return the candidate pool indices for class ``label``."""
        members = self.pool.members(label)
        if len(members):
            return members
        order = self._order[label] if label < len(self._order) else range(len(self._order))
        for other in order:
            members = self.pool.members(other)
            if len(members):
                if label not in self._warned:
                    self._warned.add(label)
                    warnings.warn(f'Gesture class {label} has no phrase in the pool; using the '
                                  f'nearest class {other} instead.', stacklevel=3)
                return members
        return np.arange(len(self.pool))

    def continuity(self, label: int) -> np.ndarray:
        """Return min-max normalised eq. 18 from each pool phrase to class ``label``'s candidates.

        Row i is ``minmax(continuity_cost(ω_e of phrase i, ω_b of the candidates))``
        [shape=(n_phrases, n_candidates)]: the live selector's continuity term after it
        chose phrase i, to the bit. The pool is fixed, so it is computed once per class
        (:meth:`tabulate`), not at each request, where it was half of a live selection
        (bench_streaming's p99 frames, issue 22). None where the table would be larger
        than :data:`MAX_CONTINUITY_TABLE`.
        """
        if label not in self._continuity:
            cset, pool = self(label), self.pool
            self._continuity[label] = None if len(pool) * len(cset) > \
                MAX_CONTINUITY_TABLE else minmax_rows(continuity_cost(
                    pool.closing_poses(slice(None)), pool.opening_poses(cset)))
        return self._continuity[label]

    def tabulate(self) -> None:
        """Compute :meth:`continuity` of every class that has phrases of its own, once.

        Called where a live selector is made, before the speech: the tables then cost no
        frame of the stream.
        """
        for label in range(len(self._order)):
            if len(self.pool.members(label)):
                self.continuity(label)

    def typical_s(self, label: int) -> float:
        """Return the median duration of class ``label``'s candidates [s] (see unit_count).

        Kept per class: the live timing asks for it at every frame.
        """
        if label not in self._typical:
            self._typical[label] = float(np.median(self.pool.durations_s[self(label)]))
        return self._typical[label]


def select_units(pool: GesturePool, requests: list, *, alpha: float = DEFAULT_ALPHA,
                 beta: float = DEFAULT_BETA, start_pose: np.ndarray = None,
                 candidates: CandidateSets = None,
                 level_share: float = DEFAULT_LEVEL_SHARE) -> np.ndarray:
    """Choose one pool phrase per request by the lattice Viterbi of §5.

    Parameters
    ----------
    pool : GesturePool
    requests : list of PhraseRequest
        The decoded phrases, in order.
    alpha, beta : float
        Mixture weights of eq. 21, in [0, 1].
    start_pose : np.ndarray [shape=(n_channels,), rad], optional
        Pose before the first phrase; continuity to it is then scored too.
    candidates : CandidateSets, optional
        Candidate lookup with class fallback (built from the pool if omitted).
    level_share : float
        λ in [0, 1]: the speech term's share given to the level match (module docstring).

    Returns
    -------
    np.ndarray [shape=(len(requests),), int]
        Index into the pool of the phrase chosen for each request.

    The candidates of a request depend on its class alone, so the continuity matrix of
    eq. 18 between two consecutive requests is computed once per pair of classes and
    reused (an hour of speech: 2,175 matrices of one pair of pools each, 3 s, became 25).
    A class of more than :data:`MAX_CANDIDATES` phrases (hours of training speech) gives
    each request only its :data:`KEPT_CANDIDATES` of lowest eq. 19–20 cost
    (:func:`prune`), with an eq. 18 matrix of its own: the lattice is quadratic in the
    candidates (eq. 18 between 2,000 phrases of two classes took 4.9 s; 10,165 phrases in
    the pool made synthesis 40× slower than 2,053 did), the pruned search linear in the
    pool. Smaller classes are searched whole, with the shared matrices, as before.
    """
    check_weights(alpha, beta)
    level_share = check_level_share(level_share)
    if not requests:
        return np.zeros(0, dtype=np.int64)
    cands = candidates or CandidateSets(pool, 1 + max(r.label for r in requests))
    sets, unary, pruned = [], [], []
    durations_s, by_class = pool.durations_s, {}
    for r in requests:
        if r.label not in by_class:     # unary_cost's gathers, once per class
            cset = cands(r.label)
            by_class[r.label] = (cset, durations_s[cset], pool.rhythm[cset],
                                 pool.speech_level[cset] if level_share > 0 else None)
        cset, d, rhythm, levels = by_class[r.label]
        u = candidate_cost(d, rhythm, levels, r, alpha, beta, level_share)
        pruned.append(len(cset) > MAX_CANDIDATES)
        cset, u = prune(cset, u) if pruned[-1] else (cset, u)
        sets.append(cset)
        unary.append(u)
    cost = unary[0]
    if start_pose is not None:
        cost = cost + beta * alpha * minmax(
            continuity_cost(np.asarray(start_pose)[None, :], pool.first_pose[sets[0]])[0])
    back, steps = [], {}
    for k in range(1, len(requests)):
        key = (requests[k - 1].label, requests[k].label)
        own = pruned[k - 1] or pruned[k]
        if own or key not in steps:      # one eq. 18 matrix per pair of whole classes
            step = beta * alpha * minmax(continuity_cost(pool.last_pose[sets[k - 1]],
                                                         pool.first_pose[sets[k]]))
            if not own:
                steps[key] = step
        else:
            step = steps[key]
        total = cost[:, None] + step
        back.append(np.argmin(total, axis=0))
        cost = total[back[-1], np.arange(len(sets[k]))] + unary[k]
    path = [int(np.argmin(cost))]
    for ptr in reversed(back):
        path.append(int(ptr[path[-1]]))
    path.reverse()
    return np.array([sets[k][j] for k, j in enumerate(path)], dtype=np.int64)


def prune(candidates: np.ndarray, unary: np.ndarray, keep: int = None) -> tuple:
    """Keep the ``keep`` (default :data:`KEPT_CANDIDATES`) candidates of lowest unary cost.

    Returns (candidates, their costs), in the pool's order; unchanged when there are no
    more than ``keep``. Ties are broken by pool order, so the result is deterministic.
    """
    keep = KEPT_CANDIDATES if keep is None else int(keep)
    if len(candidates) <= keep:
        return candidates, unary
    best = np.sort(np.argsort(unary, kind='stable')[:keep])
    return candidates[best], unary[best]


def path_cost(pool: GesturePool, requests: list, chosen, *, alpha: float = DEFAULT_ALPHA,
              beta: float = DEFAULT_BETA, start_pose: np.ndarray = None,
              candidates: CandidateSets = None, level_share: float = 0.0) -> float:
    """Total eq. 21 penalty of a given choice of phrases (to check the search against)."""
    cands = candidates or CandidateSets(pool, 1 + max(r.label for r in requests))
    total, prev_set = 0.0, None
    for k, (req, idx) in enumerate(zip(requests, chosen)):
        cset = cands(req.label)
        j = int(np.flatnonzero(cset == idx)[0])
        total += unary_cost(pool, req, cset, alpha, beta, level_share)[j]
        if k > 0:
            total += beta * alpha * minmax(continuity_cost(pool.last_pose[prev_set],
                                                           pool.first_pose[cset]))[
                int(np.flatnonzero(prev_set == chosen[k - 1])[0]), j]
        elif start_pose is not None:
            total += beta * alpha * minmax(continuity_cost(
                np.asarray(start_pose)[None, :], pool.first_pose[cset])[0])[j]
        prev_set = cset
    return float(total)


@dataclass
class UnitWeights:
    """The weights (α, β, λ) of eq. 21, for a selector that has no owner of them."""

    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_BETA
    level_share: float = DEFAULT_LEVEL_SHARE


class CausalSelector:
    """Unit selection for streaming: each phrase is chosen given what was already played.

    This is the lattice search of :func:`select_units` with every earlier choice fixed, so a
    choice never changes once made (the trajectory it produced may already be on the robot).
    α and β are read from ``weights`` (any object with ``alpha``, ``beta``: the Synthesizer
    whose selector this is), so they have one home; without it, from its own UnitWeights.
    """

    def __init__(self, pool: GesturePool, candidates: CandidateSets, *,
                 alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA,
                 start_pose: np.ndarray = None, weights=None):
        check_weights(alpha, beta)
        self.pool, self.candidates = pool, candidates
        self.weights = UnitWeights(alpha, beta) if weights is None else weights
        self.prev_end = None if start_pose is None else np.asarray(start_pose, dtype=float)
        self._classes = {}
        candidates.tabulate()

    @property
    def prev_end(self) -> np.ndarray:
        """ω_e the next choice continues from [rad]; None before the first without a pose."""
        return self._prev_end

    @prev_end.setter
    def prev_end(self, pose) -> None:
        self._prev_end, self._prev_index = pose, None

    @property
    def alpha(self) -> float:
        """α of eq. 21, read from :attr:`weights` at every selection."""
        return self.weights.alpha

    @property
    def beta(self) -> float:
        """β of eq. 21, read from :attr:`weights` at every selection."""
        return self.weights.beta

    @property
    def level_share(self) -> float:
        """λ of the speech term (module docstring), read from :attr:`weights`; 0 if absent."""
        return getattr(self.weights, 'level_share', 0.0)

    def follow(self, weights) -> None:
        """Take α, β from ``weights`` (e.g. the Synthesizer) from now on, not a copy.

        ``weights`` is any object with ``alpha`` and ``beta`` attributes, checked by its
        owner; the one home of the weights, so that a change of it reaches this selector.
        """
        self.weights = weights

    def select(self, request: PhraseRequest) -> int:
        """Return the pool index chosen for ``request`` and remember its closing pose."""
        cset = self._class(request.label)[0]
        idx = int(cset[int(np.argmin(self.costs(request)))])
        self.prev_end = self.pool.closing_poses(idx)
        self._prev_index = idx
        return idx

    def costs(self, request: PhraseRequest) -> np.ndarray:
        """Return eq. 21 of each candidate of ``request``'s class, after the last choice."""
        cset, durations, rhythm, levels, opening = self._class(request.label)
        alpha, beta = self.alpha, self.beta
        cost = candidate_cost(durations, rhythm, levels, request, alpha, beta,
                              self.level_share)
        if self.prev_end is not None:
            cost = cost + beta * alpha * self._continuity(request.label, opening)
        return cost

    def _continuity(self, label: int, opening: np.ndarray) -> np.ndarray:
        """Min-max normalised eq. 18 from :attr:`prev_end` to the class's opening poses.

        The class's table row of the phrase chosen last (:meth:`CandidateSets.continuity`)
        where there is one; computed here after a start pose, or for a large pool.
        """
        table = None if self._prev_index is None else self.candidates.continuity(label)
        if table is not None:
            return table[self._prev_index]
        return minmax(continuity_cost(self.prev_end[None, :], opening)[0])

    def _class(self, label: int) -> tuple:
        """Return (candidates, durations, rhythm, levels, opening poses) of class ``label``.

        Kept per class: the pool is fixed, and gathering them from it at each request was
        a fifth of a live selection (bench_streaming's p99 frames, issue 22).
        """
        got = self._classes.get(label)
        if got is None:
            cset, pool = self.candidates(label), self.pool
            got = self._classes[label] = (cset, pool.durations_s[cset], pool.rhythm[cset],
                                          pool.speech_level[cset], pool.opening_poses(cset))
        return got
