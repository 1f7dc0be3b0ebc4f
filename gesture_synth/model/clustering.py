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

"""Temporal clustering with a parallel-branch HMM (Sargin et al. 2008; §2.1, §2.2 of the paper).

The model Λ has M left-to-right branches of N Gaussian states each. Inside a branch a state
loops on itself or advances to the next; the last state of any branch may jump to the first
state of any branch (its own included). One Viterbi pass therefore cuts a feature stream into
segments of at least N frames, each labelled with the branch that explains it: prosodic units
(eq. 5, M_p = 16, N_p = 3) or gesture phrases (§2.2, N_g = 10, M_g = 40 unsupervised).

The expanded model is an ordinary ``hmmlearn.hmm.GaussianHMM`` of S = M·N states whose
forbidden transitions are exactly 0; Baum–Welch's multiplicative update keeps them at 0.
hmmlearn does the M-step, the emission densities and the convergence monitor
(:mod:`gesture_synth.model.branch_hmm`); the E-step and Viterbi are numba kernels over the block
structure (:mod:`gesture_synth.model._branch_kernels`); the initial parameters come from k-means
over segments (:mod:`gesture_synth.model.clustering_init`). This module is the estimator.

Semi-supervised mode (§2.2.1) replaces the paper's manual inspection by a list of labelled
seed spans; see :meth:`ParallelBranchHMM.fit_semi_supervised`.
"""

import copy
import logging
import warnings

import numpy as np

from gesture_synth.model._branch_kernels import _log_forward, _viterbi
from gesture_synth.model.branch_gaussians import BranchGaussians, DIAGONAL_TYPES
from gesture_synth.model.branch_hmm import join_transmat, _safe_log, split_transmat, topology_mask
from gesture_synth.model.clustering_init import (_assign, _branch_transmat, _cluster,
                                                 _descriptors, _p_from_duration, _segments,
                                                 _state_params)
from gesture_synth.errors import DecodingError, ModelFileError, ParameterError

_log = logging.getLogger(__name__)

#: M_p and N_p of §2.1 / §6.1 (prosody clusters and states per cluster).
PROSODY_BRANCHES = 16
PROSODY_STATES = 3
#: M_g and N_g of §2.2.2 (unsupervised gesture classes and states per class, 1/3 s at 30 fps).
GESTURE_BRANCHES = 40
GESTURE_STATES = 10

_COVARIANCE_TYPES = frozenset({'diag', 'full', 'spherical', 'tied'})
_INITS = frozenset({'kmeans', 'segments'})
#: Log-likelihood penalty [nats per frame] that pins a seed frame to its branch in training.
_PIN_PENALTY = 1e3
#: Baum–Welch iterations that each of n_init starts gets before the best one goes on.
_RESTART_ITER = 5
_FORMAT = 1


# ---------------------------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------------------------

def _check_X(X, n_features=None) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] < 1:
        raise ParameterError(f'X must be a 2-D array (n_frames, n_features); got shape '
                             f'{X.shape}.')
    bad = ~np.isfinite(X)
    if bad.any():
        t, d = np.argwhere(bad)[0]
        raise ParameterError(f'X has {int(bad.sum())} non-finite values (first at frame {t}, '
                             f'feature {d}: {X[t, d]}); interpolate or drop those frames.')
    if n_features is not None and X.shape[1] != n_features:
        raise ParameterError(f'X has {X.shape[1]} features; the model was fitted on '
                             f'{n_features}.')
    return np.ascontiguousarray(X)


def _check_lengths(lengths, n_frames: int) -> np.ndarray:
    if lengths is None:
        return np.array([n_frames])
    lengths = np.asarray(lengths)
    if lengths.ndim != 1 or lengths.size == 0 or not np.issubdtype(lengths.dtype, np.integer) \
            or (lengths < 1).any() or lengths.sum() != n_frames:
        raise ParameterError(f'lengths must be positive integers summing to len(X) = '
                             f'{n_frames}; got {lengths.tolist()}.')
    return lengths.astype(int)


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ParameterError(f'{name} must be an integer >= 1; got {value!r}.')
    return int(value)


