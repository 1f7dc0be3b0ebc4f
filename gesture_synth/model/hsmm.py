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

"""The hidden semi-Markov model of gesture phrases over prosody labels (§3–4, eq. 9–17).

Hidden states are gesture classes with explicit duration pmfs; observations are the
frame-level prosody labels of eq. 5, one per 25 ms frame (the HSMM time step δ, eq. 11).
Λ = (A, B, D, Π) is estimated by counting (eq. 13–16) and decoded by an exact
explicit-duration Viterbi (eq. 17) in O(T·M·(M + D)). The incremental (streaming) decoder
lives in :mod:`gesture_synth.model.hsmm_incremental` and is re-exported here.

Conventions
-----------
- A segment is ``(state, start_frame, n_frames)``; it covers frames start..start+n-1.
- ``D[j, n-1]`` = P(duration of a phrase of class j = n frames), n = 1..d_max.
- The first segment counts its duration like every other one: π_j d_j(τ) ∏ b_j (the paper's
  initialisation ψ_1 = log π b leaves it out; here it is in).
- Self-transitions (a_jj > 0) are allowed: the gesture segmentation may give two phrases of
  the same class side by side, and each of them is a gesture of its own (unit selection
  picks one unit per phrase). ``HSMM.estimate(..., self_transitions=False)`` forbids them.
"""

import logging
import warnings

import numpy as np

from gesture_synth.model import _hsmm_kernels as _k
from gesture_synth.errors import DecodingError, ParameterError

logger = logging.getLogger(__name__)

_TOL = 1e-6


def _as_pmf(x, name: str, ndim: int, allow_zero_rows: bool = False) -> np.ndarray:
    x = np.array(x, dtype=np.float64)
    if x.ndim != ndim:
        raise ParameterError(f'{name} must be a {ndim}-D array, got shape {x.shape}.')
    if x.size == 0:
        raise ParameterError(f'{name} is empty (shape {x.shape}); it needs at least one state.')
    if not np.all(np.isfinite(x)) or np.any(x < 0):
        raise ParameterError(f'{name} must hold finite probabilities >= 0.')
    sums = x.sum(axis=-1, keepdims=True)
    ok = np.abs(sums - 1) <= _TOL
    if allow_zero_rows:
        ok |= sums == 0
    if not np.all(ok):
        bad = np.flatnonzero(~ok.ravel())[0]
        raise ParameterError(f'{name} rows must sum to 1 (row {bad} sums to '
                             f'{sums.ravel()[bad]:.6g}); normalise it first.')
    return np.divide(x, sums, out=np.zeros_like(x), where=sums > 0)


def _log(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide='ignore'):
        return np.log(x)


def as_segments(segments, n_states: int, n_frames: int = None, *, tile: bool = True,
                name: str = 'segments') -> np.ndarray:
    """Validate a list of ``(state, start, n_frames)`` and return it as an int array.

    Segments must be in order and not overlap; with ``tile=True`` they must also cover
    frames 0..n_frames-1 exactly (no gap).
    """
    seg = np.asarray(segments, dtype=np.int64)
    if seg.size == 0:
        seg = seg.reshape(0, 3)
    if seg.ndim != 2 or seg.shape[1] != 3:
        raise ParameterError(f'{name} must be a list of (state, start_frame, n_frames), '
                             f'got an array of shape {seg.shape}.')
    if np.any((seg[:, 0] < 0) | (seg[:, 0] >= n_states)):
        raise ParameterError(f'{name}: states must lie in [0, {n_states}), got '
                             f'{sorted(set(seg[:, 0].tolist()))}.')
    if np.any(seg[:, 2] < 1):
        raise ParameterError(f'{name}: every segment needs n_frames >= 1.')
    ends = seg[:, 1] + seg[:, 2]
    if len(seg) and (seg[0, 1] < 0 or np.any(seg[1:, 1] < ends[:-1])):
        raise ParameterError(f'{name} must be sorted, start at frame >= 0 and not overlap.')
    if n_frames is not None and len(seg) and ends[-1] > n_frames:
        raise ParameterError(f'{name} run to frame {ends[-1]} but there are only {n_frames} '
                             'labels.')
    if tile:
        if len(seg) == 0 or seg[0, 1] != 0 or np.any(seg[1:, 1] != ends[:-1]) or (
                n_frames is not None and ends[-1] != n_frames):
            raise ParameterError(f'{name} must tile the {n_frames} frames exactly '
                                 '(first start 0, each start = previous end, last end = T).')
    return seg


