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

"""dynamixel_arms with the real rclpy over the emulator: the lifecycle, step by step."""

import os
import pathlib
import signal
import time

import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from gesture_synth.errors import ParameterError
from gesture_synth.robot.dynamixel.config import load_config
from gesture_synth.robot.dynamixel.driver import rad_to_tick
from gesture_synth.robot.dynamixel.emulator import Emulator, servos_from_config
from rosutil import ros_context, Spinner

pytestmark = pytest.mark.ros
REPO = pathlib.Path(__file__).resolve().parents[1]
YAML = REPO / 'config' / 'dynamixel.yaml'
YAML_AX = REPO / 'config' / 'dynamixel_ax12.yaml'
URDF = REPO / 'urdf' / 'avatar.urdf'
#: Liveness bound of a wait [s]: a hang, not a timing window (a loaded host is slow).
LIVENESS_S = 60.0


def _torques(emu, config):
    return [emu.torque(j.dxl_id) for j in config.joints]


def _node(ctx, device, **more):
    from gesture_synth.nodes.dynamixel_node import DynamixelArmNode
    overrides = [Parameter('port', value=device), Parameter('latency_timer_ms', value=100.0),
                 Parameter('rest_velocity', value=4.0), Parameter('watchdog_s', value=30.0),
                 Parameter('diagnostics_period_s', value=0.1),
                 Parameter('urdf', value=str(URDF))]
    overrides += [Parameter(k, value=v) for k, v in more.items()]
    return DynamixelArmNode(context=ctx, parameter_overrides=overrides)


def _lifecycle_state(spin, client) -> str:
    """Ask the node's lifecycle get_state service (as ``ros2 lifecycle get`` does)."""
    from lifecycle_msgs.srv import GetState
    assert client.wait_for_service(timeout_sec=LIVENESS_S)
    future = client.call_async(GetState.Request())
    assert spin.wait_for(future.done, LIVENESS_S)
    return future.result().current_state.label


@pytest.mark.parametrize('yaml_file', [YAML, YAML_AX], ids=['protocol2', 'protocol1'])
def test_lifecycle_configure_activate_command_deactivate_cleanup(yaml_file):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.lifecycle import TransitionCallbackReturn as R
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS
    config = load_config(yaml_file)
    with Emulator(servos_from_config(config), time_scale=20.0) as emu, ros_context() as ctx:
        node = _node(ctx, emu.device, config_file=str(yaml_file))
        probe = rclpy.create_node('dxl_probe', context=ctx)
        measured, diags = [], []
        probe.create_subscription(JointState, 'dynamixel/joint_states', measured.append,
                                  JOINT_STATE_QOS)
        probe.create_subscription(DiagnosticArray, 'diagnostics', diags.append, 10)
        cmd_pub = probe.create_publisher(JointState, 'joint_states', JOINT_STATE_QOS)
        with Spinner(ctx, node, probe) as spin:
            assert node.trigger_configure() == R.SUCCESS
            assert node.arm is not None and node.arm.missing == set()
            assert node.arm.protocol == config.protocol     # the factory made the right arm
            assert not any(_torques(emu, config))          # configured: still relaxed
            assert node.trigger_activate() == R.SUCCESS
            assert all(_torques(emu, config))              # active: torque on
            assert spin.wait_for(lambda: cmd_pub.get_subscription_count() > 0)
            goal = {'left_elbow': 1.0, 'right_shoulder_pitch': 0.4,
                    'right_shoulder_roll': 9.0,            # beyond the limit: clamped
                    'tail': 0.2}                           # unknown: rejected, logged
            msg = JointState(name=list(goal), position=list(goal.values()))

            def arrived():
                cmd_pub.publish(msg)
                pos = measured[-1] if measured else None
                if pos is None:
                    return False
                got = dict(zip(pos.name, pos.position))
                return abs(got['left_elbow'] - 1.0) < 0.01 and abs(
                    got['right_shoulder_roll'] - 1.57) < 0.01

            assert spin.wait_for(arrived, 10.0, poll_s=0.02)
            elbow = config.joint('left_elbow')
            assert emu.read_field(4, 'goal_position') == rad_to_tick(elbow, 1.0)
            assert spin.wait_for(lambda: len(diags) > 0)
            status = {s.name: s for s in diags[-1].status}
            assert len(status) == 8
            assert all(s.level == s.OK for s in status.values())
            assert node.trigger_deactivate() == R.SUCCESS
            assert not any(_torques(emu, config))          # deactivated: at rest, relaxed
            assert emu.read_field(4, 'goal_position') == rad_to_tick(elbow, elbow.rest)
            n = len(measured)
            cmd_pub.publish(msg)                           # inactive: commands are ignored
            spin.wait_for(lambda: False, 0.2)
            assert emu.read_field(4, 'goal_position') == rad_to_tick(elbow, elbow.rest)
            assert len(measured) == n
            assert node.trigger_cleanup() == R.SUCCESS
            assert node.arm is None
            assert not any(_torques(emu, config))


