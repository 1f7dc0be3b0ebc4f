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

"""Benchmark: HSMM decoding of an hour of prosody frames (144000 × 25 ms), offline and live.

Peers, on the same model and the same labels, in the same run:

- hmmlearn ``CategoricalHMM`` Viterbi on the equivalent expanded-state HMM (each gesture
  state j becomes D count-down sub-states (j, r), r = frames left); its dense transmat is
  (M·D)², so it is timed on a short input and extrapolated linearly to the hour.
- gaussian-hsmm (``GaussianHSMM._viterbi``, its explicit-duration Viterbi, fed our log
  emissions and log duration pmfs directly), O(T·M²·D) numpy: short input, extrapolated.
- a plain numpy O(T·M²·D) reference of eq. 17: short input, extrapolated.

Usage: ``python benchmarks/bench_decode.py [--quick]``.
"""

import argparse
import os
import time

import numpy as np

from gesture_synth.model.hsmm import HSMM
from gesture_synth.model.hsmm_incremental import IncrementalDecoder

HOUR = 144000
D_MAX = 400
K = 16


def make_model(m: int, rng: np.random.Generator) -> HSMM:
    """Return a dense random gesture model with bell-shaped duration pmfs of 0.5–5 s."""
    n = np.arange(1, D_MAX + 1)
    mu = rng.uniform(20, 200, size=m)
    D = np.exp(-0.5 * ((n[None] - mu[:, None]) / (0.4 * mu[:, None])) ** 2) + 1e-6
    A = rng.random((m, m)) + 0.05
    np.fill_diagonal(A, 0.0)
    B = rng.dirichlet(np.ones(K), size=m)
    norm = (lambda x: x / x.sum(axis=-1, keepdims=True))
    return HSMM(norm(rng.random(m)), norm(A), B, norm(D))


