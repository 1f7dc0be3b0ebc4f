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

"""Objective evaluation of synthesized gestures (§6.3–6.6, eq. 22–32, Table 7), mir_eval style.

Input conventions
-----------------
- Joint angles: radians, [shape=(T, J, 3)] or [shape=(T, 3J)] (J joints × 3 Euler angles,
  joint-major; the paper's J = 4: both arms and forearms), sampled at ``fps`` [frames/s].
- Prosody features: [shape=(T, d)] on the *same* frame grid as the motion; the caller
  resamples (e.g. the 25 ms prosody frames to 30 fps). ``evaluate`` takes column
  ``intensity_column`` as the intensity contour for the beat-alignment score.
- Gesture durations: whole frames of the HSMM grid (δ = 25 ms, eq. 11); segments are
  ``(class, start_frame, n_frames)`` triples.
- Beat and peak times: seconds.

Every metric validates its inputs first (:func:`validate`) and raises
:class:`~gesture_synth.errors.ParameterError` on a shape mismatch, NaN/inf or too few frames;
metrics return plain floats; :func:`evaluate` returns a dict of named scores. Correlations
are reported beside a chance control (the same score on randomly shifted data), because the
maximum over lags of a canonical correlation of unrelated 6 s windows is far from zero.
The CCA part (eq. 22, 24–26) lives in :mod:`gesture_synth.evaluation.correlation` and is
re-exported here.
"""

import warnings

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.evaluation.beats import (beat_alignment, beat_alignment_chance, motion_beats,
                                            prosodic_peaks)
from gesture_synth.evaluation.correlation import (angle_array as _angles, cca_correlation,
                                                  chance_control, lagged_cca, MAX_LAG_S, rho_star,
                                                  validate, wclc_score, WINDOW_S, windowed_cca,
                                                  zero_lag_cca)
from gesture_synth.timing import D_MAX_FRAMES, MOTION_FPS

__all__ = ['validate', 'duration_kl', 'duration_kl_per_class', 'kinetic_energy',
           'cca_correlation', 'lagged_cca', 'windowed_cca', 'zero_lag_cca', 'rho_star',
           'wclc_score', 'chance_control', 'angular_jerk', 'jerkiness', 'kinetic_energy_rmse',
           'correlation_outliers', 'beat_alignment', 'beat_alignment_chance', 'motion_beats',
           'prosodic_peaks', 'evaluate']

#: Outlier thresholds of Table 7.
OUTLIER_THRESHOLDS = (0.25, 0.20, 0.15)
_NORMALIZE = frozenset({'reference', 'each', None})


# ----------------------------------------------------------------- durations (§6.3)

def _durations(values, name: str) -> np.ndarray:
    d = np.asarray(values, dtype=float).ravel()
    if d.size == 0:
        raise ParameterError(f'{name} is empty; pass at least one duration [frames].')
    if not np.all(np.isfinite(d)) or np.any(d < 1):
        raise ParameterError(f'{name} must hold finite durations of at least 1 frame; got '
                             f'min {np.min(d)}.')
    return d


def _duration_pmf(d: np.ndarray, edges: np.ndarray, smoothing: float) -> np.ndarray:
    counts, _ = np.histogram(np.clip(d, edges[0], edges[-1]), bins=edges)
    counts = counts + smoothing
    return counts / counts.sum()


def _edges(bins, d_max_frames: int) -> np.ndarray:
    if bins is None:
        return np.arange(0.5, d_max_frames + 1.0)
    if np.ndim(bins) == 0:
        if int(bins) < 1:
            raise ParameterError(f'bins={bins} must be a positive number of bins.')
        return np.linspace(0.5, d_max_frames + 0.5, int(bins) + 1)
    edges = np.asarray(bins, dtype=float)
    if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
        raise ParameterError('bins must be an int or increasing bin edges [frames]; got '
                             f'{edges!r}.')
    return edges


