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

from gesture_synth.errors import ParameterError
from gesture_synth.synthesis.animation import blend_weights, TrajectoryBuilder, warp_phrase
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.model.pool import GesturePool
from gesture_synth.motion.trajectory import join_trajectories, slew_limit, Trajectory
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


@pytest.mark.parametrize('live', [False, True])
def test_a_steady_motion_cut_into_phrases_keeps_moving_across_the_joins(rng, live):
    """A ramp cut into consecutive phrases, joined at their recorded times: no held pose.

    Known truth: the ramp moves one step per sample everywhere, so its joined phrases must
    too, near enough. The warp's first sample of a phrase is its first frame, half a step
    ahead of the ramp at that time; the join's correction of that half step decays over
    the window, so each step stays within (0.5, 1.5) of the ramp's. Joined to the last
    pose itself (the join before), the first sample of every phrase repeated the last one:
    a step of 0.
    """
    step = 0.01
    ramp = (step * np.arange(300))[:, None] * np.ones((1, 2))
    cuts = np.concatenate([[0], np.sort(rng.choice(np.arange(10, 290), 12, replace=False)),
                           [300]])
    builder, parts = TrajectoryBuilder(['a', 'b'], 30.0), []
    for a, b in zip(cuts[:-1], cuts[1:]):
        start, duration = a / 30.0, (b - a) / 30.0
        if live:
            builder.begin(ramp[a:b], start, duration)
            parts += [builder.extend(start + k / 30.0) for k in range(1, b - a + 1)]
        else:
            parts.append(builder.append(ramp[a:b], start, duration))
    steps = np.diff(join_trajectories(parts, ['a', 'b']).positions, axis=0)[1:]  # past the
    assert steps.min() > 0.5 * step - 1e-12                         # first phrase's half step
    assert steps.max() < 1.5 * step + 1e-12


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


class NumpyBuilder(TrajectoryBuilder):
    """TrajectoryBuilder with append as it was before its kernel: numpy steps (reference)."""

    def append(self, frames, start_s, duration_s, label=-1):
        end_index = int(np.ceil((start_s + duration_s) * self.fps - 1e-9))
        idx = np.arange(self.next_index, max(end_index, self.next_index))
        t = idx / self.fps
        if len(idx) == 0:
            return self._empty()
        rel = np.clip(t - start_s, 0.0, None)
        out = warp_phrase(np.asarray(frames, dtype=float), rel, duration_s)
        if self.last is not None:
            aim = self.last + (0.0 if self.last_step is None else self.last_step)
            turns = np.round((aim - out[0]) / (2 * np.pi))
            out = out + 2 * np.pi * turns
            gap = aim - out[0]
            w = blend_weights(len(out), int(round(self.smooth_s * self.fps)),
                              self.tau_s * self.fps)
            out = out + w[:, None] * gap[None, :]
        if self.limits is not None:
            out = np.clip(out, self.limits[0], self.limits[1])
        if self.max_step is not None:
            out = slew_limit(out, self.max_step, self.last)
        self.next_index = int(idx[-1]) + 1
        if len(out) >= 2:
            self.last_step = out[-1] - out[-2]
        elif self.last is not None:
            self.last_step = out[-1] - self.last
        self.last = out[-1].copy()
        return Trajectory(self.channel_names, t, out, np.full(len(t), label, dtype=int))


def phrase_requests(rng, n: int) -> list:
    """Return (start, duration) of phrases with gaps, overlaps and sub-frame durations."""
    out, t = [], 0.0
    for _ in range(n):
        t = max(0.0, t + float(rng.choice([rng.uniform(-0.3, 0.0), 0.0, rng.uniform(0, 1.0)])))
        d = float(rng.choice([rng.uniform(0.005, 0.04), rng.uniform(0.3, 3.0)]))
        out.append((t, d))
        t += d
    return out


def _same(a, b) -> bool:
    return (a.times.tobytes() == b.times.tobytes() and a.labels.tobytes() == b.labels.tobytes()
            and a.positions.tobytes() == b.positions.tobytes())


@pytest.mark.parametrize('bounds', ['both', 'limits', 'slew', 'none'])
def test_appended_phrases_are_the_numpy_steps_to_the_bit(rng, bounds):
    """Warp, join (whole turns, blend), joint ranges and slew limit as the numpy form."""
    c = 5
    low, high = -rng.uniform(0.5, 3.0, c), rng.uniform(0.5, 3.0, c)
    low[1], high[2] = 0.0, 0.0                           # ranges that end at zero
    kwargs = {'fps': 30.0, 'smooth_s': float(rng.choice([0.0, 0.4])), 'tau_s': 0.12}
    if bounds in ('both', 'limits'):
        kwargs['limits'] = (low, high)
    if bounds in ('both', 'slew'):
        kwargs['max_step'] = rng.uniform(0.01, 0.3, c)
    for trial in range(6):
        names = [f'j{k}' for k in range(c)]
        new, ref = TrajectoryBuilder(names, **kwargs), NumpyBuilder(names, **kwargs)
        for i, (start, dur) in enumerate(phrase_requests(rng, 40)):
            frames = rng.normal(scale=float(rng.choice([0.5, 8.0])),       # whole turns too
                                size=(int(rng.choice([1, 2, rng.integers(3, 80)])), c))
            frames[:, 1:4] = rng.choice([-0.0, 0.0, 1.0], (len(frames), 3))   # signed zeros
            got, want = new.append(frames, start, dur, i % 4), ref.append(frames, start, dur,
                                                                          i % 4)
            assert _same(got, want)
            assert new.next_index == ref.next_index
            assert (new.last is None and ref.last is None) or \
                new.last.tobytes() == ref.last.tobytes()


def test_the_synthesized_pool_phrases_append_as_the_numpy_steps(rng):
    pool = smooth_pool(rng, n_phrases=20, n_channels=6)
    kwargs = dict(fps=30.0, max_step=pool.max_step(), limits=pool.joint_range())
    new = TrajectoryBuilder(pool.channel_names, **kwargs)
    ref = NumpyBuilder(pool.channel_names, **kwargs)
    for i, (start, dur) in enumerate(phrase_requests(rng, 60)):
        frames = pool.phrase(int(rng.integers(0, 20)))
        assert _same(new.append(frames, start, dur, i), ref.append(frames, start, dur, i))


def test_append_refuses_what_it_cannot_warp():
    builder = TrajectoryBuilder(['a', 'b'], 30.0)
    for frames, start, dur in ((np.zeros((0, 2)), 0.0, 1.0), (np.zeros((4, 3)), 0.0, 1.0),
                               (np.zeros((4, 2)), 0.0, 0.0), (np.zeros((4, 2)), np.nan, 1.0),
                               (np.zeros((4, 2)), 0.0, np.inf)):
        with pytest.raises(ParameterError):
            builder.append(frames, start, dur)
