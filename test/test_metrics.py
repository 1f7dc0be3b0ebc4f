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

"""Tests of the evaluation metrics against known answers and independent computations."""

import numpy as np
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from gesture_synth.evaluation import metrics
from gesture_synth.errors import ParameterError

FPS = 30.0


def _reference_cca(x, y):
    """First canonical correlation by Björck–Golub: top singular value of Qxᵀ Qy."""
    qx, _ = np.linalg.qr(x - x.mean(axis=0))
    qy, _ = np.linalg.qr(y - y.mean(axis=0))
    return np.linalg.svd(qx.T @ qy, compute_uv=False)[0]


def _smooth_motion(rng, n_frames, n_joints=4):
    t = np.arange(n_frames) / FPS
    freqs = rng.uniform(0.3, 1.5, size=(1, n_joints, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(1, n_joints, 3))
    return 0.4 * np.sin(2 * np.pi * freqs * t[:, None, None] + phase)


# ----------------------------------------------------------------- durations

def test_duration_kl_identical_is_zero_and_symmetric(rng):
    a = rng.integers(1, 200, size=300)
    b = rng.integers(20, 300, size=250)
    assert metrics.duration_kl(a, a) == 0.0
    assert_allclose(metrics.duration_kl(a, b), metrics.duration_kl(b, a), rtol=1e-12)
    assert metrics.duration_kl(a, b) > 0


def test_duration_kl_matches_direct_formula():
    edges = np.array([0.5, 10.5, 20.5, 30.5])
    ref = [1, 2, 3, 15, 15, 25]          # counts 3, 2, 1
    est = [5, 12, 13, 14, 22, 29, 400]   # counts 1, 3, 3 (400 clipped into the last bin)
    p = (np.array([3, 2, 1]) + 0.1) / 6.3
    q = (np.array([1, 3, 3]) + 0.1) / 7.3
    expected = np.sum(p * np.log(p / q)) + np.sum(q * np.log(q / p))
    assert_allclose(metrics.duration_kl(ref, est, bins=edges, smoothing=0.1), expected,
                    rtol=1e-12)


def test_duration_kl_per_class():
    ref = [(0, 0, 10), (1, 10, 40), (0, 50, 12), (1, 62, 38)]
    same = metrics.duration_kl_per_class(ref, ref, bins=8)
    assert same == {0: 0.0, 1: 0.0}
    est = [(0, 0, 10), (0, 10, 12)]  # class 1 never produced
    out = metrics.duration_kl_per_class(ref, est, bins=8)
    assert out[0] == 0.0 and out[1] > 0
    edges = np.linspace(0.5, 400.5, 9)
    p = (np.histogram([40, 38], bins=edges)[0] + 0.5) / 6.0
    q = np.full(8, 1 / 8)
    assert_allclose(out[1], np.sum((p - q) * np.log(p / q)), rtol=1e-12)


@pytest.mark.parametrize('bad, match', [([], 'empty'), ([3, np.nan], 'finite'),
                                        ([0, 4], 'at least 1 frame')])
def test_duration_kl_rejects(bad, match):
    with pytest.raises(ParameterError, match=match):
        metrics.duration_kl(bad, [3, 4])
    with pytest.raises(ParameterError, match='smoothing'):
        metrics.duration_kl([3], [4], smoothing=0)


# ----------------------------------------------------------------- kinetic energy, jerk

def test_kinetic_energy_of_a_ramp_is_slope_squared(rng):
    slopes = rng.normal(size=(4, 3))
    k = np.arange(50)[:, None, None]
    angles = 0.3 + slopes * k
    energy = metrics.kinetic_energy(angles)
    expected = np.sum(slopes ** 2, axis=1)
    assert energy.shape == (50, 4)
    assert_allclose(energy[2:-2], np.broadcast_to(expected, (46, 4)), rtol=1e-12)
    assert np.all(energy[[0, -1]] < expected)  # padded ends see a flattened slope
    assert_allclose(metrics.kinetic_energy(angles.reshape(50, 12), fps=FPS)[2:-2],
                    np.broadcast_to(expected * FPS ** 2, (46, 4)), rtol=1e-12)


def test_jerk_of_a_cubic_is_its_third_derivative(rng):
    c = rng.normal(size=(4, 4, 3))
    t = np.arange(40)[:, None, None] / FPS
    angles = c[0] + c[1] * t + c[2] * t ** 2 + c[3] * t ** 3
    jerk = metrics.angular_jerk(angles, fps=FPS)
    assert jerk.shape == (37, 4, 3)
    assert_allclose(jerk, np.broadcast_to(6 * c[3], jerk.shape), rtol=1e-6)


def test_jerkiness_brute_force_and_invariance(rng):
    angles = _smooth_motion(rng, 300) + 0.002 * rng.normal(size=(300, 4, 3))
    delta = 1 / FPS
    total = 0.0
    for k in range(3, 300):
        for i in range(4):
            jk = (angles[k] - 3 * angles[k - 1] + 3 * angles[k - 2] - angles[k - 3])[i]
            total += np.sum((jk / delta ** 3) ** 2) / 4
    speeds = [np.linalg.norm(angles[k, i] - angles[k - 1, i]) / delta
              for k in range(1, 300) for i in range(4)]
    expected = np.sqrt(delta * total * (300 * delta) ** 3 / np.mean(speeds) ** 2)
    got = metrics.jerkiness(angles, fps=FPS)
    assert_allclose(got, expected, rtol=1e-10)
    assert_allclose(metrics.jerkiness(3.0 * angles, fps=FPS), got, rtol=1e-10)
    assert_allclose(metrics.jerkiness(angles, fps=60.0), got, rtol=1e-10)


def test_jerkiness_prefers_smooth_motion(rng):
    smooth = _smooth_motion(rng, 300)
    jumpy = smooth.copy()
    jumpy[::25] += 0.2
    assert metrics.jerkiness(jumpy) > 5 * metrics.jerkiness(smooth)


def test_jerkiness_of_still_motion_is_nan():
    with pytest.warns(UserWarning, match='never moves'):
        assert np.isnan(metrics.jerkiness(np.zeros((20, 4, 3))))


def test_kinetic_energy_rmse(rng):
    e_o = rng.gamma(2.0, size=(100, 4))
    assert metrics.kinetic_energy_rmse(e_o, e_o) == 0.0
    assert_allclose(metrics.kinetic_energy_rmse(e_o, np.zeros_like(e_o)), 1.0, rtol=1e-12)
    e_s = rng.gamma(2.0, size=(100, 4))
    raw = np.sqrt(np.sum((e_o - e_s) ** 2) / 4 / 100)  # eq. 29 as printed
    assert_allclose(metrics.kinetic_energy_rmse(e_o, e_s, normalize=None), raw, rtol=1e-12)
    assert_allclose(metrics.kinetic_energy_rmse(e_o, 7 * e_o, normalize='each'), 0.0,
                    atol=1e-12)


# ----------------------------------------------------------------- CCA

def test_cca_of_linear_transform_is_one(rng):
    x = rng.normal(size=(2000, 3))
    y = x @ rng.normal(size=(3, 5)) + 1e-6 * rng.normal(size=(2000, 5))
    assert_allclose(metrics.cca_correlation(x, y), 1.0, atol=1e-3)
    assert metrics.cca_correlation(x, rng.normal(size=(2000, 4))) < 0.15


def test_cca_matches_qr_svd_reference(rng):
    x = rng.normal(size=(500, 4))
    y = 0.3 * x[:, :2] @ rng.normal(size=(2, 6)) + rng.normal(size=(500, 6))
    assert_allclose(metrics.cca_correlation(x, y, reg=0.0), _reference_cca(x, y), rtol=1e-9)
    assert_allclose(metrics.cca_correlation(y, x, reg=0.0), _reference_cca(x, y), rtol=1e-9)
    a, b = x[:, 0], y[:, 0]
    assert_allclose(metrics.cca_correlation(a, b, reg=0.0), abs(np.corrcoef(a, b)[0, 1]),
                    rtol=1e-9)


def _generalized_cca(x, y):
    """ρ of eq. 22 as scipy.linalg.eigh solves it: C_xy C_yy⁻¹ C_yx u = ρ² C_xx u."""
    x = x.reshape(len(x), -1) - x.reshape(len(x), -1).mean(axis=0)
    y = y.reshape(len(y), -1) - y.reshape(len(y), -1).mean(axis=0)
    cxx, cyy, cxy = x.T @ x, y.T @ y, x.T @ y
    top = scipy.linalg.eigh(cxy @ np.linalg.solve(cyy, cxy.T), cxx, eigvals_only=True)[-1]
    return np.sqrt(top)


def test_cca_matches_the_generalized_eigenproblem(rng):
    for p, q in [(1, 1), (1, 3), (2, 2), (4, 4), (4, 2), (3, 7), (8, 5)]:
        x = rng.normal(size=(300, p))
        y = 0.5 * x[:, :1] @ rng.normal(size=(1, q)) + rng.normal(size=(300, q))
        assert_allclose(metrics.cca_correlation(x, y, reg=0.0), _generalized_cca(x, y),
                        rtol=1e-9, err_msg=f'p={p}, q={q}')


def test_top_eigenvalue_matches_scipy_eigh(rng):
    from gesture_synth.evaluation.correlation import _top_eigenvalue
    cases = []
    for p in range(1, 9):
        a = rng.normal(size=(p, p + 2))
        cases.append(a @ a.T)                                # generic PSD
        cases.append(np.outer(a[:, 0], a[:, 0]))             # rank one
        cases.append(np.eye(p) * 0.7)                        # one root of multiplicity p
        v, _ = np.linalg.qr(rng.normal(size=(p, p)))
        cases.append(v @ np.diag(np.r_[[0.9, 0.9], np.linspace(0.1, 0.5, p)][:p]) @ v.T)
    for gram in cases:
        expected = scipy.linalg.eigh(gram, eigvals_only=True)[-1]
        assert_allclose(_top_eigenvalue(gram.copy()), expected, rtol=1e-9, atol=1e-12,
                        err_msg=str(gram))


def test_lagged_cca_windows_match_the_generalized_eigenproblem(rng):
    x = rng.normal(size=(90, 4))
    y = np.roll(x[:, :2], 2, axis=0) @ rng.normal(size=(2, 4)) + rng.normal(size=(90, 4))
    anchors, lags, rho = metrics.lagged_cca(x, y, fps=10, window_s=3.0, max_lag_s=0.3,
                                            hop_s=0.7, reg=0.0)
    for i, k in enumerate(anchors):
        for j, tau in enumerate(lags):
            xs, ys = (k, k + tau) if tau <= 0 else (k - tau, k)    # eq. 24
            assert_allclose(rho[i, j], _generalized_cca(x[xs:xs + 30], y[ys:ys + 30]),
                            rtol=1e-8)


def test_cca_of_constant_stream_is_zero(rng):
    assert metrics.cca_correlation(np.full((100, 2), 0.1), rng.normal(size=(100, 3))) == 0.0


def test_lagged_cca_matches_brute_force(rng):
    x = rng.normal(size=(60, 4))
    y = rng.normal(size=(60, 3))
    anchors, lags, rho = metrics.lagged_cca(x, y, fps=10, window_s=2.0, max_lag_s=0.3,
                                            hop_s=0.5)
    assert_array_equal(lags, np.arange(-3, 4))
    assert_array_equal(anchors, np.arange(3, 41, 5))
    for i, k in enumerate(anchors):
        for j, tau in enumerate(lags):
            xs = k if tau <= 0 else k - tau       # eq. 24
            ys = k + tau if tau <= 0 else k
            expected = metrics.cca_correlation(x[xs:xs + 20], y[ys:ys + 20])
            assert_allclose(rho[i, j], expected, rtol=1e-7)


def test_lagged_cca_is_mirror_symmetric(rng):
    x = rng.normal(size=(400, 4))
    y = rng.normal(size=(400, 2))
    _, _, xy = metrics.lagged_cca(x, y, fps=FPS)
    _, _, yx = metrics.lagged_cca(y, x, fps=FPS)
    assert_allclose(xy, yx[:, ::-1], rtol=1e-8)


def test_windowed_cca_recovers_a_delay(rng):
    x = rng.normal(size=(900, 4))
    y = np.roll(x, 10, axis=0) @ rng.normal(size=(4, 4))   # y lags x by 10 frames
    rho, lag = metrics.windowed_cca(x, y, fps=FPS, return_lags=True)
    assert_array_equal(lag, 10)
    assert_allclose(metrics.rho_star(x, y, fps=FPS), 1.0, atol=1e-3)
    assert_allclose(rho, 1.0, atol=1e-3)


def test_windowed_cca_of_still_window_is_zero(rng):
    x = rng.normal(size=(600, 4))
    x[:300] = 1.0
    rho = metrics.windowed_cca(x, rng.normal(size=(600, 3)), fps=FPS, max_lag_s=0.0)
    assert np.all(rho[:100] == 0.0) and np.all(rho[-50:] > 0)


def test_chance_control_of_unrelated_streams_is_the_score(rng):
    x = rng.normal(size=(1500, 4))
    y = rng.normal(size=(1500, 3))
    kw = dict(fps=FPS, window_s=3.0, max_lag_s=0.5, hop_s=0.5)
    score = metrics.rho_star(x, y, **kw)
    mean, std = metrics.chance_control(x, y, n_shifts=8, rng=rng, **kw)
    assert abs(score - mean) < max(4 * std, 0.03)
    related = x[:, :3] + rng.normal(size=(1500, 3))
    mean_r, std_r = metrics.chance_control(x, related, n_shifts=8, rng=rng, **kw)
    assert metrics.rho_star(x, related, **kw) > mean_r + 10 * std_r


def test_wclc_is_the_mean_of_two_rho_stars(rng):
    e_s, e_o, f_p = (rng.normal(size=(400, d)) for d in (4, 4, 3))
    expected = 0.5 * (metrics.rho_star(e_s, e_o, fps=FPS) + metrics.rho_star(e_s, f_p, fps=FPS))
    assert_allclose(metrics.wclc_score(e_s, e_o, f_p, fps=FPS), expected, rtol=1e-12)


def test_correlation_outliers():
    g = np.array([0.1, 0.16, 0.22, 0.3, 0.05])
    out = metrics.correlation_outliers(g)
    assert_allclose(out['mean'], np.mean(g), rtol=1e-12)
    assert_allclose(out['std'], np.std(g), rtol=1e-12)
    assert out['pct_above_0.25'] == 20.0
    assert out['pct_above_0.2'] == 40.0
    assert out['pct_above_0.15'] == 60.0


# ----------------------------------------------------------------- beat alignment

def test_beat_alignment_known_answers(rng):
    beats = np.sort(rng.uniform(0, 30, size=40))
    assert metrics.beat_alignment(beats, beats) == 1.0
    assert metrics.beat_alignment(beats, beats + 100.0) < 1e-100
    assert_allclose(metrics.beat_alignment([1.0], [0.0, 1.1, 5.0], sigma=0.1), np.exp(-0.5),
                    rtol=1e-12)
    mean, std = metrics.beat_alignment_chance(beats, beats, duration_s=30.0, rng=rng)
    assert mean < 0.8 and std > 0


def test_motion_beats_are_speed_minima():
    t = np.arange(300) / FPS
    angles = np.zeros((300, 4, 3))
    angles[:, :, 0] = np.sin(2 * np.pi * 1.0 * t)[:, None]   # at rest at every extremum
    beats = metrics.motion_beats(angles, fps=FPS)
    assert_allclose(beats, 0.25 + 0.5 * np.arange(len(beats)), atol=1.5 / FPS)
    assert len(beats) >= 18


def test_prosodic_peaks():
    times = np.arange(400) * 0.025
    intensity = 60 + 10 * np.exp(-((times[:, None] - [1.0, 3.0, 6.5]) / 0.05) ** 2).sum(1)
    assert_allclose(metrics.prosodic_peaks(intensity, times), [1.0, 3.0, 6.5], atol=0.013)


# ----------------------------------------------------------------- evaluate, validation

def test_evaluate_reports_named_scores(rng):
    ref = _smooth_motion(rng, 900)
    est = ref + 0.05 * _smooth_motion(rng, 900)
    prosody = np.column_stack([metrics.kinetic_energy(ref).sum(1), rng.normal(size=900)])
    segments = [(0, 0, 40), (1, 40, 80), (0, 120, 44)]
    out = metrics.evaluate(ref, est, fps=FPS, prosody=prosody, ref_segments=segments,
                           est_segments=segments, rng=rng, n_shifts=3, hop_s=1.0)
    for key in ('kinetic_energy_rmse', 'jerkiness_estimated', 'rho_star_motion',
                'rho_star_motion_chance_mean', 'rho_star_prosody', 'wclc', 'gamma_po_mean',
                'gamma_ps_pct_above_0.25', 'gamma_ps_chance_mean', 'beat_align_estimated',
                'beat_align_estimated_chance_mean', 'duration_kl', 'duration_kl_class_mean'):
        assert isinstance(out[key], float) and np.isfinite(out[key]), key
    assert out['duration_kl'] == 0.0
    assert out['rho_star_motion'] > out['rho_star_motion_chance_mean']
    assert out['kinetic_energy_rmse'] < 0.5


def _bvh_arm_angles(path):
    """Return the four arm joints' rotations [shape=(T, 4, 3), rad] of a BVH (Z, Y, X)."""
    lines = path.read_text().splitlines()
    offsets, column, joint = {}, 0, None
    for line in lines:
        words = line.split()
        if words and words[0] in ('ROOT', 'JOINT'):
            joint = words[1]
        elif words and words[0] == 'CHANNELS':
            offsets[joint] = column + int(words[1]) - 3
            column += int(words[1])
        elif words and words[0] == 'MOTION':
            break
    start = next(i for i, s in enumerate(lines) if s.startswith('Frame Time')) + 1
    frames = np.array([[float(v) for v in s.split()] for s in lines[start:] if s.strip()])
    cols = [offsets[j] + c for j in ('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')
            for c in range(3)]
    return np.deg2rad(frames[:, cols]).reshape(len(frames), 4, 3)


def test_evaluate_on_real_take_motion(zeggs):
    """The real take (read at run time, never stored): itself scores as the best match."""
    angles = _bvh_arm_angles(zeggs['bvh'])
    assert len(angles) > 1800
    half = len(angles) // 2
    first, second = angles[:half], angles[half:2 * half]
    same = metrics.evaluate(first, first, fps=FPS, n_shifts=3, hop_s=1.0, rng=1)
    other = metrics.evaluate(first, second, fps=FPS, n_shifts=3, hop_s=1.0, rng=1)
    assert same['kinetic_energy_rmse'] == 0.0
    assert_allclose(same['rho_star_motion'], 1.0, atol=1e-3)
    assert other['rho_star_motion'] < 0.9
    assert abs(other['rho_star_motion'] - other['rho_star_motion_chance_mean']) < 0.15
    assert np.isfinite(same['jerkiness_reference'])


NAN3 = np.full((40, 4, 3), np.nan)


@pytest.mark.parametrize('func, args, kwargs', [
    (metrics.kinetic_energy, (NAN3,), {}),
    (metrics.angular_jerk, (NAN3,), {}),
    (metrics.jerkiness, (NAN3,), {}),
    (metrics.motion_beats, (NAN3,), {}),
    (metrics.kinetic_energy_rmse, (np.ones((5, 4)), np.full((5, 4), np.nan)), {}),
    (metrics.cca_correlation, (np.ones((50, 4)), np.full((50, 2), np.nan)), {}),
    (metrics.rho_star, (np.ones((400, 4)), np.full((400, 2), np.nan)), {'fps': FPS}),
    (metrics.windowed_cca, (np.full((400, 4), np.nan), np.ones((400, 2))), {'fps': FPS}),
    (metrics.correlation_outliers, ([0.1, np.nan],), {}),
    (metrics.beat_alignment, ([np.nan], [1.0]), {}),
    (metrics.prosodic_peaks, (np.full(10, np.nan), np.arange(10.0)), {}),
    (metrics.evaluate, (NAN3, np.zeros((40, 4, 3))), {}),
])
def test_every_metric_rejects_nan(func, args, kwargs):
    with pytest.raises(ParameterError, match='NaN'):
        func(*args, **kwargs)


@pytest.mark.parametrize('func, args, kwargs, match', [
    (metrics.kinetic_energy_rmse, (np.ones((5, 4)), np.ones((6, 4))), {}, 'mismatch'),
    (metrics.cca_correlation, (np.ones((50, 4)), np.ones((49, 2))), {}, 'mismatch'),
    (metrics.wclc_score, (np.ones((400, 4)), np.ones((400, 4)), np.ones((399, 2))),
     {'fps': FPS}, 'mismatch'),
    (metrics.chance_control, (np.ones((400, 4)), np.ones((300, 2))), {'fps': FPS}, 'mismatch'),
    (metrics.evaluate, (np.zeros((40, 4, 3)), np.zeros((41, 4, 3))), {}, 'mismatch'),
    (metrics.evaluate, (np.zeros((40, 4, 3)), np.zeros((40, 4, 3))),
     {'prosody': np.zeros((39, 2))}, 'mismatch'),
    (metrics.kinetic_energy, (np.zeros((40, 4, 2)),), {}, 'Euler'),
    (metrics.windowed_cca, (np.ones((100, 4)), np.ones((100, 2))), {'fps': FPS}, 'at least'),
    (metrics.chance_control, (np.ones((400, 4)), np.ones((400, 2))), {'fps': FPS}, 'short'),
    (metrics.kinetic_energy_rmse, (np.ones((5, 4)), np.ones((5, 4))),
     {'normalize': 'max'}, 'normalize'),
    (metrics.lagged_cca, (np.ones((400, 4)), np.ones((400, 2))), {'fps': -1}, 'fps'),
    (metrics.beat_alignment, ([], [1.0]), {}, 'empty'),
])
def test_every_metric_rejects_bad_shapes(func, args, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        func(*args, **kwargs)
