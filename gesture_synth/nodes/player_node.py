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

"""player_node: planned gesture trajectories in, a steady joint-state stream out.

Subscribes ``gesture_trajectory`` (``trajectory_msgs/JointTrajectory`` with URDF joint names;
header stamp = wall time of its first point, at most ``MAX_AHEAD_S`` ahead; the message is
checked by :func:`~gesture_synth.nodes.bridge.conversions.msg_to_trajectory` before it is
queued; a stamp on another clock, further than ``FOREIGN_CLOCK_S`` in the past, is warned
about once and re-stamped on arrival, and ``stamp_source:=arrival`` always re-stamps; when
it plays is :class:`gesture_synth.synthesis.arrival.TrajectoryArrival`'s decision)
and publishes ``sensor_msgs/JointState`` on ``joint_states`` at ``publish_rate_hz``: the
queued motion sampled at the wall clock, the rest pose when idle (the arms' one rest pose,
``rest_pose``, which dynamixel_arms shares: :mod:`gesture_synth.robot.rest_pose`), blended
over ``blend_s`` clamped to the URDF limits, and every published step within the URDF
velocity limit times one tick (:class:`gesture_synth.robot.playback.TrajectoryPlayer` does
all of that). Stamps follow the schedule t0 + k / rate, in the timer's own phase (not the
first callback's; :class:`~gesture_synth.robot.tick_schedule.TickSchedule`), so each pose
goes out at its stamp, and strictly increase. ``delay_s``
plays every trajectory that much after its stamp: set it to audio_player's
``playout_delay_s``, so that the arms move with the sound as it is heard. A trajectory that
arrives after its start plays from now on and is counted as late; one that ended before it
arrived is dropped; both are counted on ``diagnostics`` and told in the log by a one-line
warning at most once per ``warn_period_s`` that counts all since the last (nothing is
dropped silently; the throttle is :class:`TrajectoryArrival`'s).
"""

import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from gesture_synth.errors import GestureSynthError
from gesture_synth.robot.kinematics import load_urdf
from gesture_synth.robot.blend_defaults import BLEND_RANGE_S, BLEND_S
from gesture_synth.robot.playback import TrajectoryPlayer
from gesture_synth.robot.tick_schedule import LOCK_WINDOW_S, TickSchedule
from gesture_synth.robot.rest_pose import load_rest_pose, rest_vector
from gesture_synth.robot.retarget import AVATAR_URDF
from gesture_synth.resources import share_path
from gesture_synth.synthesis.arrival import TrajectoryArrival
from gesture_synth.nodes.bridge.callbacks import throttled_warn
from gesture_synth.nodes.bridge.conversions import joint_state_msg, msg_to_trajectory
from gesture_synth.nodes.bridge.diagnostics import Diagnostics
from gesture_synth.nodes.bridge.parameters import describe
from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, TRAJECTORY_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run

RATE_RANGE = (1.0, 1000.0)
#: Range of delay_s [s].
DELAY_RANGE = (0.0, 10.0)


