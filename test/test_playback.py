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

"""The ROS-free trajectory queue of the player node: timing, blending, clamping, errors."""

import numpy as np
from numpy.testing import assert_allclose
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.robot.playback import TrajectoryPlayer, smoothstep
from gesture_synth.motion.trajectory import Trajectory

NAMES = ['a', 'b']
REST = [0.1, -0.2]


def _player(blend_s=0.5):
    return TrajectoryPlayer(NAMES, REST, [-1.0, -1.0], [1.0, 1.0], blend_s=blend_s)


def _ramp(n=11, joints=NAMES):
    t = np.linspace(0.0, 1.0, n)
    return Trajectory(list(joints), t, np.stack([0.5 * t] * len(joints), axis=1))


def test_rest_when_idle():
    p = _player()
    assert p.idle(0.0)
    assert_allclose(p.sample(123.0), REST, atol=0)


def test_inside_a_trajectory_it_plays_the_interpolation(rng):
    p = _player()
    p.enqueue(_ramp(), start_s=10.0)
    for t in rng.uniform(10.0, 11.0, size=20):
        assert_allclose(p.sample(t), [0.5 * (t - 10.0)] * 2, atol=1e-12)
    assert not p.idle(10.5)


def test_blends_in_and_out_of_rest_continuously():
    p = _player(blend_s=0.5)
    p.enqueue(_ramp(), start_s=10.0)
    first, last = np.array([0.0, 0.0]), np.array([0.5, 0.5])
    assert_allclose(p.sample(9.5), REST, atol=1e-12)           # blend starts
    assert_allclose(p.sample(9.75), REST + 0.5 * (first - REST), atol=1e-12)
    assert_allclose(p.sample(11.25), REST + 0.5 * (last - REST), atol=1e-12)
    assert_allclose(p.sample(11.5), REST, atol=1e-12)          # back at rest
    t = np.arange(9.0, 12.0, 0.001)
    poses = np.array([p.sample(x) for x in t])
    assert np.max(np.abs(np.diff(poses, axis=0))) < 0.005     # no jump anywhere


def test_clamped_to_the_limits():
    p = _player()
    p.enqueue(Trajectory(NAMES, [0.0, 1.0], [[5.0, -5.0], [5.0, -5.0]]), start_s=0.0)
    assert_allclose(p.sample(0.5), [1.0, -1.0], atol=0)


def test_a_later_trajectory_replaces_the_rest_of_an_earlier_one():
    p = _player(blend_s=0.0)
    p.enqueue(_ramp(), start_s=0.0)
    p.enqueue(Trajectory(NAMES, [0.0, 1.0], [[-0.3, -0.3], [-0.3, -0.3]]), start_s=0.5)
    assert_allclose(p.sample(0.2), [0.1, 0.1], atol=1e-12)
    assert_allclose(p.sample(0.7), [-0.3, -0.3], atol=1e-12)
    p.prune(10.0)
    assert len(p) == 0


def test_joints_not_named_hold_rest():
    p = _player(blend_s=0.0)
    p.enqueue(_ramp(joints=['b']), start_s=0.0)
    assert_allclose(p.sample(1.0), [0.1, 0.5], atol=1e-12)


def test_bad_input_is_refused():
    p = _player()
    with pytest.raises(ParameterError, match=r"\['zz'\]"):
        p.enqueue(_ramp(joints=['a', 'zz']), start_s=0.0)
    with pytest.raises(ParameterError, match='NaN'):
        p.enqueue(Trajectory(NAMES, [0.0], [[np.nan, 0.0]]), start_s=0.0)
    with pytest.raises(ParameterError, match='blend_s'):
        p.blend_s = -1.0
    assert len(p) == 0


def test_smoothstep():
    assert_allclose(smoothstep(np.array([-1.0, 0.0, 0.5, 1.0, 2.0])), [0, 0, 0.5, 1, 1],
                    atol=0)


# -- step(): what a joint-state stream publishes ---------------------------------------------
def _run(p, times, max_dt=0.02):
    return np.array([p.step(t, max_dt) for t in times])


def test_step_limits_jumps_blends_replacements_and_late_trajectories(rng):
    vmax = np.array([2.0, 4.0])
    p = TrajectoryPlayer(NAMES, REST, [-1.0, -1.0], [1.0, 1.0], blend_s=0.05, velocity=vmax)
    p.enqueue(Trajectory(NAMES, np.array([0.0, 1.0]), np.array([[1.0, -1.0]] * 2)), 0.1)
    p.enqueue(Trajectory(NAMES, np.array([0.0, 1.0]), np.array([[-1.0, 1.0]] * 2)), 0.5)
    p.enqueue(Trajectory(NAMES, np.array([0.0, 5.0]), np.array([[0.9, 0.9]] * 2)), 0.2)
    times = np.cumsum(rng.choice([0.02, 0.02, 0.005, 0.06], size=300))   # jitter, a stall
    poses = _run(p, times)
    dt = np.minimum(np.diff(times), 0.02)[:, None]
    assert np.all(np.abs(np.diff(poses, axis=0)) <= vmax * dt + 1e-12)
    assert np.all(poses >= -1.0) and np.all(poses <= 1.0)
    late = np.nonzero((times > 3.0) & (times < 5.1))[0]
    assert_allclose(poses[late], 0.9, atol=1e-12)             # and it gets there
    assert_allclose(poses[-1], REST, atol=1e-12)              # then rests


