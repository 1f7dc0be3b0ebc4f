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

"""CCA-based correlation of two streams (§6.4, eq. 22, 24–26) and its chance control.

Both streams are plain arrays on one frame grid [shape=(T, p)] and [shape=(T, q)] (a 1-D
array is one dimension); the caller resamples prosody to the motion rate beforehand. Window
size, lags and hops are given in seconds and rounded to whole frames at ``fps``.

Conventions
-----------
- ``cca_correlation`` (eq. 22) is the first canonical correlation, in [0, 1]. Covariances
  get a ridge of ``reg`` times their mean eigenvalue, so near-singular windows stay finite.
  A window in which either stream is constant (total variance below ``1e-10`` of the
  stream's overall variance) carries no evidence of correlation and scores **0**, not NaN:
  a synthesis that stands still is scored as uncorrelated, so ρ* and S_WCLC never reward
  stillness and never propagate NaN.
- Lags (eq. 24): for lag τ frames, the window of ``y`` starts τ frames after the window of
  ``x``; the later of the two windows is anchored at frame k, the earlier one starts at
  k - |τ|, which is the paper's mirror-symmetric definition (swapping x and y maps τ to -τ
  and gives the same set of correlations). τ > 0 means that y lags x. Anchors run over
  k = τ_max, τ_max + hop, ..., T - W, so every window is scored at every lag. The paper
  writes |τ| < τ_max; here |τ| <= τ_max (τ_max = 1 s gives lags -30..30 at 30 fps).
- Chance control: the same score with y circularly shifted by random offsets of at least
  the window plus the maximum lag, so that no window pair can overlap in time; every
  correlation should be reported beside it, since the first canonical correlation of
  independent noise, maximised over lags, is far from 0 for 6 s windows.
"""

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.kernels import kernel

#: Window size W (§6.4) [s].
WINDOW_S = 6.0
#: Maximum lag τ_max (§6.4) [s].
MAX_LAG_S = 1.0
#: Ridge added to each covariance, relative to its mean eigenvalue.
REG = 1e-4
_DEGENERATE = 1e-10


def validate(reference, estimated, *, min_length: int = 2, same_shape: bool = True,
             names=('reference', 'estimated')):
    """Check a (reference, estimated) pair and return both as float arrays.

    Parameters
    ----------
    reference, estimated : array_like [shape=(T, ...)]
        Two streams on the same frame grid.
    min_length : int
        Fewest frames that the metric needs.
    same_shape : bool
        Require equal shapes (True) or only an equal number of frames (False, for streams
        of different dimension such as kinetic energy against prosody).
    names : pair of str
        What the two inputs are called in error messages.

    Returns
    -------
    reference, estimated : np.ndarray
        The inputs as float64 arrays.

    Raises
    ------
    ParameterError
        On a shape mismatch, a non-finite value, or fewer than min_length frames.
    """
    out = []
    for name, value in zip(names, (reference, estimated)):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f'The {name} input is not numeric: {exc}.') from None
        if arr.ndim == 0:
            raise ParameterError(f'The {name} input is a scalar; pass an array of frames.')
        if not np.all(np.isfinite(arr)):
            bad = int(np.argmax(~np.isfinite(arr).reshape(len(arr), -1).all(axis=1)))
            raise ParameterError(f'The {name} input has NaN or inf values (first at frame '
                                 f'{bad}); drop or interpolate those frames first.')
        if len(arr) < min_length:
            raise ParameterError(f'The {name} input has {len(arr)} frames; this metric needs '
                                 f'at least {min_length}.')
        out.append(arr)
    ref, est = out
    if same_shape and ref.shape != est.shape:
        raise ParameterError(f'Shape mismatch: {names[0]} {ref.shape} vs {names[1]} '
                             f'{est.shape}; both must be on the same frame grid with the same '
                             'joints.')
    if len(ref) != len(est):
        raise ParameterError(f'Length mismatch: {names[0]} has {len(ref)} frames, {names[1]} '
                             f'{len(est)}; resample both to the same frame grid.')
    return ref, est


