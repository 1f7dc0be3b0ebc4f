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


"""Time warping, boundary smoothing and bounds of the synthesized trajectory (§5)."""

import numpy as np
import pytest

from gesture_synth.synthesis.animation import blend_weights, TrajectoryBuilder, warp_phrase
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.model.pool import GesturePool
from gesture_synth.motion.trajectory import join_trajectories
from gesture_synth.synthesis.unit_selection import PhraseRequest, select_units


def smooth_pool(rng, n_phrases=12, n_channels=4):
    phrases, labels, rhythm = [], [], []
    for i in range(n_phrases):
        n = int(rng.integers(20, 60))
        t = np.linspace(0, 1, n)[:, None]
        base = rng.uniform(-1.5, 1.5, n_channels)
        phrases.append(base + 0.4 * np.sin(2 * np.pi * t * rng.uniform(0.5, 2, n_channels)))
        labels.append(i % 3)
        rhythm.append(np.full(8, 1 / 8))
    return GesturePool.from_phrases([f'j{k}' for k in range(n_channels)], 30.0, labels,
                                    phrases, rhythm)


def test_warp_keeps_endpoints_and_length():
    frames = np.linspace(0, 1, 10)[:, None]
    out = warp_phrase(frames, np.arange(20) / 30.0, 20 / 30.0)
    assert out.shape == (20, 1)
    assert out[0, 0] == pytest.approx(0.0)
    assert out[-1, 0] == pytest.approx(1.0)
    assert np.all(np.diff(out[:, 0]) >= 0)


def test_blend_weights_start_at_one_and_end_at_zero():
    w = blend_weights(30, 12, 4.0)
    assert w[0] == pytest.approx(1.0)
    assert np.all(w[12:] == 0)
    assert np.all(np.diff(w[:13]) < 0)


def test_synthesized_motion_is_continuous_and_in_range(rng):
    pool = smooth_pool(rng)
    reqs, t = [], 0.0
    for _ in range(15):
        d = float(rng.uniform(0.4, 2.5))
        reqs.append(PhraseRequest(int(rng.integers(3)), t, d, np.full(8, 1 / 8)))
        t += d
    units = select_units(pool, reqs)
    builder = TrajectoryBuilder(pool.channel_names, 30.0, max_step=pool.max_step(),
                                limits=pool.joint_range())
    traj = join_trajectories([builder.append(pool.phrase(u), r.start_s, r.duration_s, r.label)
                              for r, u in zip(reqs, units)], pool.channel_names)
    steps = np.abs(np.diff(traj.positions, axis=0))
    assert np.all(steps <= pool.max_step()[None, :] + 1e-12)
    low, high = pool.joint_range()
    assert np.all(traj.positions >= low - 1e-12) and np.all(traj.positions <= high + 1e-12)
    np.testing.assert_allclose(np.diff(traj.times), 1 / 30.0, rtol=1e-9)
    assert traj.duration_s == pytest.approx(t - 1 / 30.0, abs=1 / 30.0)


def test_no_two_pi_jump_across_a_boundary():
    a = np.full((10, 1), np.pi - 0.05)
    b = np.full((10, 1), -np.pi + 0.05)      # the same direction, one turn away
    builder = TrajectoryBuilder(['j'], 30.0)
    first = builder.append(a, 0.0, 10 / 30)
    second = builder.append(b, 10 / 30, 10 / 30)
    joined = np.concatenate([first.positions, second.positions])
    assert np.max(np.abs(np.diff(joined[:, 0]))) < 0.2


def test_baseline_covers_the_duration(rng):
    pool = smooth_pool(rng)
    traj, phrases = baseline_trajectory(pool, 12.0, fps=30.0, rng=rng)
    assert len(traj) == 360
    assert sum(d for _, _, d in phrases) == pytest.approx(12.0)
    assert set(np.unique(traj.labels)) <= {0, 1, 2}


def blend_as_computed(builder, k):
    """Return the blend weights as the builder computed them at every call, before the table."""
    window = int(round(builder.smooth_s * builder.fps))
    if window <= 0:
        return np.zeros(len(k))
    tau = builder.tau_s * builder.fps
    k = np.asarray(k, dtype=float)
    floor = np.exp(-window / tau)
    w = (np.exp(-k / tau) - floor) / (1.0 - floor)
    w[k >= window] = 0.0
    return w


@pytest.mark.parametrize('smooth_s', [0.0, 0.02, 0.4])
def test_blend_table_gives_the_formula_to_the_bit(rng, smooth_s):
    builder = TrajectoryBuilder(['a'], 30.0, smooth_s=smooth_s, tau_s=0.12)
    for n in (1, 2, 7, 40):
        k = rng.integers(0, 30, n)
        np.testing.assert_array_equal(builder._blend(k), blend_as_computed(builder, k))
    builder.smooth_s = 0.2                                 # a changed window: a new table
    k = np.arange(12)
    np.testing.assert_array_equal(builder._blend(k), blend_as_computed(builder, k))


def test_one_sample_interpolation_is_the_vector_one(rng):
    builder = TrajectoryBuilder(['a', 'b'], 30.0)
    builder.begin(rng.normal(size=(9, 2)), 0.0, 1.0)
    for u in np.concatenate([[0.0, 0.5, 0.7, 8.5, 9.0], rng.uniform(0, 9, 20)]):
        one = builder._piece_frames(np.array([u]))
        both = builder._piece_frames(np.array([u, u]))
        np.testing.assert_array_equal(one, both[:1])
