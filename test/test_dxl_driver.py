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

"""The driver (real dynamixel-sdk) against the emulator over a pseudo-terminal."""

import logging
import math
import pathlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.dynamixel.config import config_from_params, load_config
from gesture_synth.robot.dynamixel.driver import DynamixelArm, rad_to_tick, tick_to_rad
from gesture_synth.robot.dynamixel.emulator import Emulator, servos_from_config
from gesture_synth.errors import DynamixelError, ParameterError

YAML = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'dynamixel.yaml'
TICK = 1.0 / ct.model_by_name('XM430-W350').ticks_per_rad  # one tick in rad


def _advance(emu, arm, seconds):
    """Let simulated time pass once the emulator has handled every write (a ping answers last)."""
    arm.ping(arm.config.joints[0].name)
    emu.advance(seconds)


@pytest.fixture
def config():
    # the emulator shares this process with the SDK's busy loop: allow 200 ms per reply;
    # these tests jump the manual clock by seconds between packets: no bus watchdog
    return load_config(YAML, latency_timer_ms=100.0, reping_period_s=1e9, bus_watchdog_s=0.0)


@pytest.fixture
def rig(config):
    emu = Emulator(servos_from_config(config), time_scale=None)
    arm = DynamixelArm(config.replace(port=emu.start())).open()
    yield emu, arm
    arm.close()
    emu.stop()


def test_identification(rig, config):
    emu, arm = rig
    assert {n: m.name for n, m in arm.models.items()} == {j.name: j.info.name
                                                          for j in config.joints}
    assert arm.missing == set()
    assert arm.models['left_shoulder_pitch'].number == 1020
    assert arm.models['left_elbow'].number == 1060


def test_setup_writes_mode_limits_and_profile(rig, config):
    emu, arm = rig
    for j in config.joints:
        lo, hi = sorted((rad_to_tick(j, j.lower), rad_to_tick(j, j.upper)))
        assert emu.read_field(j.dxl_id, 'min_position_limit') == lo
        assert emu.read_field(j.dxl_id, 'max_position_limit') == hi
        assert emu.read_field(j.dxl_id, 'operating_mode') == 3
        expected = round(config.profile_velocity / j.info.velocity_unit)
        assert emu.read_field(j.dxl_id, 'profile_velocity') == expected
    assert not any(emu.torque(j.dxl_id) for j in config.joints)


def test_sync_write_read_round_trip(rig, config, rng):
    emu, arm = rig
    arm.set_torque(True)
    assert all(emu.torque(j.dxl_id) for j in config.joints)
    goal = {j.name: float(rng.uniform(j.lower, j.upper)) for j in config.joints}
    arm.write_positions(goal)
    _advance(emu, arm, 0.0)
    for j in config.joints:  # the emulator received the ticks of each goal
        assert emu.read_field(j.dxl_id, 'goal_position') == rad_to_tick(j, goal[j.name])
    _advance(emu, arm, 30.0)
    state = arm.read_state()
    assert state.missing == ()
    assert_allclose([state.position[n] for n in goal], list(goal.values()), atol=0.6 * TICK,
                    rtol=0)
    assert_allclose(list(state.velocity.values()), 0.0, atol=1e-12)
    assert_allclose(list(state.voltage.values()), 12.0)
    assert_allclose(list(state.temperature.values()), 35.0)
    assert set(state.hardware_error.values()) == {0}


def test_velocity_is_reported_while_moving(rig, config):
    emu, arm = rig
    arm.set_torque(True)
    arm.write_positions({'left_elbow': 2.0, 'right_elbow': 2.0})
    _advance(emu, arm, 0.1)
    state = arm.read_state()
    speed = config.profile_velocity
    # the right arm's servos turn the other way, the joints the same way
    assert_allclose([state.velocity['left_elbow'], state.velocity['right_elbow']],
                    [speed, speed], rtol=0.02)
    assert 0 < state.position['left_elbow'] < 2.0


def test_offset_direction_and_gear_ratio():
    cfg = config_from_params({'joints': {
        'a': {'id': 1, 'model': 'XM430-W350', 'offset': 0.3, 'direction': -1,
              'gear_ratio': 2.0, 'lower': -1.0, 'upper': 1.0}}})
    j = cfg.joints[0]
    tpr = 4096 / (2 * math.pi)
    assert rad_to_tick(j, 0.0) == round(2048 + 0.3 * tpr)
    assert rad_to_tick(j, 0.5) == round(2048 + (0.3 - 1.0) * tpr)
    for q in np.linspace(-1.0, 1.0, 21):
        assert abs(tick_to_rad(j, rad_to_tick(j, q)) - q) <= 0.5 / (2.0 * tpr) + 1e-12