def angle_array(angles, name: str, min_length: int) -> np.ndarray:
    """Check Euler angles and return them as [shape=(T, J, 3)] [rad]."""
    arr, _ = validate(angles, angles, min_length=min_length, names=(name, name))
    if arr.ndim == 2 and arr.shape[1] % 3 == 0 and arr.shape[1] > 0:
        arr = arr.reshape(len(arr), -1, 3)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ParameterError(f'{name} must be [shape=(T, J, 3)] or (T, 3J) Euler angles '
                             f'[rad]; got shape {arr.shape}.')
    return arr


def _as_2d(x: np.ndarray) -> np.ndarray:
    return x.reshape(len(x), -1)


def _to_frames(seconds: float, fps: float, name: str, *, minimum: int) -> int:
    n = int(round(float(seconds) * fps))
    if n < minimum:
        raise ParameterError(f'{name}={seconds} s is {n} frames at fps={fps}; it must be at '
                             f'least {minimum} frame(s).')
    return n


def _check_fps(fps) -> float:
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise ParameterError(f'fps={fps} must be a positive frame rate [frames/s], e.g. 30.')
    return fps


def _whiteners(cov: np.ndarray, floor: float, reg: float):
    """Return inverse Cholesky factors [shape=(n, p, p)] and a mask of degenerate windows."""
    p = cov.shape[-1]
    trace = np.trace(cov, axis1=-2, axis2=-1)
    degenerate = trace <= floor
    ridge = reg * np.maximum(trace, floor) / p + np.finfo(float).tiny
    regd = cov + ridge[:, None, None] * np.eye(p)
    regd[degenerate] = np.eye(p)
    chol = np.linalg.cholesky(regd)
    return np.linalg.inv(chol), degenerate


@kernel()
def _lapack_top(a: np.ndarray) -> float:
    """Largest eigenvalue of a symmetric matrix by LAPACK (numba's ``np.linalg.eigvalsh``)."""
    return np.linalg.eigvalsh(a)[-1]


@kernel()
def _top_eigenvalue(a: np.ndarray) -> float:
    """Largest eigenvalue of a small symmetric PSD matrix (the Gram of eq. 22).

    Newton's method on the characteristic polynomial (Faddeev–LeVerrier coefficients),
    started above the largest root at the Frobenius norm: on a polynomial with real roots
    it descends monotonically onto the largest one. LAPACK (``syevd`` through numba's
    ``np.linalg.eigvalsh``) takes over where that root is (nearly) multiple, where the
    polynomial loses precision, and for p > 6.

    Why a hand-written solver at all: it runs once per window and lag (5·10⁵ times for
    5 min of motion at 30 fps with τ_max = 1 s). Measured on that case (8791 windows × 61
    lags): ``lagged_cca`` takes 0.26 s with this solver and 0.74 s with a LAPACK call per
    Gram (p = q = 4; 0.14 s against 0.24 s for q = 2); ``scipy.linalg.eigh`` batched over
    a lag's windows is slower still (~20 µs per 4×4 matrix). The results agree to 5e-15;
    test_metrics checks this solver against ``scipy.linalg.eigh`` and the CCA against the
    generalized eigenproblem it solves.
    """
    p = a.shape[0]
    if p == 1:
        return a[0, 0]
    norm = np.sqrt(np.sum(a * a))
    if norm == 0.0:
        return 0.0
    if p > 6:
        return _lapack_top(a)
    coef = np.zeros(p + 1)
    coef[p] = 1.0
    mk = np.zeros((p, p))
    prod = np.zeros((p, p))
    for k in range(1, p + 1):
        for i in range(p):
            for j in range(p):
                acc = 0.0
                for c in range(p):
                    acc += a[i, c] * mk[c, j]
                prod[i, j] = acc
            prod[i, i] += coef[p - k + 1]
        mk[:, :] = prod
        tr = 0.0
        for i in range(p):
            for c in range(p):
                tr += a[i, c] * mk[c, i]
        coef[p - k] = -tr / k
    lam = norm * (1.0 + 1e-12)
    for _ in range(200):
        val = coef[p]
        der = 0.0
        for i in range(p - 1, -1, -1):
            der = der * lam + val
            val = val * lam + coef[i]
        if der <= 0.0:
            break
        step = val / der
        lam -= step
        if abs(step) <= 1e-15 * norm:
            if der > 1e-4 * norm ** (p - 1):
                return lam
            break
    return _lapack_top(a)