def timed(fn, repeat: int = 1) -> float:
    """Best wall time of fn() over repeat runs [s]."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def steady_rate(fn, dn: int) -> float:
    """Seconds per frame of fn(n) once n > D_MAX: (time(D_MAX + dn) − time(D_MAX)) / dn."""
    return max(timed(lambda: fn(D_MAX + dn)) - timed(lambda: fn(D_MAX)), 0.0) / dn


def naive_numpy(h: HSMM, labels: np.ndarray) -> float:
    """Eq. 17 as written, O(T·M²·D) per sequence, numpy over (τ, i); returns the log-lik."""
    T, M, D = len(labels), h.n_states, h.d_max
    with np.errstate(divide='ignore'):
        lb = np.log(h.B)[:, labels].T                       # (T, M)
    cum = np.vstack([np.zeros(M), np.cumsum(lb, axis=0)])
    psi = np.full((T + 1, M), -np.inf)
    for t in range(1, T + 1):
        tau = np.arange(1, min(D, t) + 1)
        s = t - tau
        emit = cum[t] - cum[s]                              # (τ, j)
        enter = np.where((s == 0)[:, None], h.log_pi[None, :],
                         (psi[s][:, :, None] + h.log_A[None]).max(axis=1))
        psi[t] = (enter + h.log_D[:, tau - 1].T + emit).max(axis=0)
    return float(psi[T].max())


def expanded_hmm(h: HSMM):
    """Return the HSMM as a CategoricalHMM over M·D count-down states (state j*D + r-1, r left)."""
    from hmmlearn.hmm import CategoricalHMM
    M, D = h.n_states, h.d_max
    N = M * D
    start = (h.pi[:, None] * h.D).ravel()
    trans = np.zeros((N, N))
    for j in range(M):
        for r in range(2, D + 1):
            trans[j * D + r - 1, j * D + r - 2] = 1.0
        trans[j * D, :] = (h.A[j][:, None] * h.D).ravel()
    model = CategoricalHMM(n_components=N, n_features=h.n_labels, implementation='log')
    model.startprob_ = start
    model.transmat_ = trans
    model.emissionprob_ = np.repeat(h.B, D, axis=0)
    return model


def gaussian_hsmm_peer(h: HSMM):
    """Return a gaussian_hsmm.GaussianHSMM carrying our π, A, D; emissions are fed as log b."""
    from gaussian_hsmm import GaussianHSMM
    g = GaussianHSMM(n_components=h.n_states, max_duration=h.d_max)
    g.startprob_ = h.pi
    g.transmat_ = h.A
    with np.errstate(divide='ignore'):
        g._log_duration_probs_ = np.hstack([np.full((h.n_states, 1), -np.inf), h.log_D])
    return g


def run(quick: bool) -> str:
    """Time every decoder and return the Markdown table (ratios against our offline decode)."""
    rng = np.random.default_rng(2016)
    rows = []
    for m in (7, 40):
        h = make_model(m, rng)
        labels = np.concatenate([h.sample(200, rng)[1] for _ in range(60)])
        while len(labels) < HOUR:
            labels = np.concatenate([labels, labels])
        labels = labels[:HOUR]
        h.decode(labels[:1000])                             # compile / load the numba cache
        n_ours = HOUR if (m == 7 or not quick) else HOUR // 10
        t_ours = timed(lambda: h.decode(labels[:n_ours]), repeat=1 if quick else 3)
        ours = t_ours * HOUR / n_ours
        ll_short = h.decode(labels[:600])[1]
        note = ('timed on the full hour' if n_ours == HOUR
                else f'{n_ours} frames, ×{HOUR // n_ours}')
        rows.append(('gesture_synth `HSMM.decode` (numba, O(T·M·(M+D)))', m, ours, 1.0, note))

        # peers in O(T·M²·D): the steady per-frame cost (t > D) from two input lengths
        g = gaussian_hsmm_peer(h)
        with np.errstate(divide='ignore'):
            le = np.log(h.B)[:, labels].T
        dn = (200 if m == 7 else 50) // (2 if quick else 1)
        rate = steady_rate(lambda n: g._viterbi(le[:n]), dn)
        agree = abs(g._viterbi(le[:600])[1] - ll_short) < 1e-6 if not quick else None
        rows.append(('gaussian-hsmm 0.1.0 `_viterbi` (numpy, O(T·M²·D))', m, rate * HOUR,
                     rate * HOUR / ours, f'{D_MAX} and {D_MAX + dn} frames, extrapolated'
                     + ('' if agree is None else f'; same log-lik as ours: {agree}')))
        rate = steady_rate(lambda n: naive_numpy(h, labels[:n]), dn)
        if not quick:
            assert abs(naive_numpy(h, labels[:600]) - ll_short) < 1e-6
        rows.append(('numpy reference of eq. 17 (O(T·M²·D))', m, rate * HOUR,
                     rate * HOUR / ours, f'{D_MAX} and {D_MAX + dn} frames, extrapolated'))

        if m == 40 and quick:
            rows.append(('hmmlearn 0.3.3 CategoricalHMM, expanded 16000 states', m, np.nan,
                         np.nan, 'not run in --quick (dense transmat of 2 GB)'))
        else:
            n = 40 if m == 7 else 3
            model = expanded_hmm(h)
            X = labels[:n, None]
            t = timed(lambda: model.decode(X, algorithm='viterbi'))
            rows.append((f'hmmlearn 0.3.3 CategoricalHMM, expanded {m * D_MAX} states', m,
                         t * HOUR / n, t * HOUR / n / ours,
                         f'{n} frames, extrapolated (dense (M·D)² transmat)'))
            del model

    for lag in (80, 400):
        h = make_model(7, rng)
        labels = h.sample(60 if quick else 200, rng)[1][:5000 if quick else 40000]
        dec = IncrementalDecoder(h, lag)
        for x in labels[:500]:
            dec.push(x)
        ts = np.empty(len(labels) - 500)
        cpu = np.empty(len(labels) - 500)
        for i, x in enumerate(labels[500:]):
            t0, c0 = time.perf_counter(), time.thread_time()
            dec.push(x)
            ts[i], cpu[i] = time.perf_counter() - t0, time.thread_time() - c0
        rows.append((f'`IncrementalDecoder.push`, lag {lag} frames ({lag * 0.025:g} s)', 7,
                     float(np.sum(ts)) * HOUR / len(ts), np.nan,
                     f'per frame wall: median {np.median(ts) * 1e6:.0f} µs, '
                     f'p99 {np.percentile(ts, 99) * 1e6:.0f} µs, max {ts.max() * 1e3:.1f} ms; '
                     f'CPU p99 {np.percentile(cpu, 99) * 1e6:.0f} µs ({len(ts)} frames)'))
    out = ['| decoder | M | s per hour (144000 frames, D = 400) | × ours | how |',
           '|---|---|---|---|---|']
    for name, m, t, ratio, note in rows:
        ts = 'n/a' if np.isnan(t) else f'{t:.3g}'
        rs = '' if np.isnan(ratio) else f'{ratio:.3g}'
        out.append(f'| {name} | {m} | {ts} | {rs} | {note} |')
    out.append('')
    out.append(f'Load average while running: {os.getloadavg()[0]:.1f} on {os.cpu_count()} '
               'cores (wall times include preemption by other work).')
    out.append('chadhmm was not measured: `pip install chadhmm` pulls torch and the CUDA '
               'wheels (several GB).')
    return '\n'.join(out)


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='CI smoke run (< 1 min)')
    print(run(parser.parse_args().quick))