def duration_kl(ref_durations, est_durations, *, bins=None, d_max_frames: int = D_MAX_FRAMES,
                smoothing: float = 0.5) -> float:
    """Return the symmetric KL divergence of two duration distributions (§6.3, eq. 11).

    Both samples are histogrammed into the same bins, each bin gets ``smoothing``
    pseudo-counts (so no bin is empty), and the result is the Jeffreys divergence
    KL(p‖q) + KL(q‖p) in nats. Durations above the last edge count in the last bin.
    The value depends on bins and smoothing: compare scores only at the same settings.

    Parameters
    ----------
    ref_durations, est_durations : array_like [shape=(n,), frames]
        Gesture durations in frames of the HSMM grid (δ = 25 ms).
    bins : int or array_like, optional
        None: one bin per frame, 1..d_max_frames (the δ grid of eq. 11); an int: that
        many equal bins over the same range; an array: bin edges [frames].
    d_max_frames : int
        D_max/δ (default 400 = 10 s).
    smoothing : float
        Additive pseudo-count per bin (> 0); 0.5 is the Jeffreys prior.

    Returns
    -------
    float
        Symmetric KL divergence [nats], 0 for identical histograms.
    """
    ref = _durations(ref_durations, 'ref_durations')
    est = _durations(est_durations, 'est_durations')
    if not smoothing > 0:
        raise ParameterError(f'smoothing={smoothing} must be > 0 (e.g. 0.5), or empty bins '
                             'make the divergence infinite.')
    edges = _edges(bins, int(d_max_frames))
    p = _duration_pmf(ref, edges, smoothing)
    q = _duration_pmf(est, edges, smoothing)
    return float(np.sum((p - q) * np.log(p / q)))


def _segments(segments, name: str) -> dict:
    try:
        rows = [(c, int(s), n) for c, s, n in segments]
    except (TypeError, ValueError):
        raise ParameterError(f'{name} must be a list of (class, start_frame, n_frames) '
                             'triples.') from None
    if not rows:
        raise ParameterError(f'{name} is empty; pass at least one segment.')
    by_class = {}
    for c, _, n in rows:
        by_class.setdefault(c, []).append(n)
    return by_class


def duration_kl_per_class(ref_segments, est_segments, **kwargs) -> dict:
    """Return the symmetric KL of d_i(k) against d̂_i(k) for each gesture class (§6.3).

    Classes present in the reference are scored; a class that the estimate never produces
    is compared with a histogram of pseudo-counts only (the uniform pmf), which penalises
    the omission. The mean over the returned values is the per-class score that
    :func:`evaluate` reports as ``duration_kl_class_mean``, beside the pooled
    :func:`duration_kl` of all durations (the paper does not say which of the two its
    Tables 3–4 give).

    Parameters
    ----------
    ref_segments, est_segments : list of (class, start_frame, n_frames)
        Gesture phrases of the original and the synthesized sequence.
    **kwargs
        bins, d_max_frames, smoothing as for :func:`duration_kl`.

    Returns
    -------
    dict
        class -> divergence [nats].
    """
    ref = _segments(ref_segments, 'ref_segments')
    est = _segments(est_segments, 'est_segments')
    edges = _edges(kwargs.get('bins'), int(kwargs.get('d_max_frames', D_MAX_FRAMES)))
    out = {}
    for c, durations in ref.items():
        if c in est:
            out[c] = duration_kl(durations, est[c], **kwargs)
        else:
            smoothing = kwargs.get('smoothing', 0.5)
            p = _duration_pmf(_durations(durations, 'ref_segments'), edges, smoothing)
            q = np.full_like(p, 1.0 / p.size)
            out[c] = float(np.sum((p - q) * np.log(p / q)))
    return out


# ----------------------------------------------------------------- motion (eq. 23, 27–29)