class PlayerNode(LoggingBridge, Node):
    """Sample queued JointTrajectory messages at a steady rate onto joint_states."""

    def __init__(self, **kwargs):
        super().__init__('player_node', **kwargs)
        self.declare_parameter('urdf', '', describe(
            "URDF whose moving joints are published and whose limits clamp them ('' = the "
            'shipped avatar; read-only).', read_only=True))
        self.declare_parameter('publish_rate_hz', 50.0, describe(
            'Rate of joint_states [Hz].', lo=RATE_RANGE[0], hi=RATE_RANGE[1]))
        self.declare_parameter('blend_s', BLEND_S, describe(
            'Time to blend between rest and a trajectory [s].', lo=BLEND_RANGE_S[0],
            hi=BLEND_RANGE_S[1]))
        self.declare_parameter('rest_pose', '', describe(
            "The arms' rest pose file, shared with dynamixel_arms and speech_gestures ('' = "
            'config/rest_pose.yaml); read-only.', read_only=True))
        self.declare_parameter('frame_id', '', describe('header.frame_id of joint_states.'))
        self.declare_parameter('delay_s', 0.0, describe(
            "A trajectory plays this long after its stamp [s]: audio_player's playout_delay_s, "
            'so that the motion stays with the sound as heard; read-only.', lo=DELAY_RANGE[0],
            hi=DELAY_RANGE[1], read_only=True))
        self._delay_s = float(self.get_parameter('delay_s').value)
        self._warn = throttled_warn(self)            # declares warn_period_s
        self.declare_parameter('stamp_source', 'header', describe(
            "Trajectory stamps: 'header' (a stamp far from ROS time is warned about once, "
            "then re-stamped on arrival) or 'arrival' (always re-stamped); read-only.",
            read_only=True))
        self.arrival = TrajectoryArrival(self._delay_s, self.get_parameter('stamp_source').value,
                                         'gesture_trajectory header.stamp',
                                         self.get_parameter('warn_period_s').value)
        self.stats = self.arrival.stats
        urdf = self.get_parameter('urdf').value or share_path(AVATAR_URDF)
        model = load_urdf(urdf)
        moving = model.moving_joints
        names = [j.name for j in moving]
        rest = rest_vector(names, load_rest_pose(self.get_parameter('rest_pose').value),
                           [(j.lower, j.upper) for j in moving])
        self.player = TrajectoryPlayer(names, rest, [j.lower for j in moving],
                                       [j.upper for j in moving],
                                       blend_s=self.get_parameter('blend_s').value,
                                       velocity=[j.velocity for j in moving])
        self._pub = self.create_publisher(JointState, 'joint_states', JOINT_STATE_QOS)
        self._diagnostics = Diagnostics(self, 'playback')
        self.create_subscription(JointTrajectory, 'gesture_trajectory', self._on_trajectory,
                                 TRAJECTORY_QOS)
        self._timer = None
        self._start_timer(self.get_parameter('publish_rate_hz').value)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(f'publishing {len(names)} joints of {urdf} at '
                               f'{self.get_parameter("publish_rate_hz").value:g} Hz, '
                               f'{self._delay_s:g} s after their stamps')

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _start_timer(self, rate_hz: float) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._schedule.set_rate(rate_hz)
        else:
            self._schedule = TickSchedule(rate_hz, lock_window_s=LOCK_WINDOW_S)
        self._timer = self.create_timer(self._schedule.period, self._tick)

    def _tick(self) -> None:
        """Publish the pose at the schedule's stamp (:class:`TickSchedule`), if one is due.

        Every step is velocity-limited (:meth:`TrajectoryPlayer.step`).
        """
        try:
            t = self._schedule.tick(self._now_s())
            if t is None:
                return
            self.player.prune(t)
            pose = self.player.step(t, self._schedule.period)
            self._pub.publish(joint_state_msg(self.player.joint_names, pose, t,
                                              self.get_parameter('frame_id').value))
            self._report(t)
        except Exception as exc:  # no exception type may stop the stream
            self._warn(f'joint_states tick failed: {type(exc).__name__}: {exc}')

    def _report(self, now_s: float) -> None:
        """Log the late warning held back, if due; the counts on diagnostics (WARN if late)."""
        self._log_late(self.arrival.pending_warning(now_s))
        if self._diagnostics.due():
            warn, message = self.arrival.report()
            self._diagnostics.report(warn, message, dict(
                self.stats, restamped=self.arrival.restamper.restamped,
                **self._schedule.report()))

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        try:
            traj, stamp = msg_to_trajectory(msg)
            now = self._now_s()
            duration = float(traj.times[-1] - traj.times[0]) if len(traj) else 0.0
            arrival = self.arrival.arrive(stamp, duration, now)
            if arrival.warning:
                self.get_logger().warning(arrival.warning)
            self._log_late(arrival.late_warning)
            if arrival.play:
                self.player.enqueue(traj, arrival.start_s, now_s=now)
        except GestureSynthError as exc:
            self.stats['bad'] += 1
            self._warn(f'ignored a gesture_trajectory: {exc}')
        except Exception as exc:  # no exception type may kill a callback
            self.stats['bad'] += 1
            self._warn(f'ignored a gesture_trajectory: unexpected {type(exc).__name__}: {exc}')

    def _log_late(self, warning: str) -> None:
        if warning:
            self.get_logger().warning(f'gesture_trajectory: {warning}')

    def _on_parameters(self, params) -> SetParametersResult:
        """Apply a new rate or blend (rclpy has checked them against their descriptors)."""
        for p in params:
            if p.name == 'publish_rate_hz':
                self._start_timer(float(p.value))
            elif p.name == 'blend_s':
                self.player.blend_s = float(p.value)
            elif p.name == 'warn_period_s':
                self.arrival.warn_period_s = float(p.value)
        return SetParametersResult(successful=True)


def main(args=None) -> int:
    """Run the player_node node until shut down."""
    return run(PlayerNode, 'player_node', args)


if __name__ == '__main__':
    sys.exit(main())
