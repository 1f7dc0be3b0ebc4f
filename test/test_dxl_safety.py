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

"""Safety: limits, rate limits, rejection, watchdog, shutdown; pure and over the emulator.

The bus tests run on both Dynamixel protocols, over the pty with the real dynamixel-sdk:
2.0 (config/dynamixel.yaml, X servos) and 1.0 (config/dynamixel_ax12.yaml, AX servos).
"""

import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gesture_synth.robot.arm import ArmState, ServoArm
from gesture_synth.robot.dynamixel.config import load_config
from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.dynamixel.control_table import decode_hardware_error
from gesture_synth.robot.dynamixel.driver import DynamixelArm, rad_to_tick, tick_to_rad
from gesture_synth.robot.dynamixel.emulator import Emulator, servos_from_config
from gesture_synth.robot.safety import (ArmSupervisor, SafetyFilter, Watchdog, merge_limits,
                                        step_toward)
from gesture_synth.errors import DynamixelError, ParameterError

REPO = pathlib.Path(__file__).resolve().parents[1]
YAML = REPO / 'config' / 'dynamixel.yaml'
YAML_AX = REPO / 'config' / 'dynamixel_ax12.yaml'
BUSES = [pytest.param(YAML, id='protocol2'), pytest.param(YAML_AX, id='protocol1')]
LIMITS = {'a': (-1.0, 1.0), 'b': (0.0, 2.0)}
ADVERSARIAL = [float('nan'), float('inf'), -float('inf'), 1e300, -1e9, 'x', None, True]