def kinetic_energy(angles, *, fps: float = None) -> np.ndarray:
    """Return the kinetic energy of each joint (eq. 23) [shape=(T, J)].

    e_k^i = ‖v_k^i‖², with v_k^i = Σ_{j=1}^{2} j (θ_{k+j} − θ_{k−j}) / (2 Σ j²) the
    regression derivative over ±2 frames of joint i's three angles. The sequence is padded
    by repeating its first and last frame, so the two frames at each end see a flattened
    slope.

    Parameters
    ----------
    angles : array_like [shape=(T, J, 3) or (T, 3J), rad]
    fps : float, optional
        Frame rate [frames/s]. Without it the energy is in rad²/frame² (the paper's
        eq. 23); with it, in rad²/s² (multiplied by fps²).

    Returns
    -------
    np.ndarray [shape=(T, J)]
    """
    theta = _angles(angles, 'angles', 2)
    pad = np.pad(theta, ((2, 2), (0, 0), (0, 0)), mode='edge')
    n = len(theta)
    vel = ((pad[3:3 + n] - pad[1:1 + n]) + 2.0 * (pad[4:4 + n] - pad[0:n])) / 10.0
    energy = np.sum(vel ** 2, axis=2)
    if fps is not None:
        energy = energy * float(fps) ** 2
    return energy


def angular_jerk(angles, *, fps: float = MOTION_FPS) -> np.ndarray:
    """Return the jerk J_k^i of eq. 27 [shape=(T-3, J, 3), rad/s³].

    Row r is frame k = r + 2 (0-based): (θ_{k+1} − 3θ_k + 3θ_{k−1} − θ_{k−2}) / Δ³ with
    Δ = 1/fps, the third derivative at k - 1/2.
    """
    theta = _angles(angles, 'angles', 4)
    fps = float(fps)
    third = theta[3:] - 3.0 * theta[2:-1] + 3.0 * theta[1:-2] - theta[:-3]
    return third * fps ** 3


def jerkiness(angles, *, fps: float = MOTION_FPS) -> float:
    """Return the dimensionless jerkiness J of a motion sequence (eq. 27–28).

    J = sqrt(Δ Σ_k mean_i ‖J_k^i‖² · (KΔ)³ / v_a²), Hogan & Sternad's dimensionless jerk:
    eq. 28 with its sum read as an integral over time (Δ Σ_k) and K as the duration KΔ,
    which is the same number as eq. 28 evaluated in frame units (Δ = 1). It does not change
    with the frame rate or the amplitude of the motion, but grows with the duration
    (about as K² for a steady motion): compare sequences of equal length, as the paper's
    average over validation segments does. v_a is the mean angular speed
    ‖θ_k^i − θ_{k−1}^i‖/Δ over all frames and joints. A motion that never moves has no
    defined jerkiness: NaN with a warning.

    Parameters
    ----------
    angles : array_like [shape=(T, J, 3) or (T, 3J), rad]
    fps : float
        Frame rate [frames/s].

    Returns
    -------
    float
        Lower is smoother.
    """
    theta = _angles(angles, 'angles', 4)
    fps = float(fps)
    if not fps > 0:
        raise ParameterError(f'fps={fps} must be a positive frame rate [frames/s].')
    delta = 1.0 / fps
    jerk = angular_jerk(theta, fps=fps)
    v_a = float(np.mean(np.linalg.norm(np.diff(theta, axis=0), axis=2))) * fps
    if v_a == 0.0:
        warnings.warn('The motion never moves: jerkiness is undefined (NaN).', stacklevel=2)
        return float('nan')
    k = len(theta)
    total = delta * np.sum(np.mean(np.sum(jerk ** 2, axis=2), axis=1))
    return float(np.sqrt(total * (k * delta) ** 3 / v_a ** 2))