def test_xl320_falls_back_to_individual_reads():
    cfg = config_from_params({'latency_timer_ms': 100.0, 'joints': {
        'x': {'id': 1, 'model': 'XM430-W350', 'lower': -1, 'upper': 1},
        'small': {'id': 2, 'model': 'XL-320', 'lower': -1, 'upper': 1}}})
    with Emulator(servos_from_config(cfg), time_scale=None) as emu:
        with DynamixelArm(cfg.replace(port=emu.device)) as arm:
            assert list(arm._sync_read.data_dict) == [1]
            arm.set_torque(True)
            arm.write_positions({'x': 0.5, 'small': -0.7})
            _advance(emu, arm, 30.0)
            state = arm.read_state()
    assert_allclose(state.position['x'], 0.5, atol=TICK)
    assert_allclose(state.position['small'], -0.7, atol=0.005)
    assert state.voltage['small'] == pytest.approx(7.4)


def test_servo_that_disappears_and_comes_back(rig, config, caplog):
    emu, arm = rig
    arm.set_torque(True)
    emu.vanish(3)
    with caplog.at_level(logging.WARNING):
        state = arm.read_state()
    assert state.missing == ('left_shoulder_yaw',)
    assert len(state.position) == 7
    assert 'left_shoulder_yaw (ID 3) is missing' in caplog.text
    arm.write_positions({'left_elbow': 1.0, 'left_shoulder_yaw': 0.5})  # the rest keep going
    _advance(emu, arm, 30.0)
    assert arm.read_state().position['left_elbow'] == pytest.approx(1.0, abs=TICK)
    assert arm.reping() == []
    emu.reappear(3)
    assert not emu.torque(3)
    assert arm.reping() == ['left_shoulder_yaw']
    assert emu.torque(3)   # torque was wanted: set up again and switched on
    state = arm.read_state()
    assert state.missing == () and len(state.position) == 8


def test_periodic_reping(config):
    cfg = config.replace(reping_period_s=1e-6)
    with Emulator(servos_from_config(cfg), time_scale=None) as emu:
        emu.vanish(5)
        with DynamixelArm(cfg.replace(port=emu.device)) as arm:
            assert arm.missing == {'right_shoulder_pitch'}
            emu.reappear(5)
            assert arm.read_state().missing == ()


def test_corrupted_crc_is_reported_and_recovered(rig, config):
    emu, arm = rig
    emu.corrupt_next_reply(2)
    state = arm.read_state()
    assert state.missing == () and len(state.position) == 8
    assert any('Incorrect status packet' in e for e in arm.errors)
    assert arm.read_state().missing == ()


def test_reboot_clears_a_hardware_error(rig, config):
    emu, arm = rig
    arm.set_torque(True)
    emu.inject_hardware_error(4, 0b100000)   # overload
    state = arm.read_state()
    assert state.hardware_error['left_elbow'] == 0b100000
    assert not emu.torque(4)
    assert arm.hardware_error('left_elbow') == 0b100000
    arm.reboot('left_elbow')
    assert arm.read_state().hardware_error['left_elbow'] == 0
    assert emu.torque(4)
    with pytest.raises(ParameterError, match='unknown joint'):
        arm.reboot('tail')


def test_sdk_error_texts_become_exceptions(rig):
    emu, arm = rig
    arm.set_torque(True)
    with pytest.raises(DynamixelError, match=r'\[RxPacketError\] Writing or Reading'):
        arm._write(1, 'X', 'operating_mode', 3)   # EEPROM while torque is on
    emu.vanish(1)
    with pytest.raises(DynamixelError, match=r'\[TxRxResult\] There is no status packet'):
        arm._read(1, 'X', 'torque_enable')


def test_open_failures(config):
    with pytest.raises(DynamixelError, match='cannot open'):
        DynamixelArm(config.replace(port='/nonexistent/tty')).open()
    with Emulator({100: 'XM430-W350'}) as emu:
        with pytest.raises(DynamixelError, match='no servo answers'):
            DynamixelArm(config.replace(port=emu.device)).open()


def test_model_mismatch_is_logged_and_the_real_model_used(config, caplog):
    servos = servos_from_config(config)
    servos[1] = 'XM540-W270'
    with Emulator(servos, time_scale=None) as emu:
        with caplog.at_level(logging.WARNING):
            with DynamixelArm(config.replace(port=emu.device)) as arm:
                assert arm.models['left_shoulder_pitch'].name == 'XM540-W270'
    assert 'the config says XM430-W350' in caplog.text


# -- configuration ---------------------------------------------------------------------------
def test_yaml_names_the_avatar_joints(config):
    from gesture_synth.robot.dynamixel.config import JOINT_NAMES
    assert config.names == JOINT_NAMES
    assert [j.dxl_id for j in config.joints] == list(range(1, 9))


