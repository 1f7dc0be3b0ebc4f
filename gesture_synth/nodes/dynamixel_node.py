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

"""dynamixel_arms: a lifecycle node around a servo arm and its safety supervisor.

The arm is the one that :func:`~gesture_synth.robot.arm_factory.make_arm` makes of the
parameters (``driver``: ``dynamixel``; ``protocol``: ``2.0`` or ``1.0``); the node only wires
it to topics and lifecycle transitions.

Transitions: *configure* opens the port and pings/sets up every servo; *activate* switches
the torque on and starts the control loop; *deactivate* moves slowly to the rest pose and
switches the torque off (or holds: ``on_shutdown``); *cleanup* closes the port.

Subscribes ``joint_states`` (``sensor_msgs/JointState``: the commanded positions, URDF joint
names; however fast they come, the goals move at most ``max_velocity * command_period_s`` a
control period; the URDF's joints that no servo drives are named once at *configure*, any
other unknown name once when it first comes, and then ignored) and, while active,
publishes the measured ``dynamixel/joint_states`` every ``command_period_s`` and
``diagnostics`` (``diagnostic_msgs/DiagnosticArray``, one status per joint) every
``diagnostics_period_s``. Everything that decides (limits, rate limits,
watchdog, slow moves) is in :mod:`gesture_synth.robot.safety`.

Parameters: those of ``config/dynamixel.yaml`` (its values are the defaults; a ROS parameter
file of the same form overrides them), plus ``config_file``, ``urdf``, ``rest_pose`` (the
arms' one rest pose, :mod:`gesture_synth.robot.rest_pose`) and ``diagnostics_period_s``.
They are read at *configure*. ``autostart`` (read-only, default false) configures and
activates the node as soon as it spins, as a lifecycle manager would (the launch files set
it: launch_ros's own ``LifecycleNode(autostart=True)`` came with Jazzy's 0.26.7,
ros2/launch_ros#430 and #449, and Humble has none).
"""

import signal
import sys
import warnings

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterType
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from gesture_synth.robot.arm_factory import make_arm
from gesture_synth.robot.arm_status import ERROR, joint_statuses, OK, WARN
from gesture_synth.robot.dynamixel.config import ArmConfig, config_from_params, load_config
from gesture_synth.robot.safety import ArmSupervisor
from gesture_synth.robot.rest_pose import load_rest_pose
from gesture_synth.errors import GestureSynthError
from gesture_synth.resources import share_path
from gesture_synth.nodes.bridge.conversions import to_time_msg
from gesture_synth.nodes.bridge.parameters import describe
from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS, TRAJECTORY_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import (exit_within, flush_and_exit,
                                               init_with_python_signals, release_endpoints,
                                               spin_until_stopped, STOP_REQUESTED)

NODE_NAME = 'dynamixel_arms'
#: The diagnostic level of each joint status level (:mod:`gesture_synth.robot.arm_status`).
LEVELS = {OK: DiagnosticStatus.OK, WARN: DiagnosticStatus.WARN, ERROR: DiagnosticStatus.ERROR}
JOINT_KEYS = ('id', 'model', 'offset', 'direction', 'gear_ratio', 'lower', 'upper',
              'max_velocity')