class FakeClock:
    """Manual time for the watchdog and the supervisor."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


class FakeArm:
    """A ServoArm without a bus watchdog; records what the supervisor sends.

    Positions follow goals at once.
    """

    bus_watchdog_s = None

    def __init__(self, names):
        self.joints = {n: None for n in names}
        self.goals = []
        self.torque = False
        self.position = {n: 0.0 for n in names}
        self.errors = {}
        self.missing = set()

    def open(self):
        return self

    def close(self):
        pass

    def clear_bus_watchdog(self, names):
        pass

    def fault_names(self, name, bits):
        return decode_hardware_error(bits)

    def read_state(self):
        return ArmState(position={n: q for n, q in self.position.items()
                                  if n not in self.missing},
                        hardware_error=dict(self.errors), missing=tuple(sorted(self.missing)))

    def write_positions(self, positions):
        self.goals.append(dict(positions))
        self.position.update({n: q for n, q in positions.items() if n not in self.missing})

    def set_torque(self, on):
        self.torque = on


# -- pure pieces -----------------------------------------------------------------------------
def test_decode_hardware_error():
    assert decode_hardware_error(0) == []
    assert decode_hardware_error(0b111101) == ['input voltage', 'overheating', 'motor encoder',
                                               'electrical shock', 'overload']
    assert decode_hardware_error(0b011, 'XL320') == ['overload', 'overheating']
    assert decode_hardware_error(0b10) == ['unknown bit 1']
    assert decode_hardware_error(0b100101, 'AX') == ['input voltage', 'overheating',
                                                     'overload']


def test_the_supervisor_takes_any_servo_arm_and_refuses_what_is_not_one():
    config = load_config(YAML)
    assert isinstance(FakeArm(config.names), ServoArm)
    assert isinstance(DynamixelArm(config), ServoArm)
    with pytest.raises(ParameterError, match=r"not a ServoArm: it lacks \['bus_watchdog_s'"):
        ArmSupervisor(type('Half', (), {'joints': {}, 'missing': set(),
                                        'read_state': None})(), config)


def _step(filt, dt=None):
    """One control period of a bare filter: step toward the goal and commit."""
    out = filt.next_target(filt.period_s if dt is None else dt)
    filt.commit(out)
    return out


def test_random_commands_never_exceed_limits_or_rate(rng):
    filt = SafetyFilter(LIMITS, {'a': 2.0, 'b': 1.0}, 0.02)
    last = dict(filt.target)
    for _ in range(2000):
        for _ in range(int(rng.integers(0, 4))):          # 0..3 commands a period
            filt.want({n: float(rng.normal(0.0, 5.0)) for n in LIMITS if rng.random() < 0.8})
        out = _step(filt, float(rng.uniform(0.0, 0.1)))  # early, on time or late
        for n, (lo, hi) in LIMITS.items():
            assert lo <= out[n] <= hi
        assert abs(out['a'] - last['a']) <= 2.0 * 0.02 + 1e-12
        assert abs(out['b'] - last['b']) <= 1.0 * 0.02 + 1e-12
        last = out


def test_an_early_step_moves_less():
    filt = SafetyFilter(LIMITS, 1.0, 0.1)
    filt.want({'a': 1.0})
    assert _step(filt, 0.01)['a'] == pytest.approx(0.01)
    assert _step(filt, 5.0)['a'] == pytest.approx(0.11)     # a late one does not catch up
    assert _step(filt, -1.0)['a'] == pytest.approx(0.11)


def test_commands_only_set_the_goal():
    filt = SafetyFilter(LIMITS, 1.0, 0.1)
    for q in np.linspace(-1.0, 1.0, 1000):                 # a flood between two steps
        assert filt.want({'a': float(q)}) == {'a': pytest.approx(float(q))}
    assert filt.target['a'] == 0.0
    assert _step(filt)['a'] == pytest.approx(0.1)


def test_a_reachable_command_is_reached():
    filt = SafetyFilter(LIMITS, 1.0, 0.1)
    filt.want({'a': 0.75, 'b': 5.0})
    for _ in range(25):
        out = _step(filt)
    assert_allclose([out['a'], out['b']], [0.75, 2.0], atol=1e-12)


@pytest.mark.parametrize('bad', ADVERSARIAL)
def test_adversarial_values_are_rejected_and_the_last_goal_kept(bad):
    filt = SafetyFilter(LIMITS, 10.0, 0.1)
    filt.want({'a': 0.5})
    with pytest.warns(UserWarning, match='rejected joint command'):
        assert filt.want({'a': bad, 'b': 0.5}) == {'b': 0.5}
    assert filt.goal == {'a': 0.5, 'b': 0.5}
    assert filt.rejected == 1


def test_unknown_joint_names_are_rejected():
    filt = SafetyFilter(LIMITS, 10.0, 0.1)
    with pytest.warns(UserWarning, match="unknown joint 'tail'"):
        assert filt.want({'tail': 0.3, 'a': 0.2}) == {'a': 0.2}
    assert filt.goal == {'a': 0.2, 'b': 0.0}


def test_a_joint_no_servo_drives_is_named_once_then_ignored():
    import warnings
    filt = SafetyFilter(LIMITS, 10.0, 0.1, ignored=['forearm_roll'])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        for k in range(5):                  # joint_states names them at every tick
            assert filt.want({'tail': 0.3, 'forearm_roll': 1.0, 'a': 0.1 * k}) == {
                'a': pytest.approx(0.1 * k)}
    (warning,) = caught
    assert "unknown joint 'tail'" in str(warning.message)
    assert 'ignored from now on' in str(warning.message)
    assert filt.ignored == {'tail', 'forearm_roll'}
    assert 'forearm_roll' not in filt.goal


def test_urdf_limits_are_intersected():
    assert merge_limits(LIMITS, {'a': (-0.5, 2.0)}) == {'a': (-0.5, 1.0), 'b': (0.0, 2.0)}
    filt = SafetyFilter(LIMITS, 100.0, 1.0, urdf_limits={'b': (0.5, 1.5)})
    assert filt.want({'b': 10.0})['b'] == 1.5
    with pytest.raises(ParameterError, match='do not overlap'):
        merge_limits(LIMITS, {'a': (2.0, 3.0)})
    with pytest.raises(ParameterError, match='period_s'):
        SafetyFilter(LIMITS, 1.0, 0.0)


def test_rest_moves_never_exceed_a_joint_velocity_limit():
    sup, arm, clock = _supervisor(rest_velocity=10.0)
    assert sup.rest_step == {n: 3.0 * 0.02 for n in sup.config.names}
    nxt, _ = step_toward({'a': 0.0, 'b': 0.0}, {'a': 1.0, 'b': -1.0}, {'a': 0.1, 'b': 0.2})
    assert_allclose([nxt['a'], nxt['b']], [0.1, -0.2])


def test_step_toward():
    nxt, reached = step_toward({'a': 0.0, 'b': 1.0}, {'a': 1.0, 'b': 0.95}, 0.1)
    assert_allclose([nxt['a'], nxt['b']], [0.1, 0.95])
    assert not reached
    nxt, reached = step_toward(nxt, {'a': 0.1, 'b': 0.95}, 0.1)
    assert reached


def test_watchdog():
    clock = FakeClock()
    dog = Watchdog(0.5, clock)
    clock.t = 0.4
    assert not dog.expired()
    dog.feed()
    clock.t = 0.8
    assert not dog.expired()
    clock.t = 0.91
    assert dog.expired()
    with pytest.raises(ParameterError, match='timeout_s'):
        Watchdog(0.0)


def _supervisor(**changes):
    config = load_config(YAML).replace(**changes)
    clock = FakeClock()
    arm = FakeArm(config.names)
    arm.position.update({'left_elbow': 1.0, 'right_elbow': 1.5})
    return ArmSupervisor(arm, config, clock=clock, sleep=clock.sleep), arm, clock


@pytest.mark.parametrize('how', ['relax', 'hold'])
def test_watchdog_moves_slowly_to_rest_then_relaxes_or_holds(how):
    sup, arm, clock = _supervisor(on_watchdog=how)
    sup.start()
    assert arm.torque and sup.mode == 'following'
    sup.command({'left_elbow': 1.2})
    period, steps = sup.config.command_period_s, 0
    while sup.mode in ('following', 'returning') and steps < 1000:
        sup.step()
        clock.sleep(period)
        steps += 1
    assert sup.mode == ('relaxed' if how == 'relax' else 'holding')
    assert arm.torque is (how == 'hold')
    assert_allclose([arm.goals[-1][n] for n in sup.rest], list(sup.rest.values()), atol=1e-12)
    # every step of the way back is a slow one
    elbow = np.array([g['right_elbow'] for g in arm.goals])
    assert np.max(np.abs(np.diff(elbow))) <= sup.rest_step['right_elbow'] + 1e-12
    # the right elbow starts 1.2 rad from rest; 0.5 rad/s after the 0.5 s watchdog
    assert steps * period == pytest.approx(0.5 + 1.2 / 0.5, abs=0.05)


def test_a_command_after_relax_resumes_with_torque():
    sup, arm, clock = _supervisor()
    sup.start()
    arm.set_torque(False)
    sup.mode = 'relaxed'
    sup.command({'left_elbow': 0.5})
    assert arm.torque and sup.mode == 'following'


@pytest.mark.parametrize('how', ['relax', 'hold'])
def test_shutdown_moves_to_rest_then_relaxes_or_holds(how):
    sup, arm, clock = _supervisor(on_shutdown=how)
    sup.start()
    sup.shutdown()
    assert_allclose([arm.position[n] for n in sup.rest], list(sup.rest.values()), atol=1e-12)
    assert arm.torque is (how == 'hold')
    elbow = np.array([g['right_elbow'] for g in arm.goals])
    assert np.max(np.abs(np.diff(elbow))) <= sup.rest_step['right_elbow'] + 1e-12


def test_hardware_errors_are_decoded_and_reported(caplog):
    sup, arm, clock = _supervisor()
    sup.start()
    arm.errors = {'left_elbow': 0b100100}
    sup.step()
    assert sup.faults == {'left_elbow': ['overheating', 'overload']}
    assert 'hardware error overheating, overload' in caplog.text


# -- over the emulator -----------------------------------------------------------------------
@pytest.fixture(params=BUSES)
def bus_rig(request):
    config = load_config(request.param, latency_timer_ms=100.0, rest_velocity=4.0,
                         watchdog_s=0.2, reping_period_s=1e9)
    emu = Emulator(servos_from_config(config), time_scale=50.0)
    arm = DynamixelArm(config.replace(port=emu.start())).open()
    yield emu, arm, config
    arm.close()
    emu.stop()


def test_limits_never_exceeded_on_the_bus(bus_rig, rng):
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config.replace(watchdog_s=2.0))
    sup.start()
    names = list(config.names) + ['tail']
    with pytest.warns(UserWarning, match='rejected joint command'):
        for k in range(60):
            cmd = {n: float(rng.normal(0.0, 4.0)) for n in names[:-1]}
            if k % 3 == 0:
                cmd[names[rng.integers(len(names))]] = ADVERSARIAL[k % len(ADVERSARIAL)]
            sup.command(cmd)
            sup.step()
    for j in config.joints:
        lo, hi = sorted((rad_to_tick(j, j.lower), rad_to_tick(j, j.upper)))
        log = emu.servos[j.dxl_id].goal_log
        assert len(log) >= 60
        assert lo <= min(log) and max(log) <= hi
        tpr = j.info.ticks_per_rad
        steps = np.abs(np.diff(log)) / tpr
        assert steps.max() <= j.max_velocity * config.command_period_s + 1.5 / tpr


def test_watchdog_on_the_bus_relaxes_at_rest(bus_rig):
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config)
    sup.start()
    for _ in range(10):
        sup.command({'left_elbow': 1.0, 'right_elbow': 1.0})
        sup.step()
    deadline = time.monotonic() + 5.0
    while sup.mode != 'relaxed' and time.monotonic() < deadline:
        sup.step()
        time.sleep(config.command_period_s)
    assert sup.mode == 'relaxed'
    assert not any(emu.torque(j.dxl_id) for j in config.joints)
    for j in config.joints:
        assert emu.read_field(j.dxl_id, 'goal_position') == rad_to_tick(j, j.rest)


def test_torque_off_on_shutdown(bus_rig):
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config)
    sup.start()
    sup.command({'left_elbow': 0.5})
    sup.step()
    assert all(emu.torque(j.dxl_id) for j in config.joints)
    sup.shutdown()
    assert not any(emu.torque(j.dxl_id) for j in config.joints)
    state = arm.read_state()
    assert_allclose([state.position[n] for n in config.names],
                    [config.joint(n).rest for n in config.names], atol=config.rest_tolerance)


SIGINT_SCRIPT = '''
import sys
from gesture_synth.robot.dynamixel.config import load_config
from gesture_synth.robot.dynamixel.driver import DynamixelArm
from gesture_synth.robot.safety import ArmSupervisor
cfg = load_config(sys.argv[1], port=sys.argv[2], latency_timer_ms=100.0, rest_velocity=4.0,
                  watchdog_s=600.0)
arm = DynamixelArm(cfg).open()
sup = ArmSupervisor(arm, cfg)
sup.start()
sup.command({'left_elbow': 0.9, 'right_shoulder_pitch': -0.5})
print('running', flush=True)
sup.run()
arm.close()
print('stopped', sup.mode, flush=True)
'''


def _start_host(tmp_path: pathlib.Path, script: str, yaml_file: pathlib.Path,
                emu: Emulator) -> subprocess.Popen:
    """Start ``script`` as the arm's host process on ``emu``'s pty, its stdout a text pipe.

    A process of its own, so that the tests can signal or kill the host as a user would.
    """
    path = tmp_path / 'run_arm.py'
    path.write_text(script)
    return subprocess.Popen([sys.executable, str(path), str(yaml_file), emu.device],
                            stdout=subprocess.PIPE, text=True, cwd=str(REPO),
                            env=dict(os.environ, PYTHONPATH=str(REPO)))


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('yaml_file', BUSES)
def test_torque_off_after_sigint(tmp_path, yaml_file, sig):
    """The host's exit paths switch the torque off: on Protocol 1.0 that is all there is."""
    config = load_config(yaml_file)
    with Emulator(servos_from_config(config), time_scale=50.0) as emu:
        proc = _start_host(tmp_path, SIGINT_SCRIPT, yaml_file, emu)
        try:
            assert proc.stdout.readline().strip() == 'running'
            deadline = time.monotonic() + 5.0
            while not emu.torque(4) and time.monotonic() < deadline:
                time.sleep(0.01)
            assert all(emu.torque(j.dxl_id) for j in config.joints)
            time.sleep(0.3)
            proc.send_signal(sig)
            out, _ = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        assert proc.returncode == 0
        assert out.strip() == 'stopped relaxed'
        assert not any(emu.torque(j.dxl_id) for j in config.joints)
        elbow = config.joint('left_elbow')
        assert emu.servos[4].goal_log[-1] == rad_to_tick(elbow, elbow.rest)
        assert max(emu.servos[4].goal_log) <= rad_to_tick(elbow, 0.9) + 1
        assert not math.isnan(emu.read_field(4, 'present_position'))