class HSMM:
    """Discrete-observation HSMM Λ = (A, B, D, Π) of gesture classes over prosody labels.

    Parameters
    ----------
    pi : array_like [shape=(M,)]
        Initial state distribution, eq. 12.
    A : array_like [shape=(M, M)]
        Transition matrix a_ij = P(next phrase j | phrase i), eq. 9. A row may be all zero
        (a class that is never followed by another phrase).
    B : array_like [shape=(M, K)]
        Emission pmf b_j(k) over the K prosody labels, eq. 10.
    D : array_like [shape=(M, d_max)]
        Duration pmf, ``D[j, n-1]`` = P(n frames), eq. 11.
    emission_weight : float
        Exponent w on every emission probability, b_j(ξ)^w, in decoding and scoring (1: the
        paper's HSMM). Frame-level prosody labels are strongly correlated (a prosodic unit
        spans about ten frames), so eq. 17 with w = 1 counts the same evidence about ten
        times and lets it outvote the duration model: phrases come out too short. w ≈ 1 /
        (mean prosodic-unit length in frames) weighs each unit once.

    Zeros are allowed everywhere (log 0 = -inf is handled exactly).
    """

    def __init__(self, pi, A, B, D, *, emission_weight: float = 1.0):
        w = float(emission_weight)
        if not (np.isfinite(w) and w > 0):
            raise ParameterError(f'emission_weight must be a positive number, got '
                                 f'{emission_weight!r}; 1 is the plain HSMM.')
        self.emission_weight = w
        self.pi = _as_pmf(pi, 'pi', 1)
        m = self.pi.shape[0]
        self.A = _as_pmf(A, 'A', 2, allow_zero_rows=True)
        self.B = _as_pmf(B, 'B', 2)
        self.D = _as_pmf(D, 'D', 2)
        for name, arr in (('A', self.A), ('B', self.B), ('D', self.D)):
            if arr.shape[0] != m:
                raise ParameterError(f'{name} has {arr.shape[0]} rows but pi has {m} states.')
        if self.A.shape[1] != m:
            raise ParameterError(f'A must be square ({m}, {m}), got {self.A.shape}.')
        if m > 32767 or self.D.shape[1] > 32767:
            raise ParameterError('n_states and d_max must be < 32768 (16-bit back-pointers).')
        self._prepare()

    def _prepare(self) -> None:
        self.log_pi = _log(self.pi)
        self.log_A = _log(self.A)
        self.log_D = _log(self.D)
        log_b = _log(self.B)
        self.b_zero = self.B == 0
        self.log_b_finite = np.where(self.b_zero, 0.0, self.emission_weight * log_b)
        surv = np.cumsum(self.D[:, ::-1], axis=1)[:, ::-1]      # P(dur >= n), n = 1..d_max
        self.log_surv = _log(np.clip(surv, 0.0, 1.0))
        self.ldr = np.ascontiguousarray(self.log_D[:, ::-1])
        self.lsr = np.ascontiguousarray(self.log_surv[:, ::-1])

    @property
    def n_states(self) -> int:
        """Number of gesture classes M."""
        return self.pi.shape[0]

    @property
    def n_labels(self) -> int:
        """Number of prosody labels K."""
        return self.B.shape[1]

    @property
    def d_max(self) -> int:
        """Longest phrase duration the model knows [frames]."""
        return self.D.shape[1]

    def __repr__(self) -> str:
        return f'HSMM(n_states={self.n_states}, n_labels={self.n_labels}, d_max={self.d_max})'

    # ------------------------------------------------------------------ validation
    def _labels(self, labels) -> np.ndarray:
        lab = np.asarray(labels)
        if lab.ndim != 1:
            raise ParameterError(f'labels must be 1-D (one prosody label a frame), got shape '
                                 f'{lab.shape}.')
        if lab.size and not np.issubdtype(lab.dtype, np.integer):
            if not np.all(np.isfinite(lab)) or np.any(lab != np.round(lab)):
                raise ParameterError('labels must be integers.')
        lab = lab.astype(np.int64)
        if lab.size and (lab.min() < 0 or lab.max() >= self.n_labels):
            raise ParameterError(f'labels must lie in [0, {self.n_labels}), got range '
                                 f'[{lab.min()}, {lab.max()}].')
        return lab

    # ------------------------------------------------------------------ eq. 17
    def decode(self, labels, *, right_censored: bool = False):
        """Most likely phrase sequence for a prosody label sequence (exact Viterbi, eq. 17).

        Parameters
        ----------
        labels : array_like of int [shape=(T,)]
            Frame-level prosody labels in [0, n_labels).
        right_censored : bool
            If True the last phrase may run past the end of the input; it is scored by the
            duration survival P(dur >= its observed length) instead of d_j(n).

        Returns
        -------
        segments : list of (state, start_frame, n_frames)
            Phrases tiling 0..T-1.
        loglik : float
            log π + Σ log d + Σ log a + Σ log b of that path.

        Raises
        ------
        DecodingError
            If no segmentation has positive probability.
        """
        lab = self._labels(labels)
        T = lab.shape[0]
        if T == 0:
            return [], 0.0
        M = self.n_states
        dur_all = np.zeros((T + 1, M), dtype=np.int16)
        prev_all = np.full((T + 1, M), -1, dtype=np.int16)
        j, last, best = _k.viterbi(lab, self.log_pi, self.log_A, self.log_b_finite, self.b_zero,
                                   self.ldr, self.lsr, bool(right_censored), dur_all, prev_all)
        if j < 0 or not np.isfinite(best):
            raise DecodingError(
                f'No gesture phrase sequence of positive probability explains these {T} '
                'prosody labels (every path contains a zero in pi, A, B or D); estimate the '
                'model with smoothing > 0 or use right_censored=True for a cut-off input.')
        return _backtrace(T, int(j), int(last), dur_all, prev_all), float(best)

    def log_likelihood(self, labels, segments, *, right_censored: bool = False) -> float:
        """Log-probability of one segmentation: log π + Σ log d + Σ log a + Σ log b.

        With ``right_censored=True`` the last segment is scored by log P(dur >= n).
        Returns -inf for a path of zero probability.
        """
        lab = self._labels(labels)
        seg = as_segments(segments, self.n_states, lab.shape[0])
        states, lens = seg[:, 0], seg[:, 2]
        if np.any(lens > self.d_max):
            return -np.inf
        log_b = self.emission_weight * _log(self.B)[:, lab]
        total = self.log_pi[states[0]] + self.log_A[states[:-1], states[1:]].sum()
        dur = self.log_D[states, lens - 1]
        if right_censored:
            dur[-1] = self.log_surv[states[-1], lens[-1] - 1]
        total += dur.sum()
        for s, a, n in seg:
            total += log_b[s, a:a + n].sum()
        return float(total)

    # ------------------------------------------------------------------ sampling
    def sample(self, n_segments: int, rng: np.random.Generator):
        """Draw one utterance of n_segments phrases from the model.

        Returns
        -------
        segments : list of (state, start_frame, n_frames)
        labels : np.ndarray of int [shape=(sum of n_frames,)]
        """
        if int(n_segments) < 1:
            raise ParameterError(f'n_segments must be >= 1, got {n_segments}.')
        segments, parts, start = [], [], 0
        state = rng.choice(self.n_states, p=self.pi)
        for i in range(int(n_segments)):
            if i:
                if self.A[state].sum() == 0:
                    break
                state = rng.choice(self.n_states, p=self.A[state])
            n = 1 + rng.choice(self.d_max, p=self.D[state])
            segments.append((int(state), start, int(n)))
            parts.append(rng.choice(self.n_labels, size=n, p=self.B[state]))
            start += n
        return segments, np.concatenate(parts).astype(np.int64)

    # ------------------------------------------------------------------ eq. 13–16
    @classmethod
    def estimate(cls, sequences, *, n_states: int, n_labels: int, d_max: int = 400,
                 smoothing: float = 1.0, duration_bandwidth: float = 2.0,
                 self_transitions: bool = True, emission_unit: str = 'frame') -> 'HSMM':
        """Estimate Λ = (A, B, D, Π) by counting over segmented utterances (eq. 13–16).

        Parameters
        ----------
        sequences : list of (segments, labels)
            One pair per utterance: its gesture phrases ``(state, start, n_frames)`` in
            order, without overlap (gaps are allowed and their frames ignored), and its
            frame-level prosody labels [shape=(T,)], on the same 25 ms grid.
        n_states, n_labels : int
            M gesture classes and K prosody labels.
        d_max : int
            Longest duration [frames]; longer phrases are clipped to d_max (warned once).
        smoothing : float
            Additive (Dirichlet) pseudo-count for π, A and B, and the weight, in phrases, of
            a parametric duration prior (a discretised gamma moment-matched to the class's
            durations, or to all durations for a class seen fewer than twice) mixed into the
            Gaussian-smoothed duration histogram. Any value > 0 leaves no zero anywhere, so
            an unseen label or duration never makes a state impossible. 0 gives the paper's
            raw relative frequencies.
        duration_bandwidth : float
            Standard deviation of the Gaussian kernel applied to each duration histogram
            [frames] when smoothing > 0 (0: no kernel).
        self_transitions : bool
            Count same-class neighbours as transitions a_jj (default). If False the diagonal
            of A is forced to 0 and such pairs are left out (warned).
        emission_unit : {'frame', 'phrase'}
            What one observation of B is. ``'frame'``: eq. 14 as printed, O(j, k) counts
            the frames of label k in class j's phrases, with ``smoothing`` added to every
            cell. ``'phrase'``: each phrase adds its own label distribution (its counts ÷ its
            length), so every phrase is one observation whatever its length, and
            ``smoothing`` phrases' worth of a uniform distribution is added to each row
            (:func:`phrase_emission_counts`, which says why).
        """
        m, k, dm = int(n_states), int(n_labels), int(d_max)
        if m < 1 or k < 1 or dm < 1:
            raise ParameterError(f'n_states, n_labels and d_max must be >= 1, got {m}, {k}, '
                                 f'{dm}.')
        alpha = float(smoothing)
        if not np.isfinite(alpha) or alpha < 0:
            raise ParameterError(f'smoothing must be a finite pseudo-count >= 0, got {smoothing}.')
        if not self_transitions and m < 2:
            raise ParameterError('self_transitions=False needs n_states >= 2.')
        if emission_unit not in ('frame', 'phrase'):
            raise ParameterError(f"emission_unit={emission_unit!r}: use 'frame' (eq. 14) or "
                                 "'phrase'.")
        try:
            sequences = list(sequences)       # read twice with emission_unit='phrase'
        except TypeError:
            raise ParameterError('sequences must be a list of (segments, labels) pairs.') from None
        c_pi, c_a, c_b, h = _count(sequences, m, k, dm, self_transitions)
        b_prior = alpha                           # per cell: α frames, or α phrases per row
        if emission_unit == 'phrase':
            c_b, b_prior = phrase_emission_counts(sequences, m, k), alpha / k
        pi = _normalise(c_pi + alpha, 'pi')
        off = np.ones((m, m)) - (0 if self_transitions else np.eye(m))
        A = _normalise(c_a + alpha * off, 'A', allow_empty=True)
        if not self_transitions:
            A[np.eye(m, dtype=bool)] = 0.0
        B = _normalise(c_b + b_prior, 'B')
        D = _normalise(_smooth_durations(h, alpha, float(duration_bandwidth)), 'D')
        return cls(pi, A, B, D)

    # ------------------------------------------------------------------ model file
    def to_dict(self) -> dict:
        """Return the parameters as plain float64 arrays (keys pi, A, B, D) for the model file."""
        return {'pi': self.pi.copy(), 'A': self.A.copy(), 'B': self.B.copy(),
                'D': self.D.copy(), 'emission_weight': np.array(self.emission_weight)}

    @classmethod
    def from_dict(cls, d: dict) -> 'HSMM':
        """Rebuild a model from :meth:`to_dict`'s arrays (validated like the constructor)."""
        missing = {'pi', 'A', 'B', 'D'} - set(d)
        if missing:
            raise ParameterError(f'HSMM parameters lack {sorted(missing)}; expected pi, A, B, D.')
        return cls(d['pi'], d['A'], d['B'], d['D'],
                   emission_weight=float(d.get('emission_weight', 1.0)))