# name: (description, range or None, read-only at run time)
TOP_LEVEL = {
    'driver': ("Which servo arm: 'dynamixel' (the only one so far).", None),
    'protocol': ('Dynamixel protocol of the bus: 1.0 (AX, MX(1.0)) or 2.0 (X, MX(2.0), '
                 'XL-320); one bus speaks one.', (1.0, 2.0)),
    'port': ('Serial device of the bus, e.g. /dev/ttyUSB0.', None),
    'baud': ('Baud rate of the bus.', (9600, 4500000)),
    'command_period_s': ('Control period: one sync write + sync read [s].', (0.001, 1.0)),
    'watchdog_s': ('No command for this long: move slowly to rest [s].', (0.01, 3600.0)),
    'on_watchdog': ("After the watchdog's slow move to rest: 'relax' (torque off) or "
                    "'hold'.", None),
    'on_shutdown': ("On deactivate/shutdown, after the slow move to rest: 'relax' or "
                    "'hold' (arms that must not drop).", None),
    'rest_velocity': ('Speed of the slow moves to rest [rad/s].', (0.01, 10.0)),
    'rest_tolerance': ('Rest is reached within this [rad].', (0.001, 1.0)),
    'shutdown_timeout_s': ('Longest slow move to rest before relaxing anyway [s].',
                           (0.1, 120.0)),
    'profile_velocity': ('Servo profile velocity [rad/s] (0: the servo limit).', (0.0, 50.0)),
    'profile_acceleration': ('Servo profile acceleration [rad/s^2] (X/MX).', (0.0, 1000.0)),
    'reping_period_s': ('How often a missing servo is pinged again [s].', (0.01, 1e9)),
    'latency_timer_ms': ('USB adapter latency; the reply timeout is 2x this + 2 ms [ms].',
                         (0.0, 1000.0)),
    'bus_watchdog_s': ('Servo-side Bus Watchdog: a servo that hears no packet for this long '
                       'stops and refuses goals until cleared (0: off; X/MX(2.0) only: '
                       'Protocol 1.0 has none, the torque off on exit stands in) [s].',
                       (0.0, 2.54)),
}