def _seed_int(random_state):
    if random_state is None or isinstance(random_state, (int, np.integer)):
        return random_state
    if isinstance(random_state, np.random.Generator):
        return int(random_state.integers(2 ** 31 - 1))
    if isinstance(random_state, np.random.RandomState):
        return int(random_state.randint(2 ** 31 - 1))
    raise ParameterError(f'random_state must be None, an int or a numpy generator; got '
                         f'{random_state!r}.')


def _check_seeds(seeds, lengths: np.ndarray, n_states: int) -> list:
    """Validate seed spans (label, start, end) [frames into the concatenated X]."""
    ends = np.cumsum(lengths)
    n_frames = int(ends[-1])
    out = []
    for i, seed in enumerate(seeds):
        try:
            label, start, end = seed
            start, end = int(start), int(end)
        except (TypeError, ValueError):
            raise ParameterError(f'seed {i} must be (label, start_frame, end_frame); got '
                                 f'{seed!r}.') from None
        if not 0 <= start < end <= n_frames:
            raise ParameterError(f'seed {i} {seed!r} lies outside the data: spans must satisfy '
                                 f'0 <= start < end <= {n_frames} (len(X)).')
        seq = int(np.searchsorted(ends, start, side='right'))
        if end > ends[seq]:
            raise ParameterError(f'seed {i} {seed!r} crosses the end of sequence {seq} at '
                                 f'frame {int(ends[seq])}; split it there.')
        if end - start < n_states:
            raise ParameterError(f'seed {i} {seed!r} has {end - start} frames; a branch visit '
                                 f'lasts at least n_states = {n_states} frames.')
        out.append((str(label), start, end))
    if not out:
        raise ParameterError('seeds is empty; give at least one labelled span, e.g. '
                             "[('rest', 0, 30)].")
    return out


def _seed_frames(spans: list, labels: list, n_frames: int) -> np.ndarray:
    """Return each frame's seed label index, -1 where unlabelled [shape=(n_frames,)]."""
    owner = np.full(n_frames, -1)
    for label, start, end in spans:
        k = labels.index(label)
        clash = owner[start:end][(owner[start:end] >= 0) & (owner[start:end] != k)]
        if clash.size:
            raise ParameterError(f'seed ({label!r}, {start}, {end}) overlaps a seed of label '
                                 f'{labels[clash[0]]!r}; seed spans of different labels '
                                 'must not overlap.')
        owner[start:end] = k
    return owner


# ---------------------------------------------------------------------------------------------
# The estimator
# ---------------------------------------------------------------------------------------------

