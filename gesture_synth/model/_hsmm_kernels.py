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

"""Numba kernels of the explicit-duration Viterbi recursion (eq. 17), shared by both decoders.

The offline decoder (:meth:`gesture_synth.model.hsmm.HSMM.decode`) and the incremental one
(:class:`gesture_synth.model.hsmm_incremental.IncrementalDecoder`) call the very same per-frame
functions on the same ring buffers, so that with an unbounded lag they do bit-identical
arithmetic and return the same path, ties included.

Notation (t counts the frames consumed; a segment from s to t covers frames s..t-1):

- ``C[j]`` = Σ_{k<t, b_j(ξ_k)>0} log b_j(ξ_k): cumulative log emission of state j, where a
  zero-probability frame adds 0 and instead moves ``lz[j]`` (the earliest start allowed for
  a segment of j that ends at t) to just after it; this keeps every difference finite.
- ``G[j, s]`` = E_s(j) − C_j(s), E_s(j) = max_i ψ_s(i) + log a_ij the best score of entering
  state j at frame s (E_0 = log π); stored in a ring of R ≥ D+1 slots, each value written
  twice (slot and slot + R) so that any window of D consecutive starts is contiguous.
- ψ_t(j) = C_j(t) + max_{s} (G[j, s] + log d_j(t − s)), s ∈ [max(t−D, lz_j, c), t−1], c being
  the committed boundary (0 offline). ``ldr[j, k]`` = log d_j(D − k) (reversed), so that the
  inner loop walks both arrays forwards.

Every kernel assumes validated input; Python does the checks.
"""

import numpy as np

from gesture_synth.kernels import kernel

NEG_INF = -np.inf
#: Starts per block of the offline decoder's pruned scan (:func:`durations_pruned`): on the
#: offline hour 16 / 32 / 64 scan 27 / 48 / 79 of 400 starts, 0.27 / 0.25 / 0.25 s.
PRUNE_BLOCK = 32
#: Root codes of the incremental decoder's survivor bookkeeping.
ROOT_DEAD = -1
ROOT_AT_C = -2


@kernel()
def advance(label, lb, bzero, C, lz, t):
    """Add frame t-1 (prosody label ``label``) to the cumulative log emissions C, lz."""
    for j in range(C.shape[0]):
        if bzero[j, label]:
            lz[j] = t
        else:
            C[j] += lb[j, label]


@kernel()
def _argmax_sum(x, i0, y, k0, n):
    """Return max_m x[i0+m] + y[k0+m] over m < n and its first argmax (-1 if all -inf).

    Four independent running maxima (unrolled) break the compare-and-branch chain; ties go
    to the smallest m, as in a plain loop.
    """
    b0 = b1 = b2 = b3 = NEG_INF
    a0 = a1 = a2 = a3 = -1
    n4 = n - n % 4
    for m in range(0, n4, 4):
        v0 = x[i0 + m] + y[k0 + m]
        v1 = x[i0 + m + 1] + y[k0 + m + 1]
        v2 = x[i0 + m + 2] + y[k0 + m + 2]
        v3 = x[i0 + m + 3] + y[k0 + m + 3]
        if v0 > b0:
            b0, a0 = v0, m
        if v1 > b1:
            b1, a1 = v1, m + 1
        if v2 > b2:
            b2, a2 = v2, m + 2
        if v3 > b3:
            b3, a3 = v3, m + 3
    for m in range(n4, n):
        v0 = x[i0 + m] + y[k0 + m]
        if v0 > b0:
            b0, a0 = v0, m
    best, arg = b0, a0
    if b1 > best or (b1 == best and a1 >= 0 and (arg < 0 or a1 < arg)):
        best, arg = b1, a1
    if b2 > best or (b2 == best and a2 >= 0 and (arg < 0 or a2 < arg)):
        best, arg = b2, a2
    if b3 > best or (b3 == best and a3 >= 0 and (arg < 0 or a3 < arg)):
        best, arg = b3, a3
    return best, arg