@kernel()
def _lag_kernel(x, y, sx, sy, wx, wy, bad_x, bad_y, anchors, lags, w):
    """ρ_{k,τ} [shape=(n_anchors, n_lags)] from window sums and whiteners (eq. 22, 24)."""
    n_frames, p = x.shape
    q = y.shape[1]
    rho = np.zeros((anchors.size, lags.size))
    csum = np.zeros((n_frames + 1, p, q))
    cxy = np.empty((p, q))
    left = np.empty((p, q))
    m = np.empty((p, q))
    small = min(p, q)
    gram = np.empty((small, small))
    for j in range(lags.size):
        tau = lags[j]
        lo = max(0, -tau)
        hi = n_frames - max(0, tau)
        for t in range(lo, hi):
            for a in range(p):
                for b in range(q):
                    csum[t + 1, a, b] = csum[t, a, b] + x[t, a] * y[t + tau, b]
        for i in range(anchors.size):
            ax = anchors[i] - max(tau, 0)
            ay = ax + tau
            if bad_x[ax] or bad_y[ay]:
                continue
            for a in range(p):
                for b in range(q):
                    cxy[a, b] = (csum[ax + w, a, b] - csum[ax, a, b]
                                 - sx[ax, a] * sy[ay, b] / w)
            for a in range(p):
                for b in range(q):
                    acc = 0.0
                    for c in range(a + 1):
                        acc += wx[ax, a, c] * cxy[c, b]
                    left[a, b] = acc
            for a in range(p):
                for b in range(q):
                    acc = 0.0
                    for c in range(b + 1):
                        acc += left[a, c] * wy[ay, b, c]
                    m[a, b] = acc
            for a in range(small):
                for b in range(a + 1):
                    acc = 0.0
                    if p <= q:
                        for c in range(q):
                            acc += m[a, c] * m[b, c]
                    else:
                        for c in range(p):
                            acc += m[c, a] * m[c, b]
                    gram[a, b] = acc
                    gram[b, a] = acc
            top = _top_eigenvalue(gram)
            rho[i, j] = np.sqrt(min(max(top, 0.0), 1.0))
    return rho


def _window_moments(z: np.ndarray, w: int):
    """Windowed sums and outer-product sums of z for every start 0..T-w."""
    c1 = np.concatenate([np.zeros((1, z.shape[1])), np.cumsum(z, axis=0)])
    c2 = np.concatenate([np.zeros((1, z.shape[1], z.shape[1])),
                         np.cumsum(z[:, :, None] * z[:, None, :], axis=0)])
    s1 = c1[w:] - c1[:-w]
    s2 = c2[w:] - c2[:-w]
    return s1, s2 - s1[:, :, None] * s1[:, None, :] / w


def _floor(z: np.ndarray) -> float:
    return _DEGENERATE * float(np.trace(np.atleast_2d(np.cov(z, rowvar=False)))) \
        + 1e-12 * float(np.mean(z ** 2)) + 1e3 * np.finfo(float).tiny