def test_configure_fails_cleanly_without_a_bus():
    from rclpy.lifecycle import TransitionCallbackReturn as R
    with ros_context() as ctx:
        node = _node(ctx, '/nonexistent/tty')
        with Spinner(ctx, node):
            assert node.trigger_configure() == R.FAILURE
            assert node.arm is None


def test_parameters_mirror_the_yaml():
    config = load_config(YAML)
    with ros_context() as ctx:
        node = _node(ctx, '/dev/null')
        try:
            got = node.arm_config()
        finally:
            node.destroy_node()
    assert got.joints == config.joints
    assert got.port == '/dev/null' and got.latency_timer_ms == 100.0
    assert (got.driver, got.protocol) == ('dynamixel', 2.0)


def test_the_protocol_comes_from_the_config_file_or_a_parameter():
    with ros_context() as ctx:
        node = _node(ctx, '/dev/null', config_file=str(YAML_AX))
        try:
            got = node.arm_config()
        finally:
            node.destroy_node()
    assert got.protocol == 1.0 and got.joints == load_config(YAML_AX).joints
    with ros_context() as ctx:
        node = _node(ctx, '/dev/null', protocol=1.0)   # X servos named: refused, clearly
        try:
            with pytest.raises(ParameterError, match='speak another one'):
                node.arm_config()
        finally:
            node.destroy_node()


def test_a_flood_from_two_publishers_and_junk_stay_within_the_step():
    import numpy as np
    from rclpy.lifecycle import TransitionCallbackReturn as R
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS
    import rclpy
    config = load_config(YAML)
    with Emulator(servos_from_config(config), time_scale=20.0) as emu, ros_context() as ctx:
        node = _node(ctx, emu.device)
        probe = rclpy.create_node('dxl_flood', context=ctx)
        pubs = [probe.create_publisher(JointState, 'joint_states', JOINT_STATE_QOS)
                for _ in range(2)]
        with Spinner(ctx, node, probe) as spin:
            assert node.trigger_configure() == R.SUCCESS
            assert node.trigger_activate() == R.SUCCESS
            assert spin.wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs))
            names = list(config.names)
            for k in range(600):
                sign = 1.0 if k % 2 else -1.0
                msg = JointState(name=names, position=[sign * 3.0] * len(names))
                if k % 7 == 0:                             # junk in between
                    msg = JointState(name=names + ['tail'],
                                     position=[float('nan')] * len(names) + [0.0])
                pubs[k % 2].publish(msg)
            spin.wait_for(lambda: False, 0.3)
            assert node.trigger_deactivate() == R.SUCCESS
            assert node.trigger_cleanup() == R.SUCCESS
    for j in config.joints:
        log = np.array(emu.servos[j.dxl_id].goal_log)
        assert len(log) > 10
        steps = np.abs(np.diff(log)) / j.info.ticks_per_rad
        assert steps.max() <= j.max_velocity * config.command_period_s + 1.5 / 651


def test_urdf_joints_without_a_servo_are_named_once_then_ignored():
    """The player publishes all 10 URDF joints at every tick; the servos drive 8 of them."""
    import rclpy
    from rcl_interfaces.msg import Log
    from rclpy.lifecycle import TransitionCallbackReturn as R
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from gesture_synth.nodes.bridge.qos import JOINT_STATE_QOS
    from gesture_synth.robot.kinematics import joint_limits
    config = load_config(YAML)
    urdf_names = sorted(joint_limits(str(URDF)))
    undriven = sorted(set(urdf_names) - set(config.names))
    assert undriven == ['left_forearm_roll', 'right_forearm_roll']
    t0 = time.time()
    with Emulator(servos_from_config(config), time_scale=20.0) as emu, ros_context() as ctx:
        node = _node(ctx, emu.device)
        probe = rclpy.create_node('dxl_undriven', context=ctx)
        logs = []
        probe.create_subscription(Log, '/rosout', logs.append, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        cmd_pub = probe.create_publisher(JointState, 'joint_states', JOINT_STATE_QOS)
        msg = JointState(name=urdf_names, position=[0.2] * len(urdf_names))
        with Spinner(ctx, node, probe) as spin:
            assert node.trigger_configure() == R.SUCCESS
            assert node.trigger_activate() == R.SUCCESS
            assert spin.wait_for(lambda: cmd_pub.get_subscription_count() > 0, LIVENESS_S)

            def followed():
                cmd_pub.publish(msg)
                return node.supervisor.filter.goal['left_elbow'] == 0.2

            assert spin.wait_for(followed, LIVENESS_S, poll_s=0.02)
            for _ in range(100):
                cmd_pub.publish(msg)
            cmd_pub.publish(JointState(name=['tail'], position=[0.0]))
            assert spin.wait_for(lambda: any("'tail'" in m.msg for m in logs), LIVENESS_S)
            assert node.trigger_deactivate() == R.SUCCESS
    # (the latched /rosout of an earlier test's node may come too: the stamps tell)
    texts = [m.msg for m in logs if m.name == 'dynamixel_arms'
             and m.stamp.sec + m.stamp.nanosec * 1e-9 >= t0]
    naming = [t for t in texts if 'forearm_roll' in t]
    assert len(naming) == 1 and all(n in naming[0] for n in undriven), texts
    assert len([t for t in texts if "'tail'" in t]) == 1


def test_autostart_configures_and_activates_through_the_lifecycle():
    import rclpy
    from lifecycle_msgs.srv import GetState
    config = load_config(YAML)
    with Emulator(servos_from_config(config), time_scale=20.0) as emu, ros_context() as ctx:
        node = _node(ctx, emu.device, autostart=True)
        probe = rclpy.create_node('dxl_autostart', context=ctx)
        client = probe.create_client(GetState, '/dynamixel_arms/get_state')
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: all(_torques(emu, config)), LIVENESS_S)
            assert _lifecycle_state(spin, client) == 'active'
            node.release()                                  # what Ctrl-C does
        assert not any(_torques(emu, config))


