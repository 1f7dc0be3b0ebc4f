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

"""player_node with the real rclpy: steady joint_states, limits, rest, bad input survives."""

import pathlib

import numpy as np
import pytest

from gesture_synth.robot.kinematics import joint_limits
from rosutil import ros_context, Spinner  # skips this module without rclpy

from rclpy.parameter import Parameter  # noqa: E402, I100
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

pytestmark = pytest.mark.ros
URDF = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'avatar.urdf'


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _graph(ctx, **params):
    import rclpy
    from gesture_synth.nodes.player_node import PlayerNode
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, TRAJECTORY_QOS
    overrides = [Parameter('urdf', value=str(URDF))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    player = PlayerNode(context=ctx, parameter_overrides=overrides)
    probe = rclpy.create_node('test_probe', context=ctx)
    states = []
    probe.create_subscription(JointState, 'joint_states', states.append, JOINT_STATE_QOS)
    pub = probe.create_publisher(JointTrajectory, 'gesture_trajectory', TRAJECTORY_QOS)
    return player, probe, states, pub


def _record_warnings(node) -> list:
    """Return the list that the node's warnings are added to (they are still logged)."""
    logger, logged = node.get_logger(), []

    class Recorder:
        def warning(self, text, **kwargs):
            logged.append(text)
            return logger.warning(text, **kwargs)

        def __getattr__(self, name):
            return getattr(logger, name)
    recorder = Recorder()
    node.get_logger = lambda: recorder
    return logged


def _trajectory(names, positions, start_s, dt=0.02):
    from gesture_synth.nodes.bridge.conversions import to_duration_msg, to_time_msg
    msg = JointTrajectory()
    msg.header.stamp = to_time_msg(start_s)
    msg.joint_names = list(names)
    for k, row in enumerate(positions):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in row],
                                               time_from_start=to_duration_msg(k * dt)))
    return msg


def test_steady_rate_rest_pose_and_limits():
    with ros_context() as ctx:
        player, probe, states, pub = _graph(ctx, publish_rate_hz=100.0, blend_s=0.1)
        limits = joint_limits(URDF)
        names = list(limits)
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: len(states) >= 20 and pub.get_subscription_count())
            idle = list(states)
            # a trajectory far outside the limits, starting now, 30 s long: the velocity limit
            # brings the arm to the joint limits while it still plays, however loaded the host
            now = player.get_clock().now().nanoseconds * 1e-9
            pub.publish(_trajectory(names, np.full((1501, len(names)), 9.0), now + 0.05))
            n0 = len(states)
            hi = np.array([limits[n][1] for n in names])
            assert spin.wait_for(lambda: np.allclose(states[-1].position, hi), 20.0)
            moving = list(states)[n0:]
            moves = player._schedule.phase_moves
    assert all(list(m.name) == names for m in idle)
    from gesture_synth.robot.rest_pose import load_rest_pose, rest_vector
    rest = rest_vector(names, load_rest_pose())                    # the arms' one rest pose
    for m in idle:
        np.testing.assert_allclose(m.position, rest, atol=0)       # rest pose when idle
    lo = np.array([limits[n][0] for n in names])
    hi = np.array([limits[n][1] for n in names])
    pos = np.array([m.position for m in moving])
    assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12)
    assert np.any(np.isclose(pos, hi).all(axis=1))                 # it did play, clamped
    stamps = np.array([_stamp(m) for m in idle + moving])
    ticks = np.diff(stamps) / 0.01                                 # on the schedule t0 + k/rate
    bad = ticks[~np.isclose(ticks, np.round(ticks), atol=1e-3)]    # but where it took the
    assert np.all(ticks >= 0.5 - 1e-6) and len(bad) <= moves, (bad, len(ticks))  # timer's phase


def _steps_within_velocity(states, names, limits, period):
    pos = np.array([m.position for m in states])
    ns = np.array([m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in states])
    assert np.all(np.diff(ns) > 0)                                 # strictly increasing
    vmax = np.array([limits[n][2] for n in names])
    # vmax x the stamp gap: ticks the probe missed each allowed one step (the one-tick cap
    # of a late tick is test_playback's, on a simulated clock)
    dt = np.maximum(np.diff(ns) * 1e-9, 0.0)[:, None]              # (exact: integer ns)
    return np.abs(np.diff(pos, axis=0)) <= vmax * (dt + 2e-9) + 1e-12