def _lag_matrix(x: np.ndarray, y: np.ndarray, w: int, max_lag: int, hop: int, reg: float):
    """Return anchors [shape=(n,)], lags [shape=(L,)] and ρ_{k,τ} [shape=(n, L)] (eq. 24)."""
    n_frames = len(x)
    floor_x, floor_y = _floor(x), _floor(y)
    x = x - x.mean(axis=0)
    y = y - y.mean(axis=0)
    sx, cxx = _window_moments(x, w)
    sy, cyy = _window_moments(y, w)
    wx, deg_x = _whiteners(cxx, floor_x, reg)
    wy, deg_y = _whiteners(cyy, floor_y, reg)
    anchors = np.arange(max_lag, n_frames - w + 1, hop)
    lags = np.arange(-max_lag, max_lag + 1)
    rho = _lag_kernel(x, y, sx, sy, wx, wy, deg_x, deg_y, anchors, lags, w)
    return anchors, lags, rho


def cca_correlation(x, y, *, reg: float = REG) -> float:
    """Return the first canonical correlation of two multidimensional streams (eq. 22).

    Parameters
    ----------
    x : array_like [shape=(n,) or (n, p)]
    y : array_like [shape=(n,) or (n, q)]
        Paired observations (one row a frame).
    reg : float
        Ridge on each covariance, relative to its mean eigenvalue.

    Returns
    -------
    float
        corr(u_xᵀx, u_yᵀy) for the first canonical pair, in [0, 1]; 0 if either stream is
        constant.
    """
    x, y = validate(x, y, min_length=3, same_shape=False, names=('x', 'y'))
    x, y = _as_2d(x), _as_2d(y)
    n = len(x)
    _, _, rho = _lag_matrix(x, y, n, 0, 1, float(reg))
    return float(rho[0, 0])


def lagged_cca(x, y, *, fps: float, window_s: float = WINDOW_S, max_lag_s: float = MAX_LAG_S,
               hop_s: float = None, reg: float = REG):
    """Return ρ_{k,τ}(x, y) for every window anchor k and lag τ (eq. 24).

    Parameters
    ----------
    x : array_like [shape=(T, p)]
        First stream (E^s in the paper).
    y : array_like [shape=(T, q)]
        Second stream (E^o or F^p), on the same frame grid.
    fps : float
        Frame rate of both streams [frames/s].
    window_s : float
        Window size W [s] (paper: 6 s).
    max_lag_s : float
        Maximum lag τ_max [s] (paper: 1 s); 0 gives the zero-lag ρ_{k,0} of eq. 30–32.
    hop_s : float, optional
        Step between window anchors [s]; default one frame (every k).
    reg : float
        Covariance ridge, relative to the mean eigenvalue.

    Returns
    -------
    anchors : np.ndarray [shape=(n_windows,), int]
        Frame k of each window (the start of the later of the two windows).
    lags : np.ndarray [shape=(n_lags,), int]
        τ in frames, -τ_max..τ_max; τ > 0 means y lags x.
    rho : np.ndarray [shape=(n_windows, n_lags)]
        Canonical correlations in [0, 1].
    """
    fps = _check_fps(fps)
    w = _to_frames(window_s, fps, 'window_s', minimum=3)
    max_lag = _to_frames(max_lag_s, fps, 'max_lag_s', minimum=0)
    hop = 1 if hop_s is None else _to_frames(hop_s, fps, 'hop_s', minimum=1)
    x, y = validate(x, y, min_length=w + max_lag, same_shape=False, names=('x', 'y'))
    return _lag_matrix(_as_2d(x), _as_2d(y), w, max_lag, hop, float(reg))


def zero_lag_cca(x, y, *, fps: float, window_s: float = WINDOW_S, hop_s: float = None,
                 reg: float = REG) -> np.ndarray:
    """Return ρ_{k,0}(x, y) per window [shape=(n_windows,)], the γ series of eq. 30–32.

    Parameters are those of :func:`lagged_cca`; x is F^p and y a kinetic energy E.
    """
    return lagged_cca(x, y, fps=fps, window_s=window_s, max_lag_s=0.0, hop_s=hop_s,
                      reg=reg)[2][:, 0]