def test_a_servo_that_comes_back_is_followed_from_where_it_is():
    sup, arm, clock = _supervisor()
    sup.start()
    sup.command({'left_elbow': 2.0})
    for _ in range(3):
        clock.sleep(sup.config.command_period_s)
        sup.step()
    target_before = sup.filter.target['left_elbow']
    arm.missing.add('left_elbow')
    clock.sleep(sup.config.command_period_s)
    sup.step()
    arm.position['left_elbow'] = 0.2     # it fell while it was unpowered
    read = arm.read_state

    def back_on_reping():                # as the driver: it answers a re-ping in the read
        arm.missing.clear()
        return read()
    arm.read_state = back_on_reping
    clock.sleep(sup.config.command_period_s)
    sup.step()
    assert target_before > 1.0
    assert sup.filter.target['left_elbow'] == pytest.approx(0.2)
    clock.sleep(sup.config.command_period_s)
    sup.step()
    assert arm.goals[-1]['left_elbow'] == pytest.approx(0.2 + 3.0 * sup.config.command_period_s)


# -- the contract: per control period, whatever arrives ------------------------------------
def _goal_steps(arm):
    return {n: np.abs(np.diff([g[n] for g in arm.goals])) for n in arm.joints}


def test_a_flood_from_two_publishers_moves_one_step_a_period(rng):
    sup, arm, clock = _supervisor(watchdog_s=600.0)
    sup.start()
    period = sup.config.command_period_s
    for _ in range(100):
        for k in range(20):                # 1 kHz from two publishers that disagree
            sign = 1.0 if k % 2 else -1.0
            sup.command({n: sign * float(rng.uniform(0.5, 3.0)) for n in sup.config.names})
        clock.sleep(period)
        sup.step()
    for name, steps in _goal_steps(arm).items():
        assert steps.max() <= sup.filter.max_step[name] + 1e-12


