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
hmmlearn does the M-step, the emission densities and the convergence monitor. The E-step and
Viterbi are numba kernels over the block structure, O(T·(S + M²)) instead of hmmlearn's
O(T·S²): at S = 400 that is the difference between seconds and minutes per iteration.
Frame probabilities are rescaled per frame by the best *reachable* state, so no frame
underflows the way plain scaling does.

Semi-supervised mode (§2.2.1) replaces the paper's manual inspection by a list of labelled
seed spans; see :meth:`ParallelBranchHMM.fit_semi_supervised`.
"""

import logging
import warnings

from hmmlearn import hmm
from numba import njit
import numpy as np
from sklearn.cluster import KMeans

from .errors import DecodingError, ModelFileError, ParameterError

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
#: A state with less posterior mass than this [frames] keeps its previous parameters.
_DEAD_STATE = 1e-3
#: Baum–Welch iterations that each of n_init starts gets before the best one goes on.
_RESTART_ITER = 5
_FORMAT = 1


# ---------------------------------------------------------------------------------------------
# numba kernels over the block structure (plain float64 arrays of one sequence)
# ---------------------------------------------------------------------------------------------

@njit(cache=True)
def _forward(startprob, p_self, p_adv, p_exit, n_states, loglik):
    """Scaled forward pass over the parallel-branch structure.

    Returns the log-likelihood (-inf if no state path explains the frames), the filtered
    state probabilities [shape=(T, S)] and each frame's shift (best reachable log-likelihood).
    """
    n_frames, n_total = loglik.shape
    n_br = n_total // n_states
    gamma = np.zeros((n_frames, n_total))
    shift = np.zeros(n_frames)
    pred = np.empty(n_total)
    inflow = np.empty(n_br)
    log_prob = 0.0
    for t in range(n_frames):
        if t == 0:
            pred[:] = startprob
        else:
            for m2 in range(n_br):
                acc = 0.0
                for m1 in range(n_br):
                    acc += gamma[t - 1, m1 * n_states + n_states - 1] * p_exit[m1, m2]
                inflow[m2] = acc
            for m in range(n_br):
                for n in range(n_states):
                    s = m * n_states + n
                    v = p_self[s] * gamma[t - 1, s]
                    v += inflow[m] if n == 0 else p_adv[s - 1] * gamma[t - 1, s - 1]
                    pred[s] = v
        best = -np.inf
        for s in range(n_total):
            if pred[s] > 0.0 and loglik[t, s] > best:
                best = loglik[t, s]
        if best == -np.inf:
            return -np.inf, gamma, shift
        c = 0.0
        for s in range(n_total):
            v = pred[s] * np.exp(min(loglik[t, s] - best, 0.0))
            gamma[t, s] = v
            c += v
        for s in range(n_total):
            gamma[t, s] /= c
        shift[t] = best
        log_prob += np.log(c) + best
    return log_prob, gamma, shift


@njit(cache=True)
def _backward(gamma, shift, p_self, p_adv, p_exit, n_states, loglik):
    """Backward pass with β rescaled to max 1 per frame; turns ``gamma`` into posteriors.

    β is not divided by the forward scale: when the reachable states explain a frame far
    worse than an unreachable one, 1 / scale overflowed and the posteriors became NaN. The
    posteriors and expected transitions of frame t are normalised by Σ_s γ_t(s) β_t(s),
    whatever β's scale. Returns False where even that underflows (see _backward_log).
    """
    n_frames, n_total = loglik.shape
    n_br = n_total // n_states
    n_self = np.zeros(n_total)
    n_adv = np.zeros(n_total)
    n_exit = np.zeros((n_br, n_br))
    beta = np.ones(n_total)
    new = np.empty(n_total)
    g = np.empty(n_total)
    for t in range(n_frames - 2, -1, -1):
        for s in range(n_total):
            g[s] = np.exp(min(loglik[t + 1, s] - shift[t + 1], 0.0)) * beta[s]
        for m in range(n_br):
            for n in range(n_states):
                s = m * n_states + n
                v = p_self[s] * g[s]
                if n < n_states - 1:
                    v += p_adv[s] * g[s + 1]
                else:
                    for m2 in range(n_br):
                        v += p_exit[m, m2] * g[m2 * n_states]
                new[s] = v
        norm = 0.0
        for s in range(n_total):
            norm += gamma[t, s] * new[s]
        if not norm > 1e-250:                  # underflow: leave it to _backward_log
            return False, n_self, n_adv, n_exit
        for m in range(n_br):
            for n in range(n_states):
                s = m * n_states + n
                a = gamma[t, s] / norm
                n_self[s] += a * p_self[s] * g[s]
                if n < n_states - 1:
                    n_adv[s] += a * p_adv[s] * g[s + 1]
                else:
                    for m2 in range(n_br):
                        n_exit[m, m2] += a * p_exit[m, m2] * g[m2 * n_states]
        top = 0.0
        for s in range(n_total):
            gamma[t, s] *= new[s] / norm
            top = max(top, new[s])
        for s in range(n_total):
            beta[s] = new[s] / top
    return True, n_self, n_adv, n_exit


@njit(cache=True)
def _logaddexp(a, b):
    m = max(a, b)
    if m == -np.inf:
        return -np.inf
    return m + np.log(np.exp(a - m) + np.exp(b - m))


@njit(cache=True)
def _backward_log(gamma, p_self, p_adv, p_exit, n_states, loglik):
    """Run the backward pass in log space: the fallback where :func:`_backward` underflows.

    About six times slower, so it only runs on the sequences that need it.
    """
    n_frames, n_total = loglik.shape
    n_br = n_total // n_states
    ls, la, le = np.log(p_self), np.log(p_adv), np.log(p_exit)
    n_self = np.zeros(n_total)
    n_adv = np.zeros(n_total)
    n_exit = np.zeros((n_br, n_br))
    lbeta = np.zeros(n_total)
    new = np.empty(n_total)
    lg = np.empty(n_total)
    for t in range(n_frames - 2, -1, -1):
        for s in range(n_total):
            lg[s] = loglik[t + 1, s] + lbeta[s]
        for m in range(n_br):
            for n in range(n_states):
                s = m * n_states + n
                v = ls[s] + lg[s]
                if n < n_states - 1:
                    v = _logaddexp(v, la[s] + lg[s + 1])
                else:
                    for m2 in range(n_br):
                        v = _logaddexp(v, le[m, m2] + lg[m2 * n_states])
                new[s] = v
        lnorm = -np.inf
        for s in range(n_total):
            if gamma[t, s] > 0.0:
                lnorm = _logaddexp(lnorm, np.log(gamma[t, s]) + new[s])
        for m in range(n_br):
            for n in range(n_states):
                s = m * n_states + n
                if gamma[t, s] <= 0.0:
                    continue
                lw = np.log(gamma[t, s]) - lnorm
                n_self[s] += np.exp(lw + ls[s] + lg[s])
                if n < n_states - 1:
                    n_adv[s] += np.exp(lw + la[s] + lg[s + 1])
                else:
                    for m2 in range(n_br):
                        n_exit[m, m2] += np.exp(lw + le[m, m2] + lg[m2 * n_states])
        top = -np.inf
        for s in range(n_total):
            if gamma[t, s] > 0.0:
                gamma[t, s] = np.exp(np.log(gamma[t, s]) + new[s] - lnorm)
            top = max(top, new[s])
        for s in range(n_total):
            lbeta[s] = new[s] - top
    return n_self, n_adv, n_exit


def _forward_backward(startprob, p_self, p_adv, p_exit, n_states, loglik):
    """Forward-backward over the parallel-branch structure.

    Returns the log-likelihood, the state posteriors [shape=(T, S)] and the expected
    transition counts split as self-loops (S,), advances (S,) and exits (M, M); a
    log-likelihood of -inf when no state path explains the frames.
    """
    log_prob, gamma, shift = _forward(startprob, p_self, p_adv, p_exit, n_states, loglik)
    n_br = loglik.shape[1] // n_states
    if not np.isfinite(log_prob):
        return (-np.inf, gamma, np.zeros(loglik.shape[1]), np.zeros(loglik.shape[1]),
                np.zeros((n_br, n_br)))
    filtered = gamma.copy()
    ok, n_self, n_adv, n_exit = _backward(gamma, shift, p_self, p_adv, p_exit, n_states, loglik)
    if not ok:
        gamma = filtered
        n_self, n_adv, n_exit = _backward_log(gamma, p_self, p_adv, p_exit, n_states, loglik)
    return log_prob, gamma, n_self, n_adv, n_exit


@njit(cache=True)
def viterbi_step(delta, loglik_t, log_self, log_adv, log_exit, n_states, out, psi):
    """Advance Viterbi by one frame over the block structure.

    ``out[s] = max_j delta[j] + log A[j, s] + loglik_t[s]`` and ``psi[s]`` its argmax (the
    smallest state index among ties, as hmmlearn's decoder). O(S + M²).
    """
    n_total = delta.shape[0]
    n_br = n_total // n_states
    for m in range(n_br):
        for n in range(n_states):
            s = m * n_states + n
            best = -np.inf
            arg = s
            if n == 0:
                for m1 in range(n_br):
                    j = m1 * n_states + n_states - 1
                    v = delta[j] + log_exit[m1, m]
                    if v > best or (v == best and j < arg):
                        best = v
                        arg = j
            else:
                v = delta[s - 1] + log_adv[s - 1]
                if v > best:
                    best = v
                    arg = s - 1
            v = delta[s] + log_self[s]
            if v > best or (v == best and s < arg):
                best = v
                arg = s
            out[s] = best + loglik_t[s]
            psi[s] = arg


@njit(cache=True)
def _viterbi(log_start, log_self, log_adv, log_exit, n_states, loglik):
    """Return the best state path [shape=(T,)] and its log-probability."""
    n_frames, n_total = loglik.shape
    psi = np.empty((n_frames, n_total), dtype=np.int32)
    delta = log_start + loglik[0]
    out = np.empty(n_total)
    for t in range(1, n_frames):
        viterbi_step(delta, loglik[t], log_self, log_adv, log_exit, n_states, out, psi[t])
        delta, out = out, delta
    path = np.empty(n_frames, dtype=np.int64)
    path[-1] = np.argmax(delta)
    for t in range(n_frames - 1, 0, -1):
        path[t - 1] = psi[t, path[t]]
    return path, delta[path[-1]]


# ---------------------------------------------------------------------------------------------
# The structure: dense expanded matrices <-> (self, advance, exit) blocks
# ---------------------------------------------------------------------------------------------

def topology_mask(n_branches: int, n_states: int) -> np.ndarray:
    """Return the allowed transitions of the expanded model [shape=(S, S), bool], S = M·N."""
    s = n_branches * n_states
    mask = np.eye(s, dtype=bool)
    idx = np.arange(s)
    inner = idx[(idx % n_states) < n_states - 1]
    mask[inner, inner + 1] = True
    last = idx[idx % n_states == n_states - 1]
    mask[np.ix_(last, idx[::n_states])] = True
    return mask


def split_transmat(transmat: np.ndarray, n_branches: int, n_states: int) -> tuple:
    """Split a dense transmat into (p_self (S,), p_adv (S,), p_exit (M, M)).

    With N = 1 the self-loop of a branch is one of its exits, so p_self is 0 there.
    """
    s = n_branches * n_states
    idx = np.arange(s)
    p_exit = transmat[np.ix_(idx[n_states - 1::n_states], idx[::n_states])].copy()
    p_self = np.diag(transmat).copy()
    if n_states == 1:
        p_self[:] = 0.0
    p_adv = np.zeros(s)
    inner = idx[(idx % n_states) < n_states - 1]
    p_adv[inner] = transmat[inner, inner + 1]
    return p_self, p_adv, p_exit


def join_transmat(p_self, p_adv, p_exit, n_states: int) -> np.ndarray:
    """Inverse of :func:`split_transmat`: the dense expanded matrix [shape=(S, S)]."""
    n_branches = p_exit.shape[0]
    s = n_branches * n_states
    idx = np.arange(s)
    out = np.diag(np.asarray(p_self, dtype=float))
    inner = idx[(idx % n_states) < n_states - 1]
    out[inner, inner + 1] = p_adv[inner]
    out[np.ix_(idx[n_states - 1::n_states], idx[::n_states])] += p_exit
    return out


def _safe_log(a: np.ndarray) -> np.ndarray:
    with np.errstate(divide='ignore'):
        return np.log(a)


def initial_transmat(n_branches: int, n_states: int, mean_state_frames: float) -> np.ndarray:
    """Left-to-right transmat with geometric state durations of the given mean [frames].

    Exits are spread uniformly over all branches. No allowed entry is 0 (Baum–Welch could
    never revive it), so the self-loop probability is kept within [0.1, 0.9].
    """
    p = float(np.clip(1.0 - 1.0 / max(mean_state_frames, 1.0), 0.1, 0.9))
    s = n_branches * n_states
    p_self = np.full(s, p)
    p_adv = np.full(s, 1.0 - p)
    p_exit = np.full((n_branches, n_branches), (1.0 - p) / n_branches)
    if n_states == 1:
        p_self[:] = 0.0
        p_exit = np.full((n_branches, n_branches), 1.0 / n_branches)
    return join_transmat(p_self, p_adv, p_exit, n_states)


# ---------------------------------------------------------------------------------------------
# hmmlearn model with the structured E-step
# ---------------------------------------------------------------------------------------------

class _BranchGaussianHMM(hmm.GaussianHMM):
    """GaussianHMM whose E-step runs the block-structured kernel (and can pin frames)."""

    def __init__(self, n_branches=1, n_states=1, covariance_type='diag', min_covar=1e-3,
                 n_iter=20, tol=1e-3, random_state=None):
        super().__init__(n_components=n_branches * n_states, covariance_type=covariance_type,
                         min_covar=min_covar, n_iter=n_iter, tol=tol,
                         random_state=random_state, params='stmc', init_params='',
                         implementation='scaling')
        self.n_branches = n_branches
        self.n_states = n_states
        self.penalty = None  # [shape=(n_frames, S)] added to the log-likelihood while fitting

    def _get_n_fit_scalars_per_param(self):
        """Count free parameters of the structured model (hmmlearn counts a dense S×S)."""
        counts = super()._get_n_fit_scalars_per_param()
        n_total = self.n_components
        counts['s'] = self.n_branches - 1
        counts['t'] = int(topology_mask(self.n_branches, self.n_states).sum()) - n_total
        return counts

    def loglik(self, x: np.ndarray) -> np.ndarray:
        """Return emission log-likelihoods [shape=(n_frames, S)].

        Diagonal (and spherical) densities are two matrix products here; hmmlearn builds a
        (n_frames, S, D) temporary instead, gigabytes at S = 400.
        """
        if self.covariance_type not in ('diag', 'spherical'):
            return np.ascontiguousarray(self._compute_log_likelihood(x), dtype=float)
        var = np.maximum(np.broadcast_to(np.asarray(self._covars_).reshape(
            self.n_components, -1), self.means_.shape), np.finfo(float).tiny)
        centre = self.means_.mean(axis=0)
        xc, mc = x - centre, self.means_ - centre
        prec = 1.0 / var
        const = np.log(2 * np.pi) * x.shape[1] + np.log(var).sum(axis=1) \
            + (mc ** 2 * prec).sum(axis=1)
        quad = (xc ** 2) @ prec.T - 2.0 * xc @ (mc * prec).T
        return np.ascontiguousarray(-0.5 * (quad + const))

    def _do_estep(self, X, lengths):
        stats = self._initialize_sufficient_statistics()
        p_self, p_adv, p_exit = split_transmat(self.transmat_, self.n_branches, self.n_states)
        n_self, n_adv = np.zeros_like(p_self), np.zeros_like(p_adv)
        n_exit = np.zeros_like(p_exit)
        total, start = 0.0, 0
        for n in lengths:
            x = X[start:start + n]
            ll = self.loglik(x)
            if self.penalty is not None:
                ll = ll + self.penalty[start:start + n]
            lp, post, a, b, e = _forward_backward(self.startprob_, p_self, p_adv, p_exit,
                                                  self.n_states, ll)
            if not np.isfinite(lp):
                raise DecodingError('Every state path has zero probability for the sequence '
                                    f'at frame {start}; check the features for outliers.')
            n_self += a
            n_adv += b
            n_exit += e
            stats['nobs'] += 1
            stats['start'] += post[0]
            stats['post'] += post.sum(axis=0)
            stats['obs'] += post.T @ x
            if self.covariance_type in ('spherical', 'diag'):
                stats['obs**2'] += post.T @ x ** 2
            else:
                stats['obs*obs.T'] += np.einsum('ij,ik,il->jkl', post, x, x)
            total += lp
            start += n
        if self.n_states == 1:
            n_self[:] = 0.0
        stats['trans'] = join_transmat(n_self, n_adv, n_exit, self.n_states)
        return stats, total

    def _do_mstep(self, stats):
        dead = stats['post'] < _DEAD_STATE
        if dead.any():  # replace the statistics of unvisited states by their current values
            cov = self.covars_[dead]
            stats['post'][dead] = 1.0
            stats['obs'][dead] = self.means_[dead]
            mm = np.einsum('ij,ik->ijk', self.means_[dead], self.means_[dead])
            if self.covariance_type in ('spherical', 'diag'):
                stats['obs**2'][dead] = np.diagonal(cov + mm, axis1=1, axis2=2)
            else:
                stats['obs*obs.T'][dead] = cov + mm
        empty = stats['trans'].sum(axis=1) < _DEAD_STATE
        stats['trans'][empty] = self.transmat_[empty]
        super()._do_mstep(stats)
        self._floor_covars()

    def _floor_covars(self):
        if self.covariance_type in ('spherical', 'diag'):
            self._covars_ = np.maximum(self._covars_, self.min_covar)
            return
        cov = np.atleast_3d(self._covars_) if self.covariance_type == 'full' \
            else self._covars_[None]
        w, v = np.linalg.eigh(cov)
        cov = np.einsum('sij,sj,skj->sik', v, np.maximum(w, self.min_covar), v)
        self._covars_ = cov if self.covariance_type == 'full' else cov[0]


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
# Initialisation: segments -> k-means -> equal splits -> state statistics
# ---------------------------------------------------------------------------------------------

def _segments(mask: np.ndarray, lengths: np.ndarray, seg_len: int, n_states: int) -> list:
    """Cut the runs of ``mask`` inside each sequence into segments of seg_len frames.

    A run shorter than seg_len but of at least n_states frames is one segment; a tail that is
    too short joins the previous segment. Returns (start, end) pairs into X.
    """
    bounds, offset = [], 0
    for n in lengths:
        m = np.concatenate([[False], mask[offset:offset + n], [False]])
        edges = np.flatnonzero(np.diff(m.astype(np.int8)))
        for a, b in zip(edges[::2], edges[1::2]):
            run = b - a
            if run < n_states:
                continue
            k = max(run // seg_len, 1)
            cuts = [a + i * seg_len for i in range(k)] + [b]
            bounds += [(offset + s, offset + e) for s, e in zip(cuts[:-1], cuts[1:])]
        offset += n
    return bounds


def _descriptors(X: np.ndarray, bounds: list, n_parts: int) -> np.ndarray:
    """Concatenated means of n_parts equal splits of each segment [shape=(n_seg, parts·D)]."""
    out = np.empty((len(bounds), n_parts * X.shape[1]))
    for i, (a, b) in enumerate(bounds):
        parts = np.array_split(np.arange(a, b), n_parts)
        out[i] = np.concatenate([X[p].mean(axis=0) for p in parts])
    return out


def _cluster(desc: np.ndarray, n_clusters: int, seed) -> np.ndarray:
    """k-means labels of the descriptors (standardised per column)."""
    if n_clusters == 1:
        return np.zeros(len(desc), dtype=int)
    z = (desc - desc.mean(axis=0)) / (desc.std(axis=0) + 1e-12)
    km = KMeans(n_clusters=n_clusters, n_init=4, random_state=seed)
    return km.fit_predict(z)


def _assign(bounds: list, branch: np.ndarray, n_states: int, n_frames: int) -> np.ndarray:
    """Give frame t the state of its equal split of its segment; -1 outside every segment."""
    state = np.full(n_frames, -1)
    for (a, b), m in zip(bounds, branch):
        for n, part in enumerate(np.array_split(np.arange(a, b), n_states)):
            state[part] = m * n_states + n
    return state


def _state_params(X: np.ndarray, state: np.ndarray, n_total: int, covariance_type: str,
                  min_covar: float, fallback=None) -> tuple:
    """Means and covariances (hmmlearn's raw form) of the frames assigned to each state.

    A state with fewer than 2 frames takes ``fallback`` (means, full covars) if given, else
    the global mean and covariance.
    """
    d = X.shape[1]
    g_mean, g_cov = X.mean(axis=0), np.atleast_2d(np.cov(X.T)) + min_covar * np.eye(d)
    means = np.tile(g_mean, (n_total, 1))
    covs = np.tile(g_cov, (n_total, 1, 1))
    if fallback is not None:
        means[:], covs[:] = fallback
    for s in range(n_total):
        x = X[state == s]
        if len(x) >= 2:
            means[s] = x.mean(axis=0)
            covs[s] = np.atleast_2d(np.cov(x.T, bias=True)) + min_covar * np.eye(d)
    diag = np.diagonal(covs, axis1=1, axis2=2)
    raw = {'full': covs, 'diag': diag.copy(), 'spherical': diag.mean(axis=1),
           'tied': covs.mean(axis=0)}[covariance_type]
    return means, raw


def _branch_transmat(p_state: np.ndarray, n_states: int) -> np.ndarray:
    """Transmat from per-branch self-loop probabilities, exits uniform over branches."""
    n_br = len(p_state)
    p_self = np.repeat(p_state, n_states)
    p_adv = 1.0 - p_self
    p_exit = np.repeat((1.0 - p_state)[:, None] / n_br, n_br, axis=1)
    if n_states == 1:
        p_self[:] = 0.0
        p_exit = np.full((n_br, n_br), 1.0 / n_br)
    return join_transmat(p_self, p_adv, p_exit, n_states)


def _p_from_duration(frames_per_state) -> np.ndarray:
    """Self-loop probability for a mean state duration [frames], kept off 0 and 1."""
    return np.clip(1.0 - 1.0 / np.maximum(frames_per_state, 1.0), 0.1, 0.9)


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
    hmm_ : hmmlearn GaussianHMM
        The expanded model of S = M·N states (state m·N + n is state n of branch m).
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

    def _make_hmm(self, n_branches, means, covars, transmat) -> _BranchGaussianHMM:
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

    def _initial_model(self, X, lengths, seed: int) -> _BranchGaussianHMM:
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
        total, start = 0.0, 0
        for n in lengths:
            lp = _forward_backward(model.startprob_, p_self, p_adv, p_exit, int(self.n_states),
                                   model.loglik(X[start:start + n]))[0]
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
            hmm_ = self._make_hmm(m, means, np.asarray(d['covars'], dtype=float), transmat)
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