def test_joint_states_stay_within_the_velocity_limit():
    """Jumps, replaced, late and unblended trajectories: no step faster than the URDF."""
    with ros_context() as ctx:
        player, probe, states, pub = _graph(ctx, publish_rate_hz=50.0, blend_s=0.0)
        limits = joint_limits(URDF)
        names = list(limits)
        hi = np.array([limits[n][1] for n in names])
        lo = np.array([limits[n][0] for n in names])
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: len(states) >= 3 and pub.get_subscription_count())

            def now():
                return player.get_clock().now().nanoseconds * 1e-9
            n0 = len(states)
            pub.publish(_trajectory(names, np.tile(hi, (100, 1)), now() + 0.02))   # a jump
            spin.wait_for(lambda: len(states) >= n0 + 15)
            pub.publish(_trajectory(names, np.tile(lo, (100, 1)), now()))          # replaced
            spin.wait_for(lambda: len(states) >= n0 + 30)
            pub.publish(_trajectory(names, np.tile(hi, (300, 1)), now() - 1.0))    # late
            assert spin.wait_for(lambda: np.allclose(states[-1].position, hi), 20.0)
            got = list(states)[n0 - 1:]
    ok = _steps_within_velocity(got, names, limits, 0.02)
    assert ok.all(), f'{(~ok).sum()} joint steps over the velocity limit'
    pos = np.array([m.position for m in got])
    assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12)


class _Capture:
    def __init__(self):
        self.msgs = []

    def publish(self, msg):
        self.msgs.append(msg)


def test_an_early_timer_never_repeats_a_stamp_nor_skips_a_tick():
    with ros_context() as ctx:
        player, probe, _, _ = _graph(ctx, publish_rate_hz=50.0)
        try:
            player._pub, clock = _Capture(), [1000.0]
            player._now_s = lambda: clock[0]
            for now in (1000.0, 1000.0199, 1000.0401, 1000.0599, 1000.0600, 1000.08,
                        1000.1305, 1000.14):      # early, late, twice in a tick, a stall
                clock[0] = now
                player._tick()
            stamps = [_stamp(m) for m in player._pub.msgs]
        finally:
            player.destroy_node()
            probe.destroy_node()
    assert stamps == pytest.approx([1000.0, 1000.02, 1000.04, 1000.06, 1000.08, 1000.12,
                                    1000.14], abs=1e-6)


def test_bad_trajectories_do_not_kill_it():
    with ros_context() as ctx:
        player, probe, states, pub = _graph(ctx, publish_rate_hz=50.0)
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: len(states) >= 3 and pub.get_subscription_count())
            pub.publish(_trajectory(['no_such_joint'], [[1.0]], 0.0))
            bad = _trajectory(['left_elbow', 'right_elbow'], [[1.0, 1.0]], 0.0)
            bad.points[0].positions = [1.0]                          # too few positions
            pub.publish(bad)
            n0 = len(states)
            assert spin.wait_for(lambda: len(states) >= n0 + 10)
    assert len(player.player) == 0


def test_unstamped_trajectory_plays_at_once():
    with ros_context() as ctx:
        player, probe, states, pub = _graph(ctx, publish_rate_hz=50.0, blend_s=0.0)
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: len(states) >= 3 and pub.get_subscription_count())
            pub.publish(_trajectory(['left_elbow'], np.full((200, 1), 1.0), 0.0))
            i = player.player.joint_names.index('left_elbow')
            assert spin.wait_for(lambda: states and states[-1].position[i] == 1.0)