def test_timer_jitter_never_moves_a_goal_faster(rng):
    sup, arm, clock = _supervisor(watchdog_s=600.0)
    sup.start()
    period = sup.config.command_period_s
    sup.command({'left_elbow': 2.2, 'right_shoulder_pitch': -0.9})
    times = [clock.t]
    for _ in range(200):
        clock.sleep(float(rng.choice([0.001, 0.5 * period, period, 2.5 * period])))
        sup.step()
        times.append(clock.t)
    dts = np.diff(times)
    for name, steps in _goal_steps(arm).items():
        vmax = sup.filter.max_velocity[name]
        assert np.all(steps <= vmax * np.minimum(dts, period) + 1e-12)


@pytest.mark.parametrize('junk', [{'tail': 0.3}, {'left_elbow': float('nan')},
                                  {n: float('nan') for n in load_config(YAML).names}])
def test_rejected_commands_never_touch_torque_or_the_watchdog(junk):
    sup, arm, clock = _supervisor()
    sup.start()
    sup.mode = 'relaxed'
    arm.torque = False
    with pytest.warns(UserWarning, match='rejected joint command'):
        assert sup.command(junk) == {}
    assert sup.mode == 'relaxed' and arm.torque is False      # a relaxed arm stays relaxed
    sup, arm, clock = _supervisor()
    sup.start()
    with pytest.warns(UserWarning, match='rejected joint command'):
        for _ in range(40):                # junk keeps coming: the watchdog fires anyway
            clock.sleep(sup.config.command_period_s)
            sup.command(junk)
            sup.step()
    assert sup.mode == 'returning'