@kernel('i8, i8, f8[::1], i8[::1], f8[:,::1], i8, f8[:,::1], f8[::1], i8[::1]')
def durations(t, c, C, lz, Gd, R, table, psi, dur):
    """Best segment of each state ending at t: ψ_t (eq. 17's max over τ) and its duration.

    ``table`` is ``ldr`` (duration pmf) or the survival table (right-censored end).
    psi[j] = -inf and dur[j] = 0 where no segment of j can end at t.
    """
    M, D = table.shape
    for j in range(M):
        lo = max(t - D, lz[j], c)
        best, arg = _argmax_sum(Gd[j], lo % R, table[j], D - t + lo, t - lo)
        if arg >= 0:
            psi[j] = best + C[j]
            dur[j] = t - (lo + arg)
        else:
            psi[j] = NEG_INF
            dur[j] = 0


@kernel()
def window_maxima(table, B):
    """Return w[j, k] = max of table[j, k : k + B] (a block's duration bound) [shape=(M, D)]."""
    M, D = table.shape
    out = np.full((M, D), NEG_INF)
    for j in range(M):
        for k in range(D):
            m = NEG_INF
            for q in range(k, min(k + B, D)):
                if table[j, q] > m:
                    m = table[j, q]
            out[j, k] = m
    return out


@kernel()
def durations_pruned(t, C, lz, Gd, R, table, wmax, bmax, B, bounds, psi, dur):
    """:func:`durations` (offline, c = 0) that skips the blocks of starts that cannot win.

    The starts s ∈ [lo, t) fall in blocks of B (s // B). For block b, ``bmax[j, b]`` is the
    largest G[j, s] written in it and ``wmax[j, k0]`` the largest ``table[j, k]`` over the
    block's B durations, so every G[j, s] + table[j, D − t + s] of the block is at most
    their sum: rounded addition is monotone, so the bound holds in floating point. The block
    of the highest bound is scanned first, then every other whose bound is not below the
    best found so far; ties go to the earliest start, as :func:`durations` gives them. The
    same ψ_t and durations to the bit, from 48 of the 400 starts on average (the shipped
    model, the offline hour: 0.70 -> 0.25 s; issue 22).
    """
    M, D = table.shape
    for j in range(M):
        lo = max(t - D, lz[j])
        b0 = lo // B
        n_blocks = (t - 1) // B - b0 + 1
        top, top_bound = -1, NEG_INF
        for q in range(n_blocks):
            b = b0 + q
            bounds[q] = bmax[j, b] + wmax[j, max(D - t + b * B, 0)]
            if bounds[q] > top_bound:
                top, top_bound = q, bounds[q]
        best, arg = NEG_INF, -1
        for r in range(n_blocks + 1 if top >= 0 else 0):
            q = top if r == 0 else r - 1
            if r > 0 and (q == top or bounds[q] < best):
                continue
            b = b0 + q
            s0, s1 = max(b * B, lo), min((b + 1) * B, t)
            v, m = _argmax_sum(Gd[j], s0 % R, table[j], D - t + s0, s1 - s0)
            if m >= 0 and (v > best or (v == best and s0 + m < arg)):
                best, arg = v, s0 + m
        if arg >= 0:
            psi[j] = best + C[j]
            dur[j] = t - arg
        else:
            psi[j] = NEG_INF
            dur[j] = 0


