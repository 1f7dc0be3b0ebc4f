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

"""numba kernels of the parallel-branch HMM: forward-backward and Viterbi over its blocks.

The expanded model of :mod:`gesture_synth.model.clustering` has S = M·N states but only three
kinds of transitions (self-loop, advance, exit from a branch's last state into any branch's
first). These kernels use that block structure, O(T·(S + M²)) per sequence instead of the
O(T·S²) of a dense HMM (hmmlearn's): at S = 400 the difference between seconds and minutes
per Baum–Welch iteration. The forward-backward pass runs in log space: a pass rescaled per
frame by the best state keeps only e^-745 of dynamic range, and a path that falls below it
is lost for good even when later frames favour it. On the ZEGGS take one start in 75 lost
so 810 nats (a scaled E-step gave −1686.6 nats where hmmlearn's log-space score of the same
parameters gives −876.2), its M-step then lowered the true likelihood, and hmmlearn warned
"Model is not converging"; no test of a per-frame underflow bound caught the slow loss.
"""

import numpy as np

from gesture_synth.kernels import kernel


# ---------------------------------------------------------------------------------------------
# numba kernels over the block structure (plain float64 arrays of one sequence)
# ---------------------------------------------------------------------------------------------

@kernel()
def _logaddexp(a, b):
    m = max(a, b)
    if m == -np.inf:
        return -np.inf
    return m + np.log(np.exp(a - m) + np.exp(b - m))


@kernel('f8[::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1]')
def _log_forward(log_start, ls, la, le, n_states, loglik):
    """Forward pass in log space: log α [shape=(T, S)] and the log-likelihood."""
    n_frames, n_total = loglik.shape
    n_br = n_total // n_states
    lalpha = np.full((n_frames, n_total), -np.inf)
    inflow = np.empty(n_br)
    for s in range(n_total):
        lalpha[0, s] = log_start[s] + loglik[0, s]
    for t in range(1, n_frames):
        for m2 in range(n_br):
            acc = -np.inf
            for m1 in range(n_br):
                acc = _logaddexp(acc, lalpha[t - 1, m1 * n_states + n_states - 1] + le[m1, m2])
            inflow[m2] = acc
        for m in range(n_br):
            for n in range(n_states):
                s = m * n_states + n
                v = lalpha[t - 1, s] + ls[s]
                v = _logaddexp(v, inflow[m] if n == 0 else lalpha[t - 1, s - 1] + la[s - 1])
                lalpha[t, s] = v + loglik[t, s]
    total = -np.inf
    for s in range(n_total):
        total = _logaddexp(total, lalpha[n_frames - 1, s])
    return lalpha, total


@kernel('f8[::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1]')
def _log_forward_backward(startprob, p_self, p_adv, p_exit, n_states, loglik):
    """Forward-backward wholly in log space (posteriors of any dynamic range).

    Returns (log-likelihood, posteriors [shape=(T, S)], self-loop counts (S,), advance
    counts (S,), exit counts (M, M)); a log-likelihood of -inf when no state path explains
    the frames. Why log space: see the module docstring (pinned seed frames, −1000 nats
    elsewhere, once cost a scaled pass 18,414 nats on the shipped model's corpus).
    """
    n_frames, n_total = loglik.shape
    n_br = n_total // n_states
    ls, la, le = np.log(p_self), np.log(p_adv), np.log(p_exit)
    lalpha, log_prob = _log_forward(np.log(startprob), ls, la, le, n_states, loglik)
    post = np.zeros((n_frames, n_total))
    n_self = np.zeros(n_total)
    n_adv = np.zeros(n_total)
    n_exit = np.zeros((n_br, n_br))
    if log_prob == -np.inf:
        return log_prob, post, n_self, n_adv, n_exit
    lbeta = np.zeros(n_total)
    new = np.empty(n_total)
    lg = np.empty(n_total)
    for s in range(n_total):
        post[n_frames - 1, s] = np.exp(lalpha[n_frames - 1, s] - log_prob)
    for t in range(n_frames - 2, -1, -1):
        for s in range(n_total):
            lg[s] = loglik[t + 1, s] + lbeta[s]
        for m in range(n_br):
            for n in range(n_states):
                s = m * n_states + n
                base = lalpha[t, s] - log_prob
                v = ls[s] + lg[s]
                n_self[s] += np.exp(base + v)
                if n < n_states - 1:
                    w = la[s] + lg[s + 1]
                    n_adv[s] += np.exp(base + w)
                    v = _logaddexp(v, w)
                else:
                    for m2 in range(n_br):
                        w = le[m, m2] + lg[m2 * n_states]
                        n_exit[m, m2] += np.exp(base + w)
                        v = _logaddexp(v, w)
                new[s] = v
        for s in range(n_total):
            lbeta[s] = new[s]
            post[t, s] = np.exp(lalpha[t, s] + lbeta[s] - log_prob)
    return log_prob, post, n_self, n_adv, n_exit


@kernel()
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


@kernel('f8[::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1]')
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