def test_delay_s_plays_a_trajectory_that_long_after_its_stamp():
    """The first moving tick comes at the stamp + delay_s, compared as stamps (one tick)."""
    with ros_context() as ctx:
        player, probe, states, pub = _graph(ctx, publish_rate_hz=50.0, blend_s=0.0,
                                            delay_s=0.5)
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: len(states) >= 3 and pub.get_subscription_count())
            start = _stamp(states[-1]) + 0.3
            pub.publish(_trajectory(['left_elbow'], np.full((50, 1), 1.0), start))
            i = player.player.joint_names.index('left_elbow')
            assert spin.wait_for(lambda: states and states[-1].position[i] == 1.0, 10.0)
    rest = states[0].position[i]                               # the one rest pose's angle
    moved = [_stamp(m) for m in states if m.position[i] != rest]
    assert start + 0.5 - 0.02 <= moved[0] <= start + 0.5 + 0.02
    assert player.get_parameter('delay_s').value == 0.5


def test_bad_parameters_are_refused_with_a_reason():
    with ros_context() as ctx:
        player, probe, _, _ = _graph(ctx)
        try:
            for name, value in (('publish_rate_hz', 0.0), ('publish_rate_hz', 5000.0),
                                ('blend_s', -1.0)):
                result, = player.set_parameters([Parameter(name, value=value)])
                assert not result.successful, name
                assert result.reason, name
            result, = player.set_parameters([Parameter('publish_rate_hz', value=20.0)])
            assert result.successful
            assert player.get_parameter('publish_rate_hz').value == 20.0
        finally:
            player.destroy_node()
            probe.destroy_node()


@pytest.mark.parametrize('node', ['player_node', 'dynamixel_node'])
def test_the_first_trajectory_imports_nothing(node):
    """A node that plays trajectories has loaded all it needs before the first one comes.

    An import on the first message held player_node's ticks (its joint_states) for 2.5-3 s
    on a loaded host: the arms froze at the first gesture. Checked in a fresh interpreter:
    reading a trajectory message after importing the node adds no module.
    """
    import subprocess
    import sys
    code = (f'import sys, numpy as np\n'
            f'import gesture_synth.nodes.{node}\n'
            'from gesture_synth.motion.trajectory import Trajectory\n'
            'from gesture_synth.nodes.bridge.conversions import (msg_to_trajectory,\n'
            '    trajectory_to_msg)\n'
            "msg = trajectory_to_msg(Trajectory(['a'], np.arange(3) / 30, np.zeros((3, 1))),"
            ' 1.0)\n'
            'before = set(sys.modules)\n'
            'msg_to_trajectory(msg)\n'
            'print(sorted(set(sys.modules) - before))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, cwd=pathlib.Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]', out.stdout


def test_a_trajectory_on_another_clock_plays_and_one_too_late_is_counted():
    """A monotonic-clock stamp (1.8e9 s in the past) is re-stamped on arrival and plays.

    Before, every such trajectory was dropped without a word and the arms stayed at rest.
    A trajectory on ROS time that ended before it arrived is dropped, but counted,
    reported on diagnostics and warned about in the log.
    """
    import time
    from diagnostic_msgs.msg import DiagnosticArray
    with ros_context() as ctx:
        player, probe, states, pub = _graph(ctx, publish_rate_hz=50.0, blend_s=0.0)
        logged = _record_warnings(player)
        diagnostics = []
        probe.create_subscription(DiagnosticArray, 'diagnostics', diagnostics.append, 10)
        i = player.player.joint_names.index('left_elbow')
        with Spinner(ctx, player, probe) as spin:
            assert spin.wait_for(lambda: len(states) >= 3 and pub.get_subscription_count())
            pub.publish(_trajectory(['left_elbow'], np.full((200, 1), 1.0), time.monotonic()))
            assert spin.wait_for(lambda: states[-1].position[i] == 1.0, 20.0)
            now = player.get_clock().now().nanoseconds * 1e-9
            pub.publish(_trajectory(['left_elbow'], np.full((10, 1), 0.5), now - 30.0))
            assert spin.wait_for(lambda: player.stats['expired'] == 1)
            assert spin.wait_for(lambda: any(
                kv.key == 'expired' and kv.value == '1'
                for d in diagnostics for st in d.status for kv in st.values), timeout_s=10.0)
    assert player.arrival.restamper.restamped == 1 and player.stats['trajectories'] == 2
    dropped = [w for w in logged if 'dropped' in w]
    assert len(dropped) == 1 and dropped[0].startswith(
        'gesture_trajectory: 1 trajectory dropped (ended up to 29.'), dropped