def windowed_cca(x, y, *, fps: float, window_s: float = WINDOW_S, max_lag_s: float = MAX_LAG_S,
                 hop_s: float = None, reg: float = REG, return_lags: bool = False):
    """Return max_τ ρ_{k,τ}(x, y) for every window (the inner term of eq. 25).

    Parameters are those of :func:`lagged_cca`.

    Returns
    -------
    rho : np.ndarray [shape=(n_windows,)]
        Highest correlation over the lags, per window.
    best_lag : np.ndarray [shape=(n_windows,), int]
        The lag [frames] attaining it (only if return_lags); τ > 0 means y lags x.
    """
    _, lags, rho = lagged_cca(x, y, fps=fps, window_s=window_s, max_lag_s=max_lag_s,
                              hop_s=hop_s, reg=reg)
    best = np.argmax(rho, axis=1)
    peak = rho[np.arange(len(rho)), best]
    return (peak, lags[best]) if return_lags else peak


def rho_star(x, y, **kwargs) -> float:
    """Return ρ*(x, y): the mean over windows of the best-lag correlation (eq. 25).

    Keyword arguments are those of :func:`lagged_cca` (fps is required).
    """
    return float(np.mean(windowed_cca(x, y, **kwargs)))


def wclc_score(e_s, e_o, f_p, **kwargs) -> float:
    """Return S_WCLC = (ρ*(E^s, E^o) + ρ*(E^s, F^p)) / 2 (eq. 26).

    Parameters
    ----------
    e_s, e_o : array_like [shape=(T, 4)]
        Kinetic energy of the synthesized and the original motion (eq. 23).
    f_p : array_like [shape=(T, d)]
        Prosody features on the same frame grid.
    **kwargs
        Those of :func:`lagged_cca` (fps is required).
    """
    return 0.5 * (rho_star(e_s, e_o, **kwargs) + rho_star(e_s, f_p, **kwargs))


def chance_control(x, y, *, fps: float, n_shifts: int = 20, min_shift_s: float = None,
                   rng=None, window_s: float = WINDOW_S, max_lag_s: float = MAX_LAG_S,
                   hop_s: float = None, reg: float = REG):
    """Return the mean and std of ρ*(x, y) with y circularly shifted at random (chance level).

    Parameters
    ----------
    x, y, fps, window_s, max_lag_s, hop_s, reg
        As for :func:`lagged_cca`.
    n_shifts : int
        Number of random shifts.
    min_shift_s : float, optional
        Smallest shift [s]; default window_s + max_lag_s, so shifted windows never overlap
        the windows they are compared with. Shifts are uniform in [min, T - min].
    rng : np.random.Generator or int, optional
        Source of the shifts.

    Returns
    -------
    mean, std : float
        Of ρ* over the shifts.
    """
    fps = _check_fps(fps)
    x, y = validate(x, y, min_length=3, same_shape=False, names=('x', 'y'))
    if int(n_shifts) < 1:
        raise ParameterError(f'n_shifts={n_shifts} must be at least 1 (20 is usual).')
    min_shift_s = window_s + max_lag_s if min_shift_s is None else min_shift_s
    lo = _to_frames(min_shift_s, fps, 'min_shift_s', minimum=1)
    if len(y) - lo <= lo:
        raise ParameterError(f'The streams have {len(y)} frames: too short for circular shifts '
                             f'of at least {lo} frames each way; pass a smaller min_shift_s or '
                             f'more than {2 * lo} frames.')
    rng = np.random.default_rng(rng)
    shifts = rng.integers(lo, len(y) - lo, size=int(n_shifts), endpoint=True)
    scores = [rho_star(x, np.roll(y, s, axis=0), fps=fps, window_s=window_s,
                       max_lag_s=max_lag_s, hop_s=hop_s, reg=reg) for s in shifts]
    return float(np.mean(scores)), float(np.std(scores))