def _backtrace(T: int, j: int, last: int, dur_all: np.ndarray, prev_all: np.ndarray) -> list:
    """Follow the back-pointers from (T, j) to frame 0; the last segment lasts ``last``."""
    out = []
    t, n = T, last
    while True:
        s = t - n
        out.append((j, s, n))
        if s == 0:
            break
        j = int(prev_all[s, j])
        t = s
        n = int(dur_all[t, j])
    return out[::-1]


def _count(sequences, m: int, k: int, dm: int, self_transitions: bool):
    """Count C(1, ·), C(l, i, j), O(i, j) and H(i, n) of eq. 13–16."""
    c_pi, c_a = np.zeros(m), np.zeros((m, m))
    c_b, h = np.zeros((m, k)), np.zeros((m, dm))
    clipped = dropped = 0
    items = sequences                   # a list: HSMM.estimate made it one
    if not items:
        raise ParameterError('sequences is empty; give at least one (segments, labels) pair.')
    for u, item in enumerate(items):
        try:
            segments, labels = item
        except (TypeError, ValueError):
            raise ParameterError(f'sequences[{u}] must be a (segments, labels) pair.') from None
        lab = np.asarray(labels)
        if lab.ndim != 1 or (lab.size and not np.issubdtype(lab.dtype, np.integer)):
            raise ParameterError(f'sequences[{u}]: labels must be a 1-D int array.')
        if lab.size and (lab.min() < 0 or lab.max() >= k):
            raise ParameterError(f'sequences[{u}]: labels must lie in [0, {k}), got range '
                                 f'[{lab.min()}, {lab.max()}].')
        seg = as_segments(segments, m, lab.shape[0], tile=False, name=f'sequences[{u}] segments')
        if len(seg) == 0:
            continue
        st = seg[:, 0]
        c_pi[st[0]] += 1
        same = st[:-1] == st[1:]
        if not self_transitions:
            dropped += int(same.sum())
        np.add.at(c_a, (st[:-1], st[1:]), 1.0 if self_transitions else (~same).astype(float))
        for s, a, n in seg:
            c_b[s] += np.bincount(lab[a:a + n], minlength=k)
        n = seg[:, 2]
        clipped += int((n > dm).sum())
        np.add.at(h, (st, np.minimum(n, dm) - 1), 1.0)
    if clipped:
        warnings.warn(f'{clipped} gesture phrases are longer than d_max = {dm} frames; their '
                      'durations were clipped to d_max.', stacklevel=3)
    if dropped:
        warnings.warn(f'{dropped} same-class neighbour pairs were left out of A '
                      '(self_transitions=False).', stacklevel=3)
    return c_pi, c_a, c_b, h