def test_a_valid_part_of_a_command_is_followed():
    sup, arm, clock = _supervisor()
    sup.start()
    with pytest.warns(UserWarning, match='rejected joint command'):
        assert sup.command({'left_elbow': 1.5, 'tail': 0.0}) == {'left_elbow': 1.5}
    assert sup.filter.goal['left_elbow'] == 1.5


def test_goals_on_the_bus_under_a_threaded_flood_and_jitter(bus_rig, rng):
    """Two publisher threads flood commands while the control loop runs with jitter."""
    import threading
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config.replace(watchdog_s=600.0))
    sup.start()
    stop = threading.Event()

    def publisher(sign):
        local = np.random.default_rng(int(sign > 0))
        while not stop.is_set():
            sup.command({n: sign * float(local.uniform(0.5, 3.0)) for n in config.names})

    threads = [threading.Thread(target=publisher, args=(s,), daemon=True) for s in (1, -1)]
    for t in threads:
        t.start()
    try:
        for _ in range(60):
            time.sleep(float(rng.choice([0.0, 0.005, config.command_period_s])))
            sup.step()
    finally:
        stop.set()
        for t in threads:
            t.join()
    for j in config.joints:
        log = np.array(emu.servos[j.dxl_id].goal_log)
        assert len(log) >= 60
        tpr = j.info.ticks_per_rad
        steps = np.abs(np.diff(log)) / tpr
        assert steps.max() <= j.max_velocity * config.command_period_s + 1.5 / tpr


