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
per Baum–Welch iteration. Frame probabilities are rescaled per frame by the best reachable
state; the backward pass falls back to log space where the scaled one underflows.
"""

import numpy as np

from gesture_synth.kernels import kernel


# ---------------------------------------------------------------------------------------------
# numba kernels over the block structure (plain float64 arrays of one sequence)
# ---------------------------------------------------------------------------------------------

@kernel('f8[::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1]')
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


@kernel('f8[:,::1], f8[::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1]')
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


@kernel()
def _logaddexp(a, b):
    m = max(a, b)
    if m == -np.inf:
        return -np.inf
    return m + np.log(np.exp(a - m) + np.exp(b - m))


@kernel('f8[:,::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1]')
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


@kernel()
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

    The scaled passes keep each frame's probabilities relative to its best state, so a state
    whose forward mass falls below the float range (e^-745) is lost even when later frames
    would favour it by more than that: pinned seed frames (−1000 nats elsewhere) did so,
    and the scaled likelihood came out 18,414 nats low on the shipped model's corpus.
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


@kernel('f8[::1], f8[::1], f8[::1], f8[:,::1], i8, f8[:,::1], f8[::1]')
def _lost_mass(startprob, p_self, p_adv, p_exit, n_states, loglik, shift) -> bool:
    """Whether a frame is explained by a reachable state e^700 better than the scaled pass saw.

    ``shift`` is each frame's best log-likelihood among the states the scaled forward pass
    still held; a structurally reachable state far above it means a path was lost to
    underflow.
    """
    n_frames, n_total = loglik.shape
    for t in range(n_frames):
        top = -np.inf
        for s in range(n_total):
            if loglik[t, s] > top and (t > 0 or startprob[s] > 0.0):
                top = loglik[t, s]
        if top - shift[t] > 700.0:
            return True
    return False


def _forward_backward(startprob, p_self, p_adv, p_exit, n_states, loglik):
    """Forward-backward over the parallel-branch structure.

    Returns the log-likelihood, the state posteriors [shape=(T, S)] and the expected
    transition counts split as self-loops (S,), advances (S,) and exits (M, M); a
    log-likelihood of -inf when no state path explains the frames. Scaled passes, and the
    log-space ones (:func:`_log_forward_backward`) where the scaled forward lost a path.
    """
    log_prob, gamma, shift = _forward(startprob, p_self, p_adv, p_exit, n_states, loglik)
    n_br = loglik.shape[1] // n_states
    if np.isfinite(log_prob) and _lost_mass(startprob, p_self, p_adv, p_exit, n_states,
                                            loglik, shift):
        return _log_forward_backward(startprob, p_self, p_adv, p_exit, n_states, loglik)
    if not np.isfinite(log_prob):
        return (-np.inf, gamma, np.zeros(loglik.shape[1]), np.zeros(loglik.shape[1]),
                np.zeros((n_br, n_br)))
    filtered = gamma.copy()
    ok, n_self, n_adv, n_exit = _backward(gamma, shift, p_self, p_adv, p_exit, n_states, loglik)
    if not ok:
        gamma = filtered
        n_self, n_adv, n_exit = _backward_log(gamma, p_self, p_adv, p_exit, n_states, loglik)
    return log_prob, gamma, n_self, n_adv, n_exit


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