def phrase_emission_counts(sequences, m: int, k: int) -> np.ndarray:
    """Return Σ over class j's phrases of each phrase's label distribution [shape=(m, k)].

    Not in the paper, whose eq. 14 counts frames. The frames of one phrase are not
    independent observations of its class: prosodic labels come in runs (ZEGGS: 0.2 s on
    average, 8 frames), and a phrase lasts 1–3 s, so one long phrase that happens to hold a
    label decides that label's column of B for its class. Counted per frame, a label met in
    a few long phrases of a vivid class in training pulls the decoding to that class
    wherever the label recurs. On espeak-ng speech in eight voices, one whole-take ZEGGS model
    decoded its vivid classes under the quiet speech (``evaluation.decoded_energy``: r −0.10,
    against +0.54 on its own training take). Counted per phrase, a class's row of B is the
    mean of its phrases' label distributions, so a label held by one long phrase weighs as
    that one phrase; the same model then decoded with the speech's level (r +0.28). The
    README's decision entry has the cross-validated tables.
    """
    out = np.zeros((m, k))
    for segments, labels in sequences:
        lab = np.asarray(labels)
        for s, a, n in as_segments(segments, m, lab.shape[0], tile=False):
            if n > 0:
                out[s] += np.bincount(lab[a:a + n], minlength=k) / n
    return out