# -- torque off reaches every servo ----------------------------------------------------------
def test_torque_off_reaches_servos_marked_missing(bus_rig):
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config.replace(watchdog_s=600.0))
    sup.start()
    for dxl_id in range(1, 7):
        emu.mute(dxl_id)                   # the bus times out: they are marked missing
    assert len(sup.step().missing) == 6
    for dxl_id in range(1, 7):
        emu.mute(dxl_id, False)            # it recovers; the driver still has them missing
    assert all(emu.torque(j.dxl_id) for j in config.joints)
    sup.shutdown()
    assert sup.mode == 'relaxed'
    assert not any(emu.torque(j.dxl_id) for j in config.joints)


def test_torque_off_names_the_servos_it_could_not_confirm(bus_rig, caplog):
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config.replace(watchdog_s=600.0))
    sup.start()
    emu.mute(2)                            # hears (the torque goes off) but never confirms
    emu.vanish(7)                          # hears nothing: its torque stays on
    with pytest.raises(DynamixelError, match=r'torque off not confirmed for '
                       r'left_shoulder_roll \(ID 2\), right_shoulder_yaw \(ID 7\)'):
        sup.shutdown()
    assert 'torque off: torque off not confirmed' in caplog.text
    assert [emu.torque(j.dxl_id) for j in config.joints] == [False] * 6 + [True, False]


def test_torque_off_is_retried_until_confirmed(bus_rig):
    emu, arm, config = bus_rig
    arm.set_torque(True)
    emu.corrupt_next_reply(3)              # the first confirmation of ID 3 is lost
    emu.corrupt_next_reply(5)
    arm.set_torque(False)
    assert not any(emu.torque(j.dxl_id) for j in config.joints)