def kinetic_energy_rmse(e_o, e_s, *, normalize='reference') -> float:
    """Return the RMSE between original and synthesized kinetic energies (eq. 29).

    RMSE = sqrt(Σ_k ‖e_k^o − e_k^s‖² / (J K)), after scaling as ``normalize`` says:
    'reference' (default) divides both streams by the root mean square of e^o, so a
    synthesis that stands still scores 1 and the score does not depend on units or frame
    rate (the paper's 0.25–0.86 suggest a normalised scale); 'each' divides each stream by
    its own root mean square (compares the time course only); None uses the raw energies.

    Parameters
    ----------
    e_o, e_s : array_like [shape=(T, J)]
        Kinetic energies (eq. 23) of the original and the synthesized motion.
    normalize : {'reference', 'each', None}

    Returns
    -------
    float
        NaN with a warning where a normalising scale is zero.
    """
    e_o, e_s = validate(e_o, e_s, min_length=1)
    if normalize not in _NORMALIZE:
        raise ParameterError(f'normalize={normalize!r}; use one of reference, each, None.')
    rms_o = float(np.sqrt(np.mean(e_o ** 2)))
    rms_s = float(np.sqrt(np.mean(e_s ** 2)))
    scales = {'reference': (rms_o, rms_o), 'each': (rms_o, rms_s), None: (1.0, 1.0)}
    s_o, s_s = scales[normalize]
    if s_o == 0.0 or s_s == 0.0:
        warnings.warn(f'A kinetic energy stream is all zero; normalize={normalize!r} is '
                      'undefined (NaN).', stacklevel=2)
        return float('nan')
    return float(np.sqrt(np.mean((e_o / s_o - e_s / s_s) ** 2)))


# ----------------------------------------------------------------- Table 7

def correlation_outliers(gammas, thresholds=OUTLIER_THRESHOLDS) -> dict:
    """Return Table 7's statistics of per-window correlations γ (eq. 30–32).

    Parameters
    ----------
    gammas : array_like [shape=(n_windows,)]
        ρ_{k,0}(F^p, E) per window, e.g. from :func:`zero_lag_cca`.
    thresholds : sequence of float
        Outlier thresholds (Table 7: 0.25, 0.20, 0.15).

    Returns
    -------
    dict
        ``mean``, ``std`` and ``pct_above_<t>`` (percent of windows with γ > t) per t.
    """
    g, _ = validate(np.ravel(gammas), np.ravel(gammas), min_length=1, names=('gammas',) * 2)
    out = {'mean': float(np.mean(g)), 'std': float(np.std(g))}
    for t in thresholds:
        out[f'pct_above_{float(t):g}'] = float(100.0 * np.mean(g > t))
    return out


# ----------------------------------------------------------------- evaluate