def test_dotted_node_parameters_give_the_same_config(config):
    flat = {'port': config.port, 'latency_timer_ms': 100.0, 'reping_period_s': 1e9,
            'bus_watchdog_s': 0.0, 'joint_names': list(config.names)}
    for j in config.joints:
        for key, value in (('id', j.dxl_id), ('model', j.model), ('offset', j.offset),
                           ('direction', j.direction), ('gear_ratio', j.gear_ratio),
                           ('lower', j.lower), ('upper', j.upper),
                           ('max_velocity', j.max_velocity)):
            flat[f'joints.{j.name}.{key}'] = value
    assert config_from_params(flat) == config


BASE = {'id': 1, 'model': 'XM430-W350', 'lower': -1.0, 'upper': 1.0}


@pytest.mark.parametrize('joint, match', [
    ({**BASE, 'model': 'RX-28'}, 'unknown Dynamixel model'),
    ({**BASE, 'model': 'AX-12A'}, r'protocol=2.0, but .* j \(AX-12A: Protocol 1.0\)'),
    ({**BASE, 'id': 400}, 'out of 0..252'),
    ({**BASE, 'direction': 2}, 'direction 2'),
    ({**BASE, 'lower': 1.0}, 'lower < upper'),
    ({**BASE, 'rest': 0.0}, 'rest_pose.yaml'),          # one rest pose, not one per servo
    ({**BASE, 'upper': 4.0}, 'outside the XM430-W350 range'),
    ({**BASE, 'gear_ratio': 0.0}, 'gear_ratio'),
    ({**BASE, 'colour': 'red'}, 'unknown keys'),
    ({'id': 1}, 'needs an id and a model'),
])
def test_bad_joint_configs(joint, match):
    with pytest.raises(ParameterError, match=match):
        config_from_params({'joints': {'j': joint}})


@pytest.mark.parametrize('top, match', [
    ({'protocol': 1.5}, 'protocol=1.5; use 1.0'),
    ({'driver': 'herkulex'}, "driver='herkulex'; use one of \\['dynamixel'\\]"),
    ({'protocol': 1.0}, r'speak another one: j \(XM430-W350: Protocol 2.0\)'),
])
def test_bad_bus_configs(top, match):
    with pytest.raises(ParameterError, match=match):
        config_from_params({'joints': {'j': BASE}, **top})


def test_the_rest_pose_must_fit_the_servo_limits():
    with pytest.raises(ParameterError, match=r"'j': its rest angle 3.0 \(the rest pose file\) "
                                             r'is outside the servo limits \[-1.0, 1.0\]'):
        config_from_params({'joints': {'j': BASE}}, rest_pose={'j': 3.0})


@pytest.mark.parametrize('params, match', [
    ({'on_watchdog': 'drop'}, 'on_watchdog'),
    ({'watchdog_s': 0}, 'watchdog_s'),
    ({'bus_watchdog_s': 0.01}, r'bus_watchdog_s=0.01: use 0 \(off\) or 0.02..2.54'),
    ({'bus_watchdog_s': 3.0}, '20 ms units up to 127'),
    ({'speed': 1}, 'unknown Dynamixel config keys'),
    ({'joint_names': ['j', 'k']}, "'k'"),
])
def test_bad_top_level_configs(params, match):
    with pytest.raises(ParameterError, match=match):
        config_from_params({'joints': {'j': BASE}, **params})
    with pytest.raises(ParameterError, match='needs a `joints:`'):
        config_from_params({})