# -- the servos' own bus watchdog ------------------------------------------------------------
def test_a_fired_bus_watchdog_is_cleared_and_followed_from_where_it_stopped():
    config = load_config(YAML, latency_timer_ms=100.0, reping_period_s=1e9, watchdog_s=600.0)
    clock = FakeClock()
    with Emulator(servos_from_config(config), time_scale=None) as emu:
        with DynamixelArm(config.replace(port=emu.device)) as arm:
            sup = ArmSupervisor(arm, config, clock=clock, sleep=clock.sleep)
            sup.start()
            sup.command({'left_elbow': 2.2})
            period = config.command_period_s
            for _ in range(10):
                clock.sleep(period)
                emu.advance(period)
                sup.step()
            emu.advance(1.0)               # the controller stalls: every servo stops
            assert all(emu.watchdog_tripped(j.dxl_id) for j in config.joints)
            stopped = emu.read_field(4, 'present_position')
            n_goals = len(emu.servos[4].goal_log)
            clock.sleep(period)
            state = sup.step()             # sees it, clears it, resumes from the measured pose
            assert state.watchdog_tripped == config.names
            assert not any(emu.watchdog_tripped(j.dxl_id) for j in config.joints)
            for _ in range(10):
                clock.sleep(period)
                emu.advance(period)
                sup.step()
    elbow = config.joint('left_elbow')
    after = [stopped] + emu.servos[4].goal_log[n_goals:]
    steps = np.abs(np.diff(after)) / elbow.info.ticks_per_rad
    assert len(after) > 5
    assert steps.max() <= elbow.max_velocity * period + 1.5 / 651


SIGKILL_SCRIPT = SIGINT_SCRIPT.replace("sup.command({'left_elbow': 0.9, "
                                       "'right_shoulder_pitch': -0.5})",
                                       "sup.command({'left_elbow': 2.2, "
                                       "'right_shoulder_pitch': -0.9})")


def _kill_the_host_on_its_way(tmp_path: pathlib.Path, yaml_file: pathlib.Path,
                              emu: Emulator) -> None:
    """Run SIGKILL_SCRIPT's host on ``emu`` and SIGKILL it mid-move (servo 4 has had 5 goals).

    The host gets no chance to stop or relax the arm: what follows is the servos' own doing.
    """
    proc = _start_host(tmp_path, SIGKILL_SCRIPT, yaml_file, emu)
    try:
        assert proc.stdout.readline().strip() == 'running'
        deadline = time.monotonic() + 60.0        # a liveness bound, not a timing window
        while len(emu.servos[4].goal_log) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert len(emu.servos[4].goal_log) >= 5               # it is on its way
    finally:
        proc.kill()
        proc.communicate()


def test_a_killed_process_stops_the_arm(tmp_path, monkeypatch):
    import dynamixel_sdk as sdk
    config = load_config(YAML, latency_timer_ms=100.0)
    with Emulator(servos_from_config(config), time_scale=1.0) as emu:
        _kill_the_host_on_its_way(tmp_path, YAML, emu)
        deadline = time.monotonic() + 60.0        # a liveness bound, not a timing window
        while not all(emu.watchdog_tripped(j.dxl_id) for j in config.joints):
            assert time.monotonic() < deadline, 'the bus watchdogs did not fire'
            time.sleep(0.02)
        stopped = emu.read_field(4, 'present_position')
        assert emu.read_field(4, 'goal_position') == stopped  # stopped where it was
        assert emu.torque(4)                                   # (holding: torque stays on)
        monkeypatch.setattr(sdk.port_handler, 'LATENCY_TIMER', 100)
        port = sdk.PortHandler(emu.device)                     # a stray writer is refused
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        try:
            assert ph.write4ByteTxRx(port, 4, 116, stopped + 200) == (sdk.COMM_SUCCESS,
                                                                      0x04)  # Data Range
        finally:
            port.closePort()
        time.sleep(0.1)
        assert emu.read_field(4, 'present_position') == stopped
        elbow = config.joint('left_elbow')
        with DynamixelArm(config.replace(port=emu.device)) as arm:   # a restart clears it
            assert not any(emu.watchdog_tripped(j.dxl_id) for j in config.joints)
            arm.set_torque(True)
            arm.write_positions({'left_elbow': 1.0})
            arm.ping('left_elbow')
            assert emu.read_field(4, 'goal_position') == rad_to_tick(elbow, 1.0)


# -- Protocol 1.0: no bus watchdog, and what stands in for it ------------------------------
def test_an_arm_says_whether_it_has_a_bus_watchdog(bus_rig):
    emu, arm, config = bus_rig
    if config.protocol == 2.0:
        assert arm.bus_watchdog_s == pytest.approx(0.2)
        return
    assert arm.bus_watchdog_s is None
    assert not any(ct.has_field(s.family, 'bus_watchdog') for s in emu.servos.values())
    arm.set_torque(True)
    arm.clear_bus_watchdog(config.names)         # nothing to clear, nothing lost
    assert not arm.missing and arm.read_state().watchdog_tripped == ()