@kernel()
def block_maxima(t, Gd, R, bmax, B):
    """Take the entering scores just written at ring slot t % R into their block's maxima."""
    for j in range(Gd.shape[0]):
        g = Gd[j, t % R]
        if g > bmax[j, t // B]:
            bmax[j, t // B] = g


@kernel('i8, f8[::1], f8[::1], f8[:,::1], f8[:,::1], i8, i8[::1]')
def enter(t, C, psi, la, Gd, R, prev):
    """Best entering score of each state at t (max_i ψ_t(i) + log a_ij), into ring slot t % R."""
    M = psi.shape[0]
    k = t % R
    for j in range(M):
        best = NEG_INF
        arg = -1
        for i in range(M):
            v = psi[i] + la[i, j]
            if v > best:
                best = v
                arg = i
        g = best - C[j] if arg >= 0 else NEG_INF
        Gd[j, k] = g
        Gd[j, k + R] = g
        prev[j] = arg


@kernel('f8[::1], f8[:,::1], i8, i8[::1]')
def enter_start(lpi, Gd, R, prev):
    """Entering scores at frame 0: log π (C = 0 there)."""
    for j in range(lpi.shape[0]):
        Gd[j, 0] = lpi[j]
        Gd[j, R] = lpi[j]
        prev[j] = -1


@kernel('i8[::1], f8[::1], f8[:,::1], f8[:,::1], b1[:,::1], f8[:,::1], f8[:,::1], b1, '
        'i2[:,::1], i2[:,::1]')
def viterbi(labels, lpi, la, lb, bzero, ldr, lsr, right_censored, dur_all, prev_all):
    """Offline explicit-duration Viterbi over a whole sequence (eq. 17, exact).

    Each frame's max over the segment starts skips the blocks of starts that are bounded
    below the best (:func:`durations_pruned`): the same path and scores as the full scan.

    dur_all[t, j] is the duration of the best segment of j ending at t, prev_all[s, j] the
    state that the best entry into j at s comes from (-1 at s = 0) [shape=(T+1, M)].
    Returns the best final state, the duration of the last segment and the log-likelihood
    (state -1 if no path has positive probability).
    """
    T = labels.shape[0]
    M, D = ldr.shape
    R = D + 1
    B = PRUNE_BLOCK
    Gd = np.full((M, 2 * R), NEG_INF)
    bmax = np.full((M, T // B + 1), NEG_INF)
    wmax = window_maxima(ldr, B)
    bounds = np.empty(D // B + 2)
    C = np.zeros(M)
    lz = np.zeros(M, dtype=np.int64)
    psi = np.empty(M)
    dur = np.empty(M, dtype=np.int64)
    prev = np.empty(M, dtype=np.int64)
    enter_start(lpi, Gd, R, prev)
    block_maxima(0, Gd, R, bmax, B)
    prev_all[0, :] = prev
    for t in range(1, T + 1):
        advance(labels[t - 1], lb, bzero, C, lz, t)
        if t == T and right_censored:
            break
        durations_pruned(t, C, lz, Gd, R, ldr, wmax, bmax, B, bounds, psi, dur)
        dur_all[t, :] = dur
        if t < T:
            enter(t, C, psi, la, Gd, R, prev)
            block_maxima(t, Gd, R, bmax, B)
            prev_all[t, :] = prev
    if right_censored:
        durations(T, 0, C, lz, Gd, R, lsr, psi, dur)
    best = NEG_INF
    arg = -1
    for j in range(M):
        if psi[j] > best:
            best = psi[j]
            arg = j
    last = dur[arg] if arg >= 0 else 0
    return arg, last, best


@kernel('i8, i8, f8[::1], i8[::1], f8[:,::1], i8, i8, f8[:,::1], i8[:,::1], i8')
def survivors(t, c, C, lz, Gd, R, Rb, lsr, rootE, thresh):
    """Scan the open segments alive at t (the survivor paths of the incremental decoder).

    A survivor (s, j) is a segment of j that started at s ∈ [max(c, t-D+1, lz_j), t] and can
    still go on past t; its score is the right-censored one, G + C + log P(dur > t − s).
    Returns (common root or -1, number alive, best s, best j, best score, best s ≥ thresh,
    its j).
    """
    M, D = lsr.shape
    common = -3
    n_alive = 0
    bs, bj, bv = -1, -1, NEG_INF
    rs, rj, rv = -1, -1, NEG_INF
    for j in range(M):
        lo = max(t - D + 1, lz[j], c)
        for s in range(lo, t + 1):
            # log P(dur >= t - s + 1) = lsr[j, D - 1 - (t - s)]
            v = Gd[j, s % R] + lsr[j, D - 1 - (t - s)] + C[j]
            if v == NEG_INF:
                continue
            n_alive += 1
            r = rootE[s % Rb, j]
            if common == -3:
                common = r
            elif common != r:
                common = ROOT_DEAD
            if v > bv:
                bs, bj, bv = s, j, v
            if s >= thresh and v > rv:
                rs, rj, rv = s, j, v
    if common < 0:
        common = ROOT_DEAD
    return common, n_alive, bs, bj, bv, rs, rj


@kernel('i8, i8, i8, i8, i8, i8, i8[:,::1], i8[:,::1], f8[:,::1], i8[:,::1], i8[:,::1]')
def roots_at(u, c, qc, R, Rb, M, dur_r, prev_r, Gd, rootP, rootE):
    """Root of the boundary nodes (u, i) and entering nodes (u, j): the first phrase after c.

    A root is encoded as end * M + state of that phrase; ROOT_AT_C marks an entering node at
    c itself (the phrase starting there is the first), ROOT_DEAD a chain not through c.
    """
    k = u % Rb
    if u > c:
        for i in range(M):
            d = dur_r[k, i]
            s = u - d
            if d == 0 or s < c:
                rootP[k, i] = ROOT_DEAD
            else:
                re = rootE[s % Rb, i]
                rootP[k, i] = u * M + i if re == ROOT_AT_C else re
    for j in range(M):
        if Gd[j, u % R] == NEG_INF:
            rootE[k, j] = ROOT_DEAD
        elif u == c:
            p = prev_r[k, j]
            rootE[k, j] = ROOT_AT_C if (c == 0 or p == qc) else ROOT_DEAD
        else:
            p = prev_r[k, j]
            rootE[k, j] = rootP[k, p] if p >= 0 else ROOT_DEAD


@kernel('i8, i8, i8, i8, i8, i8, i8[:,::1], i8[:,::1], f8[:,::1], i8[:,::1], '
        'i8[:,::1]')
def roots_forward(c, qc, t, R, Rb, M, dur_r, prev_r, Gd, rootP, rootE):
    """Recompute every root in the window [c, t] after the committed boundary moved to c."""
    for u in range(c, t + 1):
        roots_at(u, c, qc, R, Rb, M, dur_r, prev_r, Gd, rootP, rootE)


@kernel('i8, i8, i8, i8, f8[:,::1], b1[:,::1], f8[:,::1], f8[:,::1], f8[:,::1], f8[::1], '
        'i8[::1], f8[:,::1], i8[:,::1], f8[:,::1], i8, i8, f8[:,::1], i8[:,::1], i8[:,::1], '
        'i8[:,::1], i8[:,::1], i8')
def push(label, t, c, qc, lb, bzero, ldr, lsr, la, C, lz, C_r, lz_r, Gd, R, Rb,
         psi_r, dur_r, prev_r, rootP, rootE, thresh):
    """One incremental step: take frame t-1, extend the recursion to t, scan the survivors.

    Per-position arrays (C_r, lz_r, psi_r, dur_r, prev_r, rootP, rootE) are rings of Rb
    slots, Rb >= t - min(c, t - D) + 1 (the uncommitted span needs its back-pointers).
    """
    M = C.shape[0]
    k = t % Rb
    advance(label, lb, bzero, C, lz, t)
    C_r[k, :] = C
    lz_r[k, :] = lz
    durations(t, c, C, lz, Gd, R, ldr, psi_r[k], dur_r[k])
    enter(t, C, psi_r[k], la, Gd, R, prev_r[k])
    roots_at(t, c, qc, R, Rb, M, dur_r, prev_r, Gd, rootP, rootE)
    return survivors(t, c, C, lz, Gd, R, Rb, lsr, rootE, thresh)


@kernel('i8, i8, i8, i8, f8[:,::1], f8[:,::1], f8[:,::1], i8[:,::1], f8[:,::1], i8, i8, '
        'f8[:,::1], i8[:,::1], i8[:,::1], i8[:,::1], i8[:,::1]')
def replay(e, t, c, qc, ldr, la, C_r, lz_r, Gd, R, Rb, psi_r, dur_r, prev_r, rootP, rootE):
    """Redo the recursion for frames e+1..t after entries at e were constrained (forced commit)."""
    M = ldr.shape[0]
    for u in range(e + 1, t + 1):
        k = u % Rb
        durations(u, c, C_r[k], lz_r[k], Gd, R, ldr, psi_r[k], dur_r[k])
        enter(u, C_r[k], psi_r[k], la, Gd, R, prev_r[k])
    roots_forward(c, qc, t, R, Rb, M, dur_r, prev_r, Gd, rootP, rootE)


@kernel('i8, i8, f8[::1], i8[::1], f8[:,::1], i8, f8[:,::1]')
def closures(t, c, C, lz, Gd, R, ldr):
    """Best way to end an open segment exactly at t: (start, state, score), for a forced commit."""
    M, D = ldr.shape
    bs, bj, bv = -1, -1, NEG_INF
    for j in range(M):
        lo = max(t - D, lz[j], c)
        for s in range(lo, t):
            v = Gd[j, s % R] + ldr[j, D - t + s] + C[j]
            if v > bv:
                bs, bj, bv = s, j, v
    return bs, bj, bv