def _safe(func, *args, **kwargs):
    """Run a score; undefined cases (no beats, still motion) give NaN instead of failing."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            warnings.simplefilter('ignore', UserWarning)
            return func(*args, **kwargs)
    except ParameterError:
        return float('nan')


def _pair(result):
    return result if isinstance(result, tuple) else (float('nan'), float('nan'))


def evaluate(reference_angles, estimated_angles, *, fps: float = MOTION_FPS, prosody=None,
             ref_segments=None, est_segments=None, rng=None, window_s: float = WINDOW_S,
             max_lag_s: float = MAX_LAG_S, hop_s: float = 0.2, n_shifts: int = 20,
             intensity_column: int = 0, sigma: float = 0.1) -> dict:
    """Return every score of §6.3–6.6 for one (original, synthesized) pair, by name.

    Parameters
    ----------
    reference_angles, estimated_angles : array_like [shape=(T, J, 3) or (T, 3J), rad]
        Original (motion capture) and synthesized joint angles on one grid.
    fps : float
        Frame rate [frames/s].
    prosody : array_like [shape=(T, d)], optional
        Prosody features resampled to the motion grid; enables ρ*(E^s, F^p), S_WCLC, the
        γ statistics of Table 7 and beat alignment (column intensity_column = intensity).
    ref_segments, est_segments : list of (class, start_frame, n_frames), optional
        Gesture phrases on the HSMM grid; enable the duration KL scores.
    rng : np.random.Generator or int, optional
        Source of the chance-control shifts.
    window_s, max_lag_s : float
        W and τ_max [s] (paper: 6 and 1).
    hop_s : float
        Step between window anchors [s]; 0.2 s instead of one frame keeps the chance
        controls affordable and changes ρ* little (windows overlap by 97 %).
    n_shifts : int
        Random shifts per chance control.
    intensity_column : int
        Column of prosody that holds the intensity contour.
    sigma : float
        Beat-alignment tolerance [s].

    Returns
    -------
    dict of str to float
        NaN where a score is undefined for this input (e.g. no motion beats).
    """
    ref = _angles(reference_angles, 'reference_angles', 4)
    est = _angles(estimated_angles, 'estimated_angles', 4)
    validate(ref, est, names=('reference_angles', 'estimated_angles'))
    rng = np.random.default_rng(rng)
    e_o, e_s = kinetic_energy(ref), kinetic_energy(est)
    win = dict(fps=fps, window_s=window_s, max_lag_s=max_lag_s, hop_s=hop_s)
    scores = {'kinetic_energy_rmse': _safe(kinetic_energy_rmse, e_o, e_s),
              'kinetic_energy_rmse_shape': _safe(kinetic_energy_rmse, e_o, e_s,
                                                 normalize='each'),
              'jerkiness_reference': _safe(jerkiness, ref, fps=fps),
              'jerkiness_estimated': _safe(jerkiness, est, fps=fps)}
    scores['rho_star_motion'] = _safe(rho_star, e_s, e_o, **win)
    scores['rho_star_motion_chance_mean'], scores['rho_star_motion_chance_std'] = _pair(
        _safe(chance_control, e_s, e_o, n_shifts=n_shifts, rng=rng, **win))
    if prosody is not None:
        f_p, _ = validate(prosody, e_s, same_shape=False, names=('prosody', 'motion'))
        f_p = f_p.reshape(len(f_p), -1)
        scores.update(_prosody_scores(f_p, e_o, e_s, ref, est, rng, win, n_shifts,
                                      intensity_column, sigma))
        scores['wclc'] = 0.5 * (scores['rho_star_motion'] + scores['rho_star_prosody'])
    if ref_segments is not None and est_segments is not None:
        ref_d = [n for _, _, n in ref_segments]
        est_d = [n for _, _, n in est_segments]
        scores['duration_kl'] = duration_kl(ref_d, est_d)
        per_class = duration_kl_per_class(ref_segments, est_segments)
        scores['duration_kl_class_mean'] = float(np.mean(list(per_class.values())))
    return scores


def _prosody_scores(f_p, e_o, e_s, ref, est, rng, win, n_shifts, intensity_column,
                    sigma) -> dict:
    fps = win['fps']
    out = {'rho_star_prosody': _safe(rho_star, e_s, f_p, **win)}
    out['rho_star_prosody_chance_mean'], out['rho_star_prosody_chance_std'] = _pair(
        _safe(chance_control, e_s, f_p, n_shifts=n_shifts, rng=rng, **win))
    zero = dict(fps=fps, window_s=win['window_s'], hop_s=win['hop_s'])
    for tag, energy in (('po', e_o), ('ps', e_s)):
        gammas = _safe(zero_lag_cca, f_p, energy, **zero)
        if np.ndim(gammas) == 1:
            for key, value in correlation_outliers(gammas).items():
                out[f'gamma_{tag}_{key}'] = value
    out['gamma_ps_chance_mean'], out['gamma_ps_chance_std'] = _pair(
        _safe(chance_control, f_p, e_s, n_shifts=n_shifts, rng=rng, max_lag_s=0.0, **zero))
    times = np.arange(len(f_p)) / fps
    peaks = _safe(prosodic_peaks, f_p[:, intensity_column], times)
    for tag, angles in (('reference', ref), ('estimated', est)):
        beats = _safe(motion_beats, angles, fps=fps)
        out[f'beat_align_{tag}'] = _safe(beat_alignment, beats, peaks, sigma=sigma)
    beats = _safe(motion_beats, est, fps=fps)
    out['beat_align_estimated_chance_mean'], out['beat_align_estimated_chance_std'] = _pair(
        _safe(beat_alignment_chance, beats, peaks, duration_s=len(f_p) / fps, sigma=sigma,
              n_shifts=n_shifts, rng=rng))
    return out