def _normalise(c: np.ndarray, name: str, allow_empty: bool = False) -> np.ndarray:
    """Rows of counts to pmfs; a row never seen (and unsmoothed) becomes uniform (warned)."""
    c = np.atleast_2d(c).astype(float)
    sums = c.sum(axis=1, keepdims=True)
    empty = sums[:, 0] == 0
    if np.any(empty):
        warnings.warn(f'{name}: rows {np.flatnonzero(empty).tolist()} have no counts and no '
                      'smoothing; set to uniform (use smoothing > 0).', stacklevel=3)
        c[empty] = 1.0
        sums = c.sum(axis=1, keepdims=True)
    out = c / sums
    return out[0] if name == 'pi' else out


def _gamma_pmf(mean: float, var: float, dm: int) -> np.ndarray:
    """Discretised gamma pmf on 1..dm with the given mean and variance [frames]."""
    from scipy.stats import gamma
    var = max(var, 1.0)
    shape, scale = mean * mean / var, var / mean
    edges = np.arange(dm + 1) + 0.5
    p = np.diff(gamma.cdf(edges, shape, scale=scale))
    p = np.maximum(p, 0.0)
    if p.sum() <= 0:
        p = np.ones(dm)
    return p / p.sum()


def _smooth_durations(h: np.ndarray, alpha: float, bandwidth: float) -> np.ndarray:
    """Gaussian-kernel histogram + alpha phrases of a gamma prior (+ a tiny uniform floor)."""
    if alpha == 0:
        return h
    from scipy.ndimage import gaussian_filter1d   # here: only estimation smooths (0.3 s)
    m, dm = h.shape
    n = np.arange(1, dm + 1, dtype=float)
    pooled = h.sum(axis=0)
    out = np.empty_like(h)
    for j in range(m):
        src = h[j] if h[j].sum() >= 2 else pooled
        if src.sum() > 0:
            mean = float((src * n).sum() / src.sum())
            var = float((src * (n - mean) ** 2).sum() / src.sum())
        else:
            mean, var = dm / 4.0, (dm / 8.0) ** 2
        prior = 0.999 * _gamma_pmf(max(mean, 1.0), var, dm) + 0.001 / dm
        kern = gaussian_filter1d(h[j], bandwidth, mode='constant') if bandwidth > 0 else h[j]
        if kern.sum() > 0:
            kern = kern * (h[j].sum() / kern.sum())
        out[j] = kern + alpha * prior
    return out