class DynamixelArmNode(LoggingBridge, LifecycleNode):
    """Lifecycle node: joint commands in, measured joint states and diagnostics out."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.declare_parameter('config_file', '', describe(
            "YAML whose dynamixel_arms parameters are the defaults, read at start ('' = the "
            "package's config/dynamixel.yaml).", read_only=True))
        self.declare_parameter('urdf', '', describe(
            "URDF whose joint limits are intersected with the YAML's ('' = YAML only).",
            read_only=True))
        self.declare_parameter('rest_pose', '', describe(
            "The arms' rest pose file, shared with player_node ('' = config/rest_pose.yaml).",
            read_only=True))
        self.declare_parameter('diagnostics_period_s', 1.0, describe(
            'Period of the diagnostics [s].', lo=0.05, hi=60.0))
        self.declare_parameter('autostart', False, describe(
            'Configure and activate at start, without a lifecycle manager (the launch files '
            'set it).', read_only=True))
        base = load_config(self.get_parameter('config_file').value
                           or share_path('config/dynamixel.yaml'),
                           rest_pose_file=self.get_parameter('rest_pose').value)
        self._declare_config(base)
        self.arm = None
        self.supervisor = None
        self._pub_state = self._pub_diag = self._sub = self._timer = None
        self._last_diag = 0.0
        self._autostart_timer = None
        if self.get_parameter('autostart').value:
            self._autostart_timer = self.create_timer(0.0, self._autostart)

    def _autostart(self) -> None:
        """Configure, then activate, once the node spins (lifecycle services up).

        A transition that fails leaves the node where the lifecycle puts it (unconfigured,
        or inactive); one line says which and how to go on by hand. A stop asked for while
        configuring (Ctrl-C) leaves the torque off.
        """
        self.destroy_timer(self._autostart_timer)
        self._autostart_timer = None
        ok = TransitionCallbackReturn.SUCCESS
        for name, trigger in (('configure', self.trigger_configure),
                              ('activate', self.trigger_activate)):
            if STOP_REQUESTED.is_set():
                return
            if trigger() != ok:
                self.get_logger().error(
                    f'autostart: {name} failed (above); fix it (port:=, baud:=, the servos) '
                    f'and run `ros2 lifecycle set {self.get_fully_qualified_name()} {name}`')
                return
        self.get_logger().info('autostart: active, following joint_states')

    # -- parameters ------------------------------------------------------------------------
    def _declare_config(self, base: ArmConfig) -> None:
        for name, (text, rng) in TOP_LEVEL.items():
            default = getattr(base, name)
            lo, hi = rng if rng else (None, None)
            self.declare_parameter(name, default, describe(text, lo=lo, hi=hi))
        self.declare_parameter('max_velocity', max(j.max_velocity for j in base.joints),
                               describe('Default joint velocity limit [rad/s].', lo=0.01,
                                        hi=50.0))
        names = self.declare_parameter('joint_names', list(base.names), describe(
            'URDF joint names, one servo each.', read_only=True,
            kind=ParameterType.PARAMETER_STRING_ARRAY)).value
        for name in names:
            try:
                j = base.joint(name)
                defaults = dict(zip(JOINT_KEYS, (j.dxl_id, j.model, j.offset, j.direction,
                                                 j.gear_ratio, j.lower, j.upper,
                                                 j.max_velocity)))
            except GestureSynthError:
                defaults = {'id': -1, 'model': '', 'offset': 0.0, 'direction': 1,
                            'gear_ratio': 1.0, 'lower': -1.0, 'upper': 1.0,
                            'max_velocity': self.get_parameter('max_velocity').value}
            for key in JOINT_KEYS:
                self.declare_parameter(f'joints.{name}.{key}', defaults[key], describe(
                    f'Joint {name}: {key} (see config/dynamixel.yaml).', read_only=True))

    def arm_config(self) -> ArmConfig:
        """Return the :class:`ArmConfig` of the node's current parameters."""
        params = {name: self.get_parameter(name).value for name in TOP_LEVEL}
        params['max_velocity'] = self.get_parameter('max_velocity').value
        names = list(self.get_parameter('joint_names').value)
        params['joint_names'] = names
        for name in names:
            for key in JOINT_KEYS:
                params[f'joints.{name}.{key}'] = self.get_parameter(f'joints.{name}.{key}').value
        return config_from_params(params, load_rest_pose(self.get_parameter('rest_pose').value))

    def _urdf_limits(self):
        path = self.get_parameter('urdf').value
        if not path:
            return None
        from gesture_synth.robot.kinematics import joint_limits
        return {name: (lo, hi) for name, (lo, hi, _) in joint_limits(path).items()}

    # -- transitions -----------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the port, ping and set up every servo."""
        try:
            config = self.arm_config()
            self.arm = make_arm(config)
            urdf = self._urdf_limits()
            undriven = sorted(set(urdf or ()) - set(config.names))
            self.supervisor = ArmSupervisor(self.arm, config, urdf_limits=urdf,
                                            ignored=undriven)
        except (GestureSynthError, OSError) as exc:
            self.get_logger().error(f'configure failed: {exc}')
            if self.arm is not None:
                self.arm.close()
            self.arm = None
            return TransitionCallbackReturn.FAILURE
        missing = sorted(self.arm.missing)
        found = len(self.arm.joints) - len(missing)
        self.get_logger().info(f'{found} servo(s) on {config.port}'
                               + (f'; missing: {missing}' if missing else ''))
        if undriven:
            self.get_logger().info(f'URDF joints that no servo drives (ignored in '
                                   f'joint_states): {undriven}')
        self._pub_state = self.create_lifecycle_publisher(JointState, 'dynamixel/joint_states',
                                                          JOINT_STATE_QOS)
        self._pub_diag = self.create_lifecycle_publisher(DiagnosticArray, 'diagnostics',
                                                         TRAJECTORY_QOS)
        self._sub = self.create_subscription(JointState, 'joint_states', self._on_command,
                                             qos_profile_sensor_data)
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque on and start the control loop."""
        try:
            self.supervisor.start()
        except GestureSynthError as exc:
            self.get_logger().error(f'activate failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._timer = self.create_timer(self.supervisor.config.command_period_s, self._on_timer)
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the loop, move slowly to rest, torque off (or hold)."""
        self._stop_loop()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the port and drop the topics."""
        self._close()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: the slow move to rest if active, then close."""
        self.release()
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Relax and close after an error."""
        if self.arm is not None:
            try:
                self.arm.set_torque(False)
            except GestureSynthError as exc:
                self.get_logger().error(f'torque off failed: {exc}')
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def release(self) -> None:
        """Do what shutdown does, without a transition: slow move to rest, close."""
        self._stop_loop()
        self._close()

    def _stop_loop(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
            try:
                self.supervisor.shutdown()
            except GestureSynthError as exc:
                self.get_logger().error(f'stopping the arm: {exc}')

    def _close(self) -> None:
        if self._sub is not None:
            self.destroy_subscription(self._sub)
            self._sub = None
        for pub in (self._pub_state, self._pub_diag):
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
        self._pub_state = self._pub_diag = None
        if self.arm is not None:
            self.arm.close()
        self.arm = self.supervisor = None

    # -- callbacks -------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        if self._timer is None or self.supervisor is None:
            return
        if len(msg.name) != len(msg.position):
            self.get_logger().warning(f'joint_states with {len(msg.name)} names and '
                                      f'{len(msg.position)} positions: ignored', once=True)
            return
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            try:
                self.supervisor.command(dict(zip(msg.name, msg.position)))
            except (GestureSynthError, OSError) as exc:   # resuming from relaxed failed
                self.get_logger().error(f'command failed: {exc}', throttle_duration_sec=2.0)
        for w in caught:
            self.get_logger().warning(str(w.message), throttle_duration_sec=2.0)

    def _on_timer(self) -> None:
        try:
            state = self.supervisor.step()
        except (GestureSynthError, OSError) as exc:
            self.get_logger().error(f'control step failed: {exc}', throttle_duration_sec=2.0)
            return
        stamp = self.get_clock().now().nanoseconds * 1e-9
        msg = JointState()
        msg.header.stamp = to_time_msg(stamp)
        msg.name = list(state.position)
        msg.position = [float(v) for v in state.position.values()]
        msg.velocity = [float(state.velocity.get(n, 0.0)) for n in msg.name]
        self._pub_state.publish(msg)
        if stamp - self._last_diag >= self.get_parameter('diagnostics_period_s').value:
            self._last_diag = stamp
            self._pub_diag.publish(self.diagnostics(state, stamp))

    def diagnostics(self, state, stamp: float) -> DiagnosticArray:
        """Return one DiagnosticStatus per joint: OK, WARN (hardware error) or ERROR (gone).

        What each joint's is: :func:`~gesture_synth.robot.arm_status.joint_statuses`.
        """
        out = DiagnosticArray()
        out.header.stamp = to_time_msg(stamp)
        for j in joint_statuses(self.supervisor.config.joints, state, self.supervisor.faults,
                                self.supervisor.mode):
            st = DiagnosticStatus(name=f'{NODE_NAME}: {j.name}', hardware_id=j.hardware_id,
                                  level=LEVELS[j.level], message=j.message)
            st.values = [KeyValue(key=k, value=str(v)) for k, v in j.values.items()]
            out.status.append(st)
        return out


#: Time the torque off and the closing of the bus get after the longest slow move to rest [s].
SAFE_STOP_MARGIN_S = 5.0


def main(args=None) -> None:
    """Run the node; it starts unconfigured (lifecycle transitions) unless ``autostart``.

    Ctrl-C or SIGTERM: the slow move to rest and the torque off of an active arm run to
    their end (bounded by ``shutdown_timeout_s``; further signals are ignored meanwhile, and
    SIGKILL leaves the servos' bus watchdog to stop them, or, on Protocol 1.0, which has
    none, the servos holding their last goal), then the process exits at once.
    The node handle is not destroyed (see :func:`release_endpoints`: in CI an unconfigured
    dynamixel_node hung in ``destroy_node`` after SIGINT, 1 stop of 140).
    """
    init_with_python_signals(args, deadline=False)       # the safe stop runs to its end
    node = DynamixelArmNode()
    if not node.get_parameter('autostart').value:
        node.get_logger().info('dynamixel_arms: unconfigured; drive it with lifecycle '
                               'transitions (configure, activate), or start it with '
                               '-p autostart:=true')
    try:
        spin_until_stopped(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)       # nothing interrupts the safe stop
        # the safe stop is bounded by shutdown_timeout_s; a hang after it (closing, releasing
        # the endpoints: an unconfigured node hung so in CI, 1 stop in hundreds) cannot hold
        # the process past that bound and SAFE_STOP_MARGIN_S
        exit_within(node.get_parameter('shutdown_timeout_s').value + SAFE_STOP_MARGIN_S)
        node.release()
        release_endpoints(node)     # not destroy_node: its rcl fini hung 1 stop in hundreds
    flush_and_exit(0)


if __name__ == '__main__':
    main(sys.argv)