def test_step_starts_from_the_sample_and_follows_a_slow_trajectory_exactly():
    p = TrajectoryPlayer(NAMES, REST, [-1.0, -1.0], [1.0, 1.0], blend_s=0.0,
                         velocity=[10.0, 10.0])
    p.enqueue(_ramp(), 0.0)
    times = np.linspace(0.0, 1.0, 51)
    assert_allclose(_run(p, times), [p.sample(t) for t in times])


def test_step_without_limits_is_the_sample_and_bad_limits_are_refused():
    p = _player()
    p.enqueue(_ramp(), 0.0)
    assert_allclose(p.step(0.5), p.sample(0.5))
    for bad in ([0.0, 1.0], [float('nan'), 1.0], [-1.0, 1.0]):
        with pytest.raises(ParameterError, match='velocity limits'):
            TrajectoryPlayer(NAMES, REST, [-1.0, -1.0], [1.0, 1.0], velocity=bad)


def test_sampling_a_long_trajectory_interpolates_rows():
    p = _player(blend_s=0.0)
    t = np.arange(20000) * 0.025
    pos = np.stack([np.sin(t), np.cos(t)], axis=1) * 0.5
    p.enqueue(Trajectory(NAMES, t, pos), 10.0)
    for s in (10.0, 10.0125, 123.4567, 10.0 + t[-1]):
        want = [np.interp(s - 10.0, t, pos[:, j]) for j in range(2)]
        assert_allclose(p.sample(s), want, atol=1e-12)


def _limited(velocity=1.0, blend_s=0.4):
    return TrajectoryPlayer(['a'], [0.0], [-3.0], [3.0], blend_s=blend_s, velocity=[velocity])


def _play(player, t0, t1, dt=0.02):
    ts = np.arange(t0, t1, dt)
    return ts, np.array([player.step(t, dt)[0] for t in ts])


def test_a_late_start_is_joined_from_where_the_arm_is_under_the_limit():
    from gesture_synth.robot.blend_defaults import BLEND_SPEED_SHARE
    player = _limited(velocity=2.0)
    _play(player, 0.0, 1.0)                                  # at rest
    hold = Trajectory(['a'], np.array([0.0, 3.0]), np.array([[1.5], [1.5]]))
    player.enqueue(hold, start_s=0.7, now_s=1.0)              # 0.3 s late, 1.5 rad away
    ts, q = _play(player, 1.0, 3.7)                         # (before the blend to rest)
    steps = np.abs(np.diff(q)) / 0.02
    assert steps.max() <= BLEND_SPEED_SHARE * 2.0 + 1e-9      # never clipped by the limiter
    assert q[0] < 0.1 and abs(q[ts.searchsorted(3.5)] - 1.5) < 1e-9   # then on the trajectory


def test_a_continuation_needs_no_join():
    player = _limited(velocity=10.0)
    first = Trajectory(['a'], np.array([0.0, 0.5]), np.array([[0.0], [0.5]]))
    player.enqueue(first, start_s=1.0, now_s=0.0)
    _play(player, 0.0, 1.3)
    nxt = Trajectory(['a'], np.array([0.0, 0.5]), np.array([[0.5], [1.0]]))
    player.enqueue(nxt, start_s=1.5, now_s=1.3)               # starts where the queue ends
    assert player._join is None
    ts, q = _play(player, 1.3, 2.0)
    assert_allclose(q[ts.searchsorted(1.7)], 0.5 + (1.7 - 1.5), atol=1e-9)


def test_a_late_chunk_of_a_playing_stream_is_chased_at_full_speed():
    """A join per late chunk (at under the limit) made the arm lag further at every chunk."""
    player = _limited(velocity=2.0)
    first = Trajectory(['a'], np.array([0.0, 1.0]), np.array([[0.0], [0.0]]))
    player.enqueue(first, start_s=0.0, now_s=0.0)
    _play(player, 0.0, 0.5)
    jump = Trajectory(['a'], np.array([0.0, 1.0]), np.array([[1.0], [1.0]]))
    player.enqueue(jump, start_s=0.4, now_s=0.5)              # late, while the stream plays
    assert player._join is None
    ts, q = _play(player, 0.5, 1.2)
    assert_allclose(np.abs(np.diff(q)).max(), 2.0 * 0.02, rtol=1e-9)   # at the limit itself
