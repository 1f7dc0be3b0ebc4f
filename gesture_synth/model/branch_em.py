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

"""The parallel-branch HMM's training model: an ``hmmlearn`` GaussianHMM, block E-step.

The hmmlearn subclass whose E-step runs :mod:`gesture_synth.model._branch_kernels` (and can
pin seed frames to a branch); hmmlearn does the M-step, the emission densities and the
convergence monitor. Only training imports this module (hmmlearn and scikit-learn take
0.5-0.8 s to import): a model read from a file decodes with
:class:`gesture_synth.model.branch_gaussians.BranchGaussians`.

The E-step's work is per sequence (a take): inside :func:`estep_runner` it runs on a
:class:`~gesture_synth.model.parallel.TakeRunner`'s workers, and its statistics are summed
here in sequence order, as the serial loop sums them, so that the fit does not depend on
where the sequences were processed.
"""

from contextlib import contextmanager
import contextvars
import copy

from hmmlearn import hmm
import numpy as np

from gesture_synth.model._branch_kernels import _log_forward_backward
from gesture_synth.model.branch_gaussians import diagonal_loglik
from gesture_synth.model.branch_hmm import join_transmat, split_transmat, topology_mask
from gesture_synth.errors import DecodingError

#: A state with less posterior mass than this [frames] keeps its previous parameters.
_DEAD_STATE = 1e-3
#: The runner of the E-steps' per-sequence work (None: this process); see estep_runner.
_RUNNER = contextvars.ContextVar('estep_runner', default=None)


@contextmanager
def estep_runner(runner):
    """Run the per-sequence work of every E-step inside the block on ``runner`` (a TakeRunner).

    The statistics are the serial loop's, bit for bit: each sequence's are computed alone
    and summed in sequence order.
    """
    token = _RUNNER.set(runner)
    try:
        yield
    finally:
        _RUNNER.reset(token)


class _BranchGaussianHMM(hmm.GaussianHMM):
    """GaussianHMM whose E-step runs the block-structured kernel (and can pin frames)."""

    def __init__(self, n_branches=1, n_states=1, covariance_type='diag', min_covar=1e-3,
                 n_iter=20, tol=1e-3, random_state=None):
        super().__init__(n_components=n_branches * n_states, covariance_type=covariance_type,
                         min_covar=min_covar, n_iter=n_iter, tol=tol,
                         random_state=random_state, params='stmc', init_params='',
                         implementation='scaling', covars_prior=0.0)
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

        Diagonal (and spherical) densities are two matrix products
        (:func:`~gesture_synth.model.branch_gaussians.diagonal_loglik`); hmmlearn builds a
        (n_frames, S, D) temporary instead, gigabytes at S = 400.
        """
        if self.covariance_type not in ('diag', 'spherical'):
            return np.ascontiguousarray(self._compute_log_likelihood(x), dtype=float)
        return diagonal_loglik(self.means_, self._covars_, x)

    def _do_estep(self, X, lengths):
        """E-step over the blocks; in log space while seed frames are pinned.

        The pinning penalty (1000 nats) lies outside the scaled passes' float range (e^-745):
        a path into the pinned branch that had fallen below it was lost, and the likelihood
        of the shipped model's corpus came out 18,414 nats low in its 12th iteration.
        """
        stats = self._initialize_sufficient_statistics()
        p_self, p_adv, p_exit = split_transmat(self.transmat_, self.n_branches, self.n_states)
        n_self, n_adv = np.zeros_like(p_self), np.zeros_like(p_adv)
        n_exit = np.zeros_like(p_exit)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(int)
        work = [(X[a:a + n], None if self.penalty is None else self.penalty[a:a + n])
                for a, n in zip(starts, lengths)]
        lean = copy.copy(self)          # what a worker needs: no penalty, picklable
        lean.penalty = None
        runner = _RUNNER.get()
        per_sequence = (runner.map(lean.sequence_stats, work, desc='E-step', bar=False)
                        if runner is not None else [lean.sequence_stats(w) for w in work])
        total = 0.0
        for start, (lp, start_post, post_sum, obs, obs2, a, b, e) in zip(starts, per_sequence):
            if not np.isfinite(lp):
                raise DecodingError('Every state path has zero probability for the sequence '
                                    f'at frame {start}; check the features for outliers.')
            n_self += a
            n_adv += b
            n_exit += e
            stats['nobs'] += 1
            stats['start'] += start_post
            stats['post'] += post_sum
            stats['obs'] += obs
            if self.covariance_type in ('spherical', 'diag'):
                stats['obs**2'] += obs2
            else:
                stats['obs*obs.T'] += obs2
            total += lp
        if self.n_states == 1:
            n_self[:] = 0.0
        stats['trans'] = join_transmat(n_self, n_adv, n_exit, self.n_states)
        return stats, total

    def sequence_stats(self, work: tuple) -> tuple:
        """Return one sequence's E-step statistics; ``work`` is (x, penalty or None).

        (log-likelihood, posterior of the first frame, posterior sums, Σ post·x, Σ post·x²
        (or Σ post·x·xᵀ), and the self, advance and exit counts).
        """
        x, penalty = work
        p_self, p_adv, p_exit = split_transmat(self.transmat_, self.n_branches, self.n_states)
        ll = self.loglik(x)
        if penalty is not None:
            ll = ll + penalty
        lp, post, a, b, e = _log_forward_backward(self.startprob_, p_self, p_adv, p_exit,
                                                  self.n_states, ll)
        if self.covariance_type in ('spherical', 'diag'):
            second = post.T @ x ** 2
        else:
            second = np.einsum('ij,ik,il->jkl', post, x, x)
        return lp, post[0], post.sum(axis=0), post.T @ x, second, a, b, e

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