class ParallelBranchHMM:
    """Parallel-branch HMM temporal clusterer (Sargin et al. 2008; §2.1, §2.2).

    Parameters
    ----------
    n_branches : int
        M, the number of clusters (branches). In :meth:`fit_semi_supervised` it is the
        initial number (the paper's two: one seeded, ``n_branches - 1`` unseeded 'other').
    n_states : int
        N, states per left-to-right branch = the shortest segment [frames].
    covariance_type : {'diag', 'full', 'spherical', 'tied'}
        As hmmlearn's GaussianHMM.
    n_iter, tol : int, float
        Baum–Welch iterations and log-likelihood gain to stop at.
    min_covar : float
        Floor of every variance (eigenvalue for full/tied) after each M-step.
    init : {'segments', 'kmeans'}
        How branches are seeded before Baum–Welch. Both cut each sequence into segments and
        cluster them by k-means into M groups; state n of branch m starts from the n-th of N
        equal splits of the segments of group m (mean and covariance of those frames).
        'segments': segments of 2N frames (N if too few frames), described by the means of
        their N splits (the shape in time). 'kmeans': segments of N frames described by
        their mean alone. Self-loops start at the probability that gives the segment length.
    n_init : int
        Starts (k-means seeds) tried by ``fit``; each gets 5 Baum–Welch iterations and the
        one of highest likelihood runs on. Baum–Welch finds local optima; 3–5 starts make
        the clustering much more reliable at that multiple of the cost.
    random_state : int, numpy Generator or None
        Seeds k-means; with a fixed value ``fit`` is deterministic.
    branch_names : list of str, optional
        Names of the branches (``branch_names_``), default ``'b0', 'b1', ...``.

    Attributes
    ----------
    hmm_ : hmmlearn GaussianHMM or BranchGaussians
        The expanded model of S = M·N states (state m·N + n is state n of branch m): the
        hmmlearn model once fitted, a :class:`~gesture_synth.model.branch_gaussians.
        BranchGaussians` (same attribute names) when a 'diag' or 'spherical' model is read
        by :meth:`from_dict`, so that decoding does not import hmmlearn.
    startprob_, transmat_, means_, covars_ : ndarray
        Its parameters; ``covars_`` in hmmlearn's raw per-type form ((S, D) for 'diag').
    n_branches_, n_features_ : int
        Fitted number of branches and features.
    branch_names_ : list of str
        The label of each branch.
    """

    def __init__(self, n_branches: int = PROSODY_BRANCHES, n_states: int = PROSODY_STATES, *,
                 covariance_type: str = 'diag', n_iter: int = 20, tol: float = 1e-3,
                 min_covar: float = 1e-3, init: str = 'segments', n_init: int = 1,
                 random_state=None, branch_names=None):
        self.n_branches = n_branches
        self.n_states = n_states
        self.covariance_type = covariance_type
        self.n_iter = n_iter
        self.tol = tol
        self.min_covar = min_covar
        self.init = init
        self.n_init = n_init
        self.random_state = random_state
        self.branch_names = branch_names

    # -- fitted attributes of the expanded model ----------------------------------------------

    @property
    def startprob_(self) -> np.ndarray:
        """Initial state probabilities of the expanded model [shape=(S,)]."""
        return self._fitted().startprob_

    @property
    def transmat_(self) -> np.ndarray:
        """Transition matrix of the expanded model [shape=(S, S)]."""
        return self._fitted().transmat_

    @property
    def means_(self) -> np.ndarray:
        """State means [shape=(S, n_features)]."""
        return self._fitted().means_

    @property
    def covars_(self) -> np.ndarray:
        """State covariances in hmmlearn's raw form for ``covariance_type``."""
        return self._fitted()._covars_

    @property
    def n_features_(self) -> int:
        """Number of features the model was fitted on."""
        return int(self._fitted().n_features)

    def _fitted(self):
        if not hasattr(self, 'hmm_'):
            raise ParameterError('This ParallelBranchHMM is not fitted yet; call fit(), '
                                 'fit_semi_supervised() or from_dict() first.')
        return self.hmm_

    # -- validation ------------------------------------------------------------------------

    def _check_params(self) -> None:
        _positive_int('n_branches', self.n_branches)
        _positive_int('n_states', self.n_states)
        _positive_int('n_iter', self.n_iter)
        _positive_int('n_init', self.n_init)
        if self.covariance_type not in _COVARIANCE_TYPES:
            raise ParameterError(f'covariance_type must be one of {sorted(_COVARIANCE_TYPES)}; '
                                 f'got {self.covariance_type!r}.')
        if self.init not in _INITS:
            raise ParameterError(f'init must be one of {sorted(_INITS)}; got {self.init!r}.')
        if not (np.isfinite(self.min_covar) and self.min_covar > 0):
            raise ParameterError(f'min_covar must be > 0; got {self.min_covar!r}.')
        if not (np.isfinite(self.tol) and self.tol >= 0):
            raise ParameterError(f'tol must be >= 0; got {self.tol!r}.')

    def _names(self, n_branches: int) -> list:
        if self.branch_names is None:
            return [f'b{k}' for k in range(n_branches)]
        names = [str(n) for n in self.branch_names]
        if len(names) != n_branches:
            raise ParameterError(f'branch_names has {len(names)} names for {n_branches} '
                                 'branches.')
        return names

    def _make_hmm(self, n_branches, means, covars, transmat):
        """Return the trainable hmmlearn model (imported here: only training needs it)."""
        from gesture_synth.model.branch_em import _BranchGaussianHMM
        model = _BranchGaussianHMM(n_branches, self.n_states, self.covariance_type,
                                   self.min_covar, self.n_iter, self.tol)
        start = np.zeros(n_branches * self.n_states)
        start[::self.n_states] = 1.0 / n_branches
        model.startprob_ = start
        model.transmat_ = transmat
        model.means_ = means
        model.covars_ = covars
        model.n_features = means.shape[1]
        return model

    # -- unsupervised (§2.1, §2.2.2) -----------------------------------------------------------

    def fit(self, X, lengths=None) -> 'ParallelBranchHMM':
        """Initialise (see ``init``) and run Baum–Welch on X.

        Parameters
        ----------
        X : array_like [shape=(n_frames, n_features)]
            Feature frames, several sequences concatenated.
        lengths : array_like of int, optional
            Frames of each sequence (sum = n_frames).

        Returns
        -------
        self
        """
        self._check_params()
        X = _check_X(X)
        lengths = _check_lengths(lengths, len(X))
        m, n = int(self.n_branches), int(self.n_states)
        names = self._names(m)
        if len(X) < max(m * n, 2):
            raise ParameterError(f'X has {len(X)} frames; {m} branches of {n} states need at '
                                 f'least {max(m * n, 2)}. Use fewer branches or states, or more '
                                 'data.')
        seeds = np.random.default_rng(_seed_int(self.random_state)).integers(
            2 ** 31 - 1, size=int(self.n_init))
        short = min(int(self.n_iter), _RESTART_ITER) if self.n_init > 1 else int(self.n_iter)
        best, best_lp = None, -np.inf
        for seed in seeds:  # n_init starts, a few iterations each; the best one goes on
            model = self._initial_model(X, lengths, int(seed))
            model.n_iter = short
            model.fit(X, lengths)
            if model.monitor_.history[-1] > best_lp or best is None:
                best, best_lp = model, model.monitor_.history[-1]
        if int(self.n_iter) > short:
            best.n_iter = int(self.n_iter) - short
            best.fit(X, lengths)
        best.n_iter = int(self.n_iter)
        self.hmm_ = best
        self.n_branches_ = m
        self.branch_names_ = names
        _log.info('fitted %d branches x %d states on %d frames: log-likelihood %.1f after %d '
                  'iterations', m, n, len(X), self.hmm_.monitor_.history[-1],
                  self.hmm_.monitor_.iter)
        return self

    def _initial_model(self, X, lengths, seed: int):
        """Build the expanded model before Baum–Welch (see ``init`` in the class docstring)."""
        m, n = int(self.n_branches), int(self.n_states)
        seg_len = 2 * n if self.init == 'segments' else n
        everything = np.ones(len(X), dtype=bool)
        bounds = _segments(everything, lengths, seg_len, n)
        if len(bounds) < m:
            seg_len = n
            bounds = _segments(everything, lengths, seg_len, n)
        if len(bounds) < m:
            raise ParameterError(f'X cuts into only {len(bounds)} segments of {n} frames for '
                                 f'{m} branches; the sequences (lengths={lengths.tolist()}) are '
                                 'too short.')
        parts = n if self.init == 'segments' else 1
        labels = _cluster(_descriptors(X, bounds, parts), m, seed)
        state = _assign(bounds, labels, n, len(X))
        means, covars = _state_params(X, state, m * n, self.covariance_type, self.min_covar)
        transmat = _branch_transmat(np.full(m, _p_from_duration(seg_len / n)), n)
        return self._make_hmm(m, means, covars, transmat)

    # -- semi-supervised (§2.2.1) --------------------------------------------------------------

    def fit_semi_supervised(self, X, seeds, *, lengths=None, max_branches=None,
                            drop_other: bool = False) -> 'ParallelBranchHMM':
        """Grow the model one seeded branch at a time (§2.2.1, steps i–vi).

        The paper's manual inspection is replaced by seed spans given up front. Step (i):
        the first label ('rest' if present, else the first label seen) gets a branch trained
        on its seeds, beside ``n_branches - 1`` unseeded 'other' branches seeded from the
        remaining frames. Steps (ii–iii): Baum–Welch on all of X, then Viterbi. Step (vi):
        each further label, in order of first appearance, adds a branch initialised from its
        seeds; trained branches keep their parameters, the 'other' branches restart from
        the frames Viterbi gave them that no added label claims; then (ii–iii) again.

        During training every frame of a seed span is pinned to its label's branch: the other
        states' log-likelihoods there are lowered by 1000 nats, so their posteriors are 0.
        Decoding afterwards (``predict``) is unconstrained.

        Parameters
        ----------
        X : array_like [shape=(n_frames, n_features)]
            Feature frames, sequences concatenated.
        seeds : list of (str, int, int)
            Labelled spans (label, start_frame, end_frame), end exclusive, frame indices
            into X; each lies within one sequence and has at least ``n_states`` frames.
        lengths : array_like of int, optional
            Frames of each sequence.
        max_branches : int, optional
            Cap on the total number of branches; labels beyond it are dropped (warning).
        drop_other : bool
            After the last label's branch, remove the unseeded 'other' branches and retrain,
            so that every frame goes to a labelled class (the paper's loop ends when no
            recurrent phrase is left uncovered, §2.2.1 step v).

        Returns
        -------
        self
        """
        self._check_params()
        X = _check_X(X)
        lengths = _check_lengths(lengths, len(X))
        n, n_other = int(self.n_states), int(self.n_branches) - 1
        if n_other < 1:
            raise ParameterError(f'semi-supervised training needs n_branches >= 2 (one seeded '
                                 f'and n_branches - 1 other); got {self.n_branches}.')
        spans = _check_seeds(seeds, lengths, n)
        labels = list(dict.fromkeys(lab for lab, _, _ in spans))
        if 'rest' in labels:
            labels.remove('rest')
            labels.insert(0, 'rest')
        if max_branches is not None:
            cap = _positive_int('max_branches', max_branches) - n_other
            if cap < 1:
                raise ParameterError(f'max_branches = {max_branches} leaves no seeded branch '
                                     f'beside {n_other} other; use at least {n_other + 1}.')
            if len(labels) > cap:
                warnings.warn(f'max_branches = {max_branches}: dropping seed labels '
                              f'{labels[cap:]}', stacklevel=2)
                labels = labels[:cap]
                spans = [s for s in spans if s[0] in labels]
        if len(X) < (len(labels) + n_other) * n:
            raise ParameterError(f'X has {len(X)} frames; {len(labels) + n_other} branches of '
                                 f'{n} states need at least {(len(labels) + n_other) * n}.')
        owner = _seed_frames(spans, labels, len(X))
        decoded = None
        for k in range(len(labels)):
            self._grow(X, lengths, spans, labels, owner, k, n_other, decoded)
            decoded = self._pinned_fit(X, lengths, owner, k + 1)
            _log.info('semi-supervised step %d (%s): frames per branch %s', k, labels[k],
                      np.bincount(decoded, minlength=k + 1 + n_other).tolist())
        if drop_other:
            self._drop_other(len(labels))
            self._pinned_fit(X, lengths, owner, len(labels))
        return self

    def _pinned_fit(self, X, lengths, owner, n_seeded: int) -> np.ndarray:
        """Baum-Welch with every seed frame pinned to its branch; return the decoding."""
        n = int(self.n_states)
        penalty = np.zeros((len(X), self.n_branches_ * n))
        for j in range(n_seeded):
            rows = owner == j
            penalty[np.ix_(rows, np.arange(penalty.shape[1]))] = -_PIN_PENALTY
            penalty[np.ix_(rows, np.arange(j * n, (j + 1) * n))] = 0.0
        self.hmm_.penalty = penalty
        try:
            self.hmm_.fit(X, lengths)
        finally:
            self.hmm_.penalty = None
        return self.predict(X, lengths)

    def _drop_other(self, m: int) -> None:
        """Keep only the m seeded branches (their trained parameters), as §2.2.1 ends."""
        n, old = int(self.n_states), self.hmm_
        p_self, _, _ = split_transmat(old.transmat_, self.n_branches_, n)
        p_state = p_self[:m * n].reshape(m, n).mean(axis=1) if n > 1 else np.full(m, 0.5)
        raw = old._covars_ if self.covariance_type == 'tied' else old._covars_[:m * n]
        self.hmm_ = self._make_hmm(m, old.means_[:m * n], raw, _branch_transmat(p_state, n))
        self.n_branches_ = m
        self.branch_names_ = self.branch_names_[:m]

    def without_branches(self, keep) -> 'ParallelBranchHMM':
        """Return a copy with only the branches ``keep``: the model never entering the others.

        Emissions, self-loops and advances of the kept states are unchanged; the exits of a
        kept branch into the removed ones, and the start probabilities of the removed
        branches, are given to the kept branches in proportion to theirs (the kept model is
        the old one conditioned on never entering a removed branch at a branch boundary).
        """
        model, n = self._fitted(), int(self.n_states)
        keep = [int(k) for k in keep]
        if not keep or len(set(keep)) != len(keep) or not all(
                0 <= k < self.n_branches_ for k in keep):
            raise ParameterError(f'keep must list distinct branches of 0..'
                                 f'{self.n_branches_ - 1}; got {keep}.')
        states = np.concatenate([np.arange(k * n, (k + 1) * n) for k in keep])
        p_self, p_adv, p_exit = split_transmat(model.transmat_, self.n_branches_, n)
        p_exit = p_exit[np.ix_(keep, keep)]
        leave = 1.0 - p_self[states][n - 1::n] if n > 1 else np.ones(len(keep))
        total = p_exit.sum(axis=1, keepdims=True)
        p_exit = np.divide(p_exit * leave[:, None], total, out=np.full_like(p_exit, 0.0),
                           where=total > 0)
        empty = total[:, 0] <= 0
        p_exit[empty] = leave[empty, None] / len(keep)
        raw = model._covars_ if self.covariance_type == 'tied' else model._covars_[states]
        out = copy.copy(self)
        out.hmm_ = self._make_hmm(len(keep), model.means_[states], np.array(raw, copy=True),
                                  join_transmat(p_self[states], p_adv[states], p_exit, n))
        start = model.startprob_[states]
        out.hmm_.startprob_ = start / start.sum() if start.sum() > 0 else out.hmm_.startprob_
        out.n_branches_ = len(keep)
        out.branch_names_ = [self.branch_names_[k] for k in keep]
        return out

    def _grow(self, X, lengths, spans, labels, owner, k, n_other, decoded) -> None:
        """Build the model of step k: labels[:k+1] seeded, then n_other 'other' branches."""
        n, d = int(self.n_states), X.shape[1]
        m = k + 1 + n_other
        old = getattr(self, 'hmm_', None) if decoded is not None else None
        fb_means = np.tile(X.mean(axis=0), (m * n, 1))
        fb_covs = np.tile(np.atleast_2d(np.cov(X.T)) + self.min_covar * np.eye(d),
                          (m * n, 1, 1))
        p_state = np.full(m, 0.5)
        if old is not None:  # trained seeded branches keep their parameters
            fb_means[:k * n] = old.means_[:k * n]
            fb_covs[:k * n] = old.covars_[:k * n]
            p_self, _, _ = split_transmat(old.transmat_, k + n_other, n)
            p_state[:k] = p_self[:k * n].reshape(k, n).mean(axis=1) if n > 1 else 0.5
        state = np.full(len(X), -1)
        mine = [s for s in spans if s[0] == labels[k]]
        bounds = [(a, b) for _, a, b in mine]
        state_k = _assign(bounds, np.full(len(bounds), k), n, len(X))
        state[state_k >= 0] = state_k[state_k >= 0]
        p_state[k] = _p_from_duration(np.mean([b - a for a, b in bounds]) / n)
        free = (owner < 0) | (owner > k)
        if decoded is not None:
            free &= decoded >= k
        bounds = _segments(free, lengths, 2 * n, n)
        if len(bounds) >= n_other:
            branch = _cluster(_descriptors(X, bounds, n), n_other,
                              _seed_int(self.random_state)) + k + 1
            st = _assign(bounds, branch, n, len(X))
            state[st >= 0] = st[st >= 0]
            p_state[k + 1:] = _p_from_duration(2.0)
        means, covars = _state_params(X, state, m * n, self.covariance_type, self.min_covar,
                                      fallback=(fb_means, fb_covs))
        self.hmm_ = self._make_hmm(m, means, covars, _branch_transmat(p_state, n))
        self.n_branches_ = m
        self.branch_names_ = labels[:k + 1] + [f'other_{j}' for j in range(n_other)]

    # -- decoding ------------------------------------------------------------------------------

    def viterbi_params(self) -> tuple:
        """Return (log_start (S,), log_self (S,), log_adv (S,), log_exit (M, M)) for Viterbi."""
        model = self._fitted()
        p_self, p_adv, p_exit = split_transmat(model.transmat_, self.n_branches_, self.n_states)
        return (_safe_log(model.startprob_), _safe_log(p_self), _safe_log(p_adv),
                _safe_log(p_exit))

    def loglik(self, X) -> np.ndarray:
        """Emission log-likelihood of each frame under each state [shape=(n_frames, S)]."""
        return self._fitted().loglik(_check_X(X, self.n_features_))

    def predict_states(self, X, lengths=None) -> np.ndarray:
        """Viterbi path of the expanded model [shape=(n_frames,), state m·N + n]."""
        X = _check_X(X, self.n_features_)
        lengths = _check_lengths(lengths, len(X))
        params = self.viterbi_params()
        out, start = np.empty(len(X), dtype=int), 0
        for n in lengths:
            path, lp = _viterbi(*params, int(self.n_states), self.hmm_.loglik(X[start:start + n]))
            if not np.isfinite(lp):
                raise DecodingError(f'no state path explains the sequence at frame {start}.')
            out[start:start + n] = path
            start += n
        return out

    def predict(self, X, lengths=None) -> np.ndarray:
        """Frame-level branch labels of the Viterbi path (eq. 5) [shape=(n_frames,)]."""
        return self.predict_states(X, lengths) // int(self.n_states)

    def predict_segments(self, X, lengths=None) -> list:
        """Viterbi segments: per sequence a list of (branch, start_frame, n_frames).

        start_frame counts from the start of its sequence; the segments of a sequence tile
        it. A new segment starts wherever the path enters a branch's first state from a last
        state, also when it re-enters the same branch (with N = 1 those re-entries are
        indistinguishable from self-loops, so runs of one branch are one segment).
        """
        lengths = _check_lengths(lengths, len(np.asarray(X)))
        states = self.predict_states(X, lengths)
        n = int(self.n_states)
        out, start = [], 0
        for length in lengths:
            s = states[start:start + length]
            new = np.ones(length, dtype=bool)
            new[1:] = (s[1:] // n != s[:-1] // n) | ((s[1:] % n == 0) & (s[1:] != s[:-1]))
            begins = np.flatnonzero(new)
            sizes = np.diff(np.append(begins, length))
            out.append([(int(s[b] // n), int(b), int(z)) for b, z in zip(begins, sizes)])
            start += length
        return out

    def score(self, X, lengths=None) -> float:
        """Log-likelihood of X under the model [nats], summed over sequences."""
        X = _check_X(X, self.n_features_)
        lengths = _check_lengths(lengths, len(X))
        model = self._fitted()
        p_self, p_adv, p_exit = split_transmat(model.transmat_, self.n_branches_, self.n_states)
        with np.errstate(divide='ignore'):                # a zero probability: log 0 = -inf
            logs = [np.log(p) for p in (model.startprob_, p_self, p_adv, p_exit)]
        total, start = 0.0, 0
        for n in lengths:
            lp = _log_forward(*logs, int(self.n_states),
                              model.loglik(X[start:start + n]))[1]
            total += lp
            start += n
        return float(total)

    # -- model file ----------------------------------------------------------------------------

    def to_dict(self) -> dict:
        """Return the fitted model as a dict of plain numpy arrays (no objects, no pickle)."""
        model = self._fitted()
        return {'format': np.array(_FORMAT), 'n_branches': np.array(self.n_branches_),
                'n_states': np.array(int(self.n_states)),
                'covariance_type': np.array(self.covariance_type),
                'min_covar': np.array(float(self.min_covar)),
                'n_iter': np.array(int(self.n_iter)), 'tol': np.array(float(self.tol)),
                'init': np.array(self.init),
                'branch_names': np.array(self.branch_names_, dtype=str),
                'startprob': model.startprob_.copy(), 'transmat': model.transmat_.copy(),
                'means': model.means_.copy(), 'covars': np.array(model._covars_)}

    @classmethod
    def from_dict(cls, d: dict) -> 'ParallelBranchHMM':
        """Rebuild a model written by :meth:`to_dict`; ModelFileError if it is not one."""
        try:
            if int(d['format']) > _FORMAT:
                raise ModelFileError(f'parallel-branch HMM format {int(d["format"])} is newer '
                                     f'than this code reads ({_FORMAT}); upgrade gesture_synth.')
            m, n = int(d['n_branches']), int(d['n_states'])
            names = [str(x) for x in np.asarray(d['branch_names']).tolist()]
            self = cls(m, n, covariance_type=str(d['covariance_type']),
                       n_iter=int(d['n_iter']), tol=float(d['tol']),
                       min_covar=float(d['min_covar']), init=str(d['init']),
                       branch_names=names)
            self._check_params()
            transmat = np.asarray(d['transmat'], dtype=float)
            means = np.asarray(d['means'], dtype=float)
            if transmat.shape != (m * n, m * n) or means.shape[0] != m * n or len(names) != m:
                raise ModelFileError(f'parallel-branch HMM arrays do not fit {m} branches of '
                                     f'{n} states: transmat {transmat.shape}, means '
                                     f'{means.shape}, {len(names)} names.')
            if (transmat[~topology_mask(m, n)] != 0).any():
                raise ModelFileError('parallel-branch HMM transmat allows transitions the '
                                     'parallel-branch topology forbids.')
            covars = np.asarray(d['covars'], dtype=float)
            if self.covariance_type in DIAGONAL_TYPES:   # decoding needs no hmmlearn
                hmm_ = BranchGaussians(self.covariance_type, d['startprob'], transmat, means,
                                       covars)
            else:
                hmm_ = self._make_hmm(m, means, covars, transmat)
                hmm_.startprob_ = np.asarray(d['startprob'], dtype=float)
                hmm_._check()
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ModelFileError):
                raise
            raise ModelFileError(f'not a parallel-branch HMM dict: {exc}') from exc
        self.hmm_ = hmm_
        self.n_branches_ = m
        self.branch_names_ = names
        return self
