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

"""Frame-by-frame branch labels from a fitted parallel-branch HMM (eq. 5, live timing).

Fixed-lag Viterbi: every pushed frame advances the Viterbi recursion by one step; frame
t − L is then committed from the traceback of the current best state, and earlier whenever
all survivor paths agree on a frame (partial traceback on convergence: such frames are
exactly the offline Viterbi's). A committed label never changes. Memory is constant: a ring
buffer of L + 1 back-pointer rows. With L ≥ T and a final :meth:`OnlineLabeller.flush`, the
labels equal :meth:`ParallelBranchHMM.predict`.
"""

import logging

import numpy as np

from gesture_synth.kernels import kernel
from gesture_synth.model._branch_kernels import viterbi_step
from gesture_synth.model.clustering import ParallelBranchHMM
from gesture_synth.errors import ParameterError

_log = logging.getLogger(__name__)


@kernel('f8[::1], f8[:,::1], f8[:,::1], f8[::1], f8[::1]')
def _loglik_diag(x, means, prec, const, out):
    """Diagonal Gaussian log-densities of one frame under every state."""
    n_total, n_feat = means.shape
    for s in range(n_total):
        q = 0.0
        for d in range(n_feat):
            z = x[d] - means[s, d]
            q += z * z * prec[s, d]
        out[s] = -0.5 * (q + const[s])


@kernel('f8[::1], f8[:,::1], f8[:,:,::1], f8[::1], f8[::1]')
def _loglik_full(x, means, chol, const, out):
    """Full Gaussian log-densities; chol[s] is the lower Cholesky factor of the precision."""
    n_total, n_feat = means.shape
    for s in range(n_total):
        q = 0.0
        for j in range(n_feat):  # (L^T z)_j = sum_{i >= j} L[i, j] z_i
            v = 0.0
            for i in range(j, n_feat):
                v += chol[s, i, j] * (x[i] - means[s, i])
            q += v * v
        out[s] = -0.5 * (q + const[s])


@kernel('i8, f8[::1], f8[::1], f8[::1], i4[:,::1], f8[::1], f8[::1], f8[::1], f8[:,::1], i8')
def _advance(t, ll, delta, scratch, psi, log_start, log_self, log_adv, log_exit, n_states):
    """Take frame t into the recursion; the result is left in delta."""
    ring = psi.shape[0]
    if t == 0:
        for s in range(delta.shape[0]):
            delta[s] = log_start[s] + ll[s]
        return
    viterbi_step(delta, ll, log_self, log_adv, log_exit, n_states, scratch, psi[t % ring])
    delta[:] = scratch


@kernel('i8, i8, i8, f8[::1], i4[:,::1], i8, b1, i8[::1], i8[::1]')
def _commit(last, committed, lag, delta, psi, n_states, final, frames, labels):
    """Commit frames committed..upto; return how many (written to frames/labels).

    upto is last − lag, or the latest frame on which every survivor agrees, or last itself
    when ``final``.
    """
    ring = psi.shape[0]
    n_total = delta.shape[0]
    upto = last if final else last - lag
    if not final:
        cur = np.arange(n_total)
        for tau in range(last, committed - 1, -1):
            same = True
            for s in range(1, n_total):
                if cur[s] != cur[0]:
                    same = False
                    break
            if same:
                upto = max(upto, tau)
                break
            if tau > committed:
                row = psi[tau % ring]
                for s in range(n_total):
                    cur[s] = row[cur[s]]
    if upto < committed:
        return 0
    state = np.argmax(delta)
    count = upto - committed + 1
    for tau in range(last, committed - 1, -1):
        if tau <= upto:
            frames[tau - committed] = tau
            labels[tau - committed] = state // n_states
        if tau > committed:
            state = psi[tau % ring][state]
    return count


class OnlineLabeller:
    """Fixed-lag online Viterbi labeller over a fitted :class:`ParallelBranchHMM`.

    Parameters
    ----------
    model : ParallelBranchHMM
        A fitted model.
    lag_frames : int
        L, the most frames a label may wait before it is committed (>= 0). Every frame t is
        committed at the latest when frame t + L is pushed.
    """

    def __init__(self, model: ParallelBranchHMM, lag_frames: int):
        if not isinstance(model, ParallelBranchHMM) or not hasattr(model, 'hmm_'):
            raise ParameterError(f'model must be a fitted ParallelBranchHMM; got {model!r}.')
        if isinstance(lag_frames, bool) or not isinstance(lag_frames, (int, np.integer)) \
                or lag_frames < 0:
            raise ParameterError(f'lag_frames must be an integer >= 0; got {lag_frames!r}.')
        self.model = model
        self.lag_frames = int(lag_frames)
        self._n_states = int(model.n_states)
        self._params = model.viterbi_params()
        self._emission = self._emission_params(model)
        n_total = model.n_branches_ * self._n_states
        self._psi = np.zeros((self.lag_frames + 1, n_total), dtype=np.int32)
        self._delta = np.empty(n_total)
        self._scratch = np.empty(n_total)
        self._ll = np.empty(n_total)
        self._frames = np.empty(self.lag_frames + 1, dtype=np.int64)
        self._labels = np.empty(self.lag_frames + 1, dtype=np.int64)
        self.reset()

    @staticmethod
    def _emission_params(model) -> tuple:
        means = np.ascontiguousarray(model.means_, dtype=float)
        n_feat = means.shape[1]
        full = model.hmm_.covars_  # (S, D, D) whatever the covariance type
        if model.covariance_type in ('diag', 'spherical'):
            var = np.ascontiguousarray(np.diagonal(full, axis1=1, axis2=2))
            const = n_feat * np.log(2 * np.pi) + np.log(var).sum(axis=1)
            return _loglik_diag, means, 1.0 / var, const
        chol = np.ascontiguousarray(np.linalg.cholesky(np.linalg.inv(full)))
        const = n_feat * np.log(2 * np.pi) \
            - 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
        return _loglik_full, means, chol, const

    def reset(self) -> None:
        """Forget the stream; the next push is frame 0 of a new sequence."""
        self._t = 0
        self._committed = 0

    @property
    def n_pushed(self) -> int:
        """Frames pushed since the last reset."""
        return self._t

    def push(self, x) -> list:
        """Take one feature frame; return the (frame_index, branch) pairs committed now.

        Parameters
        ----------
        x : array_like [shape=(n_features,)]
            The next feature frame.

        Returns
        -------
        list of (int, int)
            Newly committed frames in increasing order (often one, sometimes none or several).
        """
        x = np.asarray(x, dtype=float)
        n_feat = self.model.n_features_
        if x.shape != (n_feat,) or not np.isfinite(x).all():
            raise ParameterError(f'push expects {n_feat} finite features; got shape {x.shape}'
                                 f'{"" if np.isfinite(x).all() else " with non-finite values"}.')
        kernel, means, prec, const = self._emission
        kernel(x, means, prec, const, self._ll)
        _advance(self._t, self._ll, self._delta, self._scratch, self._psi, *self._params,
                 self._n_states)
        self._t += 1
        return self._take(final=False)

    def flush(self) -> list:
        """Commit every frame still pending (end of stream) and reset."""
        out = self._take(final=True) if self._t > self._committed else []
        self.reset()
        return out

    def _take(self, final: bool) -> list:
        count = _commit(self._t - 1, self._committed, self.lag_frames, self._delta, self._psi,
                        self._n_states, final, self._frames, self._labels)
        self._committed += count
        return list(zip(self._frames[:count].tolist(), self._labels[:count].tolist()))