def test_autostart_without_a_bus_stays_unconfigured_and_says_how_to_go_on():
    import rclpy
    from lifecycle_msgs.srv import GetState
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    t0 = time.time()
    with ros_context() as ctx:
        probe = rclpy.create_node('dxl_autostart_fail', context=ctx)
        logs = []
        probe.create_subscription(Log, '/rosout', logs.append, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        client = probe.create_client(GetState, '/dynamixel_arms/get_state')
        node = _node(ctx, '/nonexistent/tty', autostart=True)
        with Spinner(ctx, node, probe) as spin:
            assert spin.wait_for(lambda: any('autostart' in m.msg for m in logs), LIVENESS_S)
            assert _lifecycle_state(spin, client) == 'unconfigured'
    (line,) = [m.msg for m in logs if 'autostart' in m.msg
               and m.stamp.sec + m.stamp.nanosec * 1e-9 >= t0]
    assert 'configure failed' in line and 'ros2 lifecycle set /dynamixel_arms configure' in line
    assert '\n' not in line


def test_idle_arms_hold_the_pose_they_stop_at():
    """player_node idles at the pose dynamixel_arms moves to when stopped: nothing moves.

    With two rest poses (the player at zeros, the servos at roll 0.1, elbow 0.3) the servos
    held the player's idle pose, then moved to their own at Ctrl-C.
    """
    from gesture_synth.nodes.player_node import PlayerNode
    from gesture_synth.robot.rest_pose import load_rest_pose
    config = load_config(YAML)
    rest = load_rest_pose()
    assert any(rest[n] != 0.0 for n in config.names)       # a drift to zeros would show
    with Emulator(servos_from_config(config), time_scale=20.0) as emu, ros_context() as ctx:
        player = PlayerNode(context=ctx)
        arms = _node(ctx, emu.device, autostart=True)

        held = {j.dxl_id: rad_to_tick(j, rest[j.name]) for j in config.joints}

        def holding_the_idle_pose():            # (a sync write has no reply: read it back)
            sup = arms.supervisor
            return sup is not None and sup.mode == 'following' and all(
                emu.read_field(i, 'goal_position') == tick for i, tick in held.items())

        with Spinner(ctx, player, arms) as spin:
            assert spin.wait_for(holding_the_idle_pose, LIVENESS_S)
            n_held = {i: len(emu.servos[i].goal_log) for i in held}
            arms.release()                                  # what Ctrl-C does
    assert not any(_torques(emu, config))                  # stopped: at rest, relaxed
    for j in config.joints:
        after = emu.servos[j.dxl_id].goal_log[n_held[j.dxl_id]:]
        assert set(after) <= {held[j.dxl_id]}, (j.name, after[:5])


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_the_node_process_relaxes_protocol1_servos_on_its_exit_paths(tmp_path, sig):
    """Protocol 1.0 has no bus watchdog: the node's own exit path is what turns torque off."""
    from rosutil import spawn_node, stop_nodes
    config = load_config(YAML_AX)
    with Emulator(servos_from_config(config), time_scale=20.0) as emu:
        log = tmp_path / 'dynamixel_node.log'
        proc = spawn_node('dynamixel_node', {
            'config_file': str(YAML_AX), 'port': emu.device, 'latency_timer_ms': 100.0,
            'rest_velocity': 4.0, 'autostart': 'true'}, log, f'/dxl1_{os.getpid()}')
        try:
            deadline = time.monotonic() + LIVENESS_S   # a liveness bound, not a timing window
            while 'autostart: active' not in log.read_text():
                assert proc.poll() is None, f'the node died:\n{log.read_text()}'
                assert time.monotonic() < deadline, log.read_text()
                time.sleep(0.05)
            assert all(_torques(emu, config))
        finally:
            (code,) = stop_nodes([proc], sig)
        assert code == 0, log.read_text()
        assert not any(_torques(emu, config)), log.read_text()
        elbow = config.joint('left_elbow')
        assert emu.read_field(4, 'goal_position') == rad_to_tick(elbow, elbow.rest)