def test_duplicate_ids_and_unreadable_files(tmp_path):
    with pytest.raises(ParameterError, match='duplicate servo IDs'):
        config_from_params({'joints': {'a': BASE, 'b': BASE}})
    with pytest.raises(ParameterError, match='cannot read'):
        load_config(tmp_path / 'none.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('- 1\n- 2\n')
    with pytest.raises(ParameterError, match='ros__parameters'):
        load_config(bad)


def test_setup_sets_the_bus_watchdog(config):
    cfg = config.replace(bus_watchdog_s=0.1)
    with Emulator(servos_from_config(cfg), time_scale=None) as emu:
        emu.servos[1].set('bus_watchdog', 0xFF)        # left fired by a killed process
        with DynamixelArm(cfg.replace(port=emu.device)) as arm:
            assert arm.bus_watchdog_units() == 5
            assert [emu.read_field(j.dxl_id, 'bus_watchdog') for j in cfg.joints] == [5] * 8
            assert arm.read_state().bus_watchdog == {n: 5 for n in cfg.names}


def test_write_positions_refuses_unknown_joints(rig):
    emu, arm = rig
    with pytest.raises(ParameterError, match=r"unknown joints \['tail'\]"):
        arm.write_positions({'tail': 0.0})


# -- Protocol 1.0 (config/dynamixel_ax12.yaml: AX-18A and AX-12A) -------------------------
YAML_AX = YAML.parent / 'dynamixel_ax12.yaml'


@pytest.fixture
def rig1():
    config = load_config(YAML_AX, latency_timer_ms=100.0, reping_period_s=1e9,
                         bus_watchdog_s=0.2)    # set, to show it is ignored
    emu = Emulator(servos_from_config(config), time_scale=None)
    arm = DynamixelArm(config.replace(port=emu.start())).open()
    yield emu, arm, config
    arm.close()
    emu.stop()


def test_protocol1_setup_writes_angle_limits_and_moving_speed(rig1):
    emu, arm, config = rig1
    assert arm.protocol == 1.0 and arm.packet.getProtocolVersion() == 1.0
    assert {n: m.number for n, m in arm.models.items()} == {
        j.name: 18 if j.model == 'AX-18A' else 12 for j in config.joints}
    for j in config.joints:
        lo, hi = sorted((rad_to_tick(j, j.lower), rad_to_tick(j, j.upper)))
        assert 0 < lo < hi <= 1023                       # joint mode: not both 0
        assert emu.read_field(j.dxl_id, 'min_position_limit') == lo    # CW Angle Limit
        assert emu.read_field(j.dxl_id, 'max_position_limit') == hi    # CCW Angle Limit
        speed = round(config.profile_velocity / (0.111 * 2 * math.pi / 60))
        assert emu.read_field(j.dxl_id, 'profile_velocity') == speed   # Moving Speed
    assert arm.bus_watchdog_s is None
    assert not any(emu.torque(j.dxl_id) for j in config.joints)


def test_protocol1_positions_round_trip_in_one_sync_write(rig1, rng):
    emu, arm, config = rig1
    arm.set_torque(True)
    goal = {j.name: float(rng.uniform(j.lower, j.upper)) for j in config.joints}
    seen = emu.packets_seen
    arm.write_positions(goal)
    _advance(emu, arm, 30.0)
    assert emu.packets_seen == seen + 3          # one SYNC_WRITE, then the ping's two
    state = arm.read_state()
    tick = 1.0 / ct.model_by_name('AX-12A').ticks_per_rad
    assert_allclose([state.position[n] for n in config.names], [goal[n] for n in config.names],
                    atol=0.5 * tick + 1e-12)
    assert all(v == pytest.approx(12.0) for v in state.voltage.values())
    assert state.hardware_error == {n: 0 for n in config.names}
    assert state.bus_watchdog == {} and state.watchdog_tripped == ()


def test_protocol1_velocity_has_its_direction_bit(rig1):
    emu, arm, config = rig1
    arm.set_torque(True)
    arm.write_positions({'left_elbow': 2.0, 'right_elbow': 2.0})   # right: direction -1
    _advance(emu, arm, 0.1)
    state = arm.read_state()
    speed = config.profile_velocity
    assert state.velocity['left_elbow'] == pytest.approx(speed, rel=0.01)
    assert state.velocity['right_elbow'] == pytest.approx(speed, rel=0.01)


def test_protocol1_alarms_come_in_the_status_packet(rig1):
    emu, arm, config = rig1
    arm.set_torque(True)
    emu.inject_hardware_error(4, 0x20 | 0x04)             # overload, overheating
    state = arm.read_state()
    assert state.hardware_error['left_elbow'] == 0x24
    assert arm.fault_names('left_elbow', 0x24) == ['overheating', 'overload']
    assert state.missing == ()
    with pytest.raises(DynamixelError, match='Protocol 1.0 has no REBOOT'):
        arm.reboot('left_elbow')


def test_protocol1_torque_off_reaches_every_servo(rig1):
    emu, arm, config = rig1
    arm.set_torque(True)
    assert all(emu.torque(j.dxl_id) for j in config.joints)
    emu.mute(3)                       # hears the broadcast, never confirms
    with pytest.raises(DynamixelError, match=r'not confirmed for left_shoulder_yaw \(ID 3\)'):
        arm.set_torque(False)
    assert not any(emu.torque(j.dxl_id) for j in config.joints)


def test_the_factory_makes_the_arm_the_config_names():
    import types
    from gesture_synth.robot.arm import ServoArm
    from gesture_synth.robot.arm_factory import make_arm
    for path, protocol, watchdog in ((YAML, 2.0, 0.2), (YAML_AX, 1.0, None)):
        arm = make_arm(load_config(path), open_port=False)
        assert isinstance(arm, DynamixelArm) and isinstance(arm, ServoArm)
        assert arm.protocol == protocol and arm.bus_watchdog_s == watchdog
    with pytest.raises(ParameterError, match=r"driver='herkulex'; known drivers: \['dynamixel'"):
        make_arm(types.SimpleNamespace(driver='herkulex'))