def test_an_exception_in_the_control_loop_still_relaxes_the_arm(bus_rig):
    emu, arm, config = bus_rig
    sup = ArmSupervisor(arm, config.replace(watchdog_s=600.0))
    sup.start()
    sup.command({'left_elbow': 0.5})
    step, calls = sup.step, []

    def failing_step():
        calls.append(None)
        if len(calls) == 5:
            raise RuntimeError('a bug in the loop')
        return step()
    sup.step = failing_step
    with pytest.raises(RuntimeError, match='a bug in the loop'):
        sup.run(handle_signals=False)
    assert sup.mode == 'relaxed'
    assert not any(emu.torque(j.dxl_id) for j in config.joints)


def test_a_killed_protocol1_host_leaves_the_servos_holding_their_last_goal(tmp_path):
    """No bus watchdog: after SIGKILL the AX servos hold, torque on, until a host returns."""
    config = load_config(YAML_AX, latency_timer_ms=100.0)
    with Emulator(servos_from_config(config), time_scale=1.0) as emu:
        _kill_the_host_on_its_way(tmp_path, YAML_AX, emu)
        log = emu.servos[4].goal_log
        heard, last = len(log), log[-1]
        emu.advance(10.0)                          # long after: nothing stopped them
        assert all(emu.torque(j.dxl_id) for j in config.joints)
        assert len(log) == heard
        assert emu.read_field(4, 'goal_position') == last
        assert emu.read_field(4, 'present_position') == last  # it went on to it and holds
        elbow = config.joint('left_elbow')
        with DynamixelArm(config.replace(port=emu.device)) as arm:  # a new host takes over
            sup = ArmSupervisor(arm, config)
            sup.start()                            # from the measured pose, not a jump
            assert sup.filter.target['left_elbow'] == pytest.approx(
                tick_to_rad(elbow, last), abs=1.0 / elbow.info.ticks_per_rad)
            sup.shutdown()
        assert not any(emu.torque(j.dxl_id) for j in config.joints)


def test_a_servo_lost_between_two_reads_resumes_from_its_last_goal():
    """A servo lost outside the state read (here: clearing its bus watchdog) skips writes.

    The goals it did not receive must not count as commanded: back on the next re-ping, it
    steps from the last goal it heard (a target that ran on while it was away was a jump of
    two or more steps; the long fuzz run saw 1.92x under load).
    """
    config = load_config(YAML, latency_timer_ms=4.0, reping_period_s=0.01, watchdog_s=600.0)
    clock = FakeClock()
    period = config.command_period_s
    with Emulator(servos_from_config(config), time_scale=None) as emu:
        with DynamixelArm(config.replace(port=emu.device)) as arm:
            sup = ArmSupervisor(arm, config, clock=clock, sleep=clock.sleep)
            sup.start()
            sup.command({'left_elbow': 2.2})

            def period_step():
                clock.sleep(period)
                emu.advance(period)
                return sup.step()
            for _ in range(5):
                period_step()
            emu.mute(4)                    # hears and obeys, never answers
            arm.clear_bus_watchdog(['left_elbow'])
            emu.mute(4, False)
            assert 'left_elbow' in arm.missing
            heard = len(emu.servos[4].goal_log)
            for _ in range(50):            # skipped by the write; back on a re-ping (a
                period_step()              # loaded host may miss one reply: next period)
                if 'left_elbow' not in arm.missing:
                    break
            assert 'left_elbow' not in arm.missing
            assert len(emu.servos[4].goal_log) == heard
            for _ in range(5):
                period_step()
    elbow = config.joint('left_elbow')
    steps = np.abs(np.diff(emu.servos[4].goal_log)) / elbow.info.ticks_per_rad
    assert len(emu.servos[4].goal_log) > heard + 3
    assert steps.max() <= elbow.max_velocity * period + 1.5 / elbow.info.ticks_per_rad
