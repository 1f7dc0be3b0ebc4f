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

"""The emulator against the real dynamixel-sdk over a pseudo-terminal."""

import os
import signal
import subprocess
import sys
import time
from typing import Iterator

import dynamixel_sdk as sdk
import pytest

from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.dynamixel import protocol as p
from gesture_synth.robot.dynamixel import protocol1 as p1
from gesture_synth.robot.dynamixel.emulator import Emulator
from gesture_synth.errors import ParameterError

SERVOS = {1: 'XM430-W350', 2: 'MX-64', 3: 'XL-320', 4: 'XL430-W250'}


def _wait(condition, timeout=2.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, 'the emulator did not get there in time'
        time.sleep(0.001)


def _sdk_bus(monkeypatch, servos: dict, protocol: float) -> Iterator[tuple]:
    """Run an emulator of ``servos`` and open its pty with the SDK at ``protocol``.

    Yields ``(emulator, port, packet handler)`` for a fixture, and closes both after it.
    """
    # the emulator shares this process (and 2 busy cores): allow 200 ms for a reply
    monkeypatch.setattr(sdk.port_handler, 'LATENCY_TIMER', 100)
    emu = Emulator(servos, time_scale=None)
    port = sdk.PortHandler(emu.start())
    assert port.openPort() and port.setBaudRate(1000000)
    yield emu, port, sdk.PacketHandler(protocol)
    port.closePort()
    emu.stop()


def _sync_write(port, ph, address: int, size: int, ticks: dict) -> None:
    """Send one SDK SYNC_WRITE of ``ticks`` ({ID: value}, ``size`` bytes each) at ``address``."""
    writer = sdk.GroupSyncWrite(port, ph, address, size)
    for dxl_id, tick in ticks.items():
        assert writer.addParam(dxl_id, list(tick.to_bytes(size, 'little')))
    assert writer.txPacket() == sdk.COMM_SUCCESS


@pytest.fixture
def bus(monkeypatch):
    yield from _sdk_bus(monkeypatch, SERVOS, 2.0)


def test_ping_returns_model_numbers(bus):
    emu, port, ph = bus
    got = {i: ph.ping(port, i)[:2] for i in (1, 2, 3, 4)}
    assert got == {1: (1020, 0), 2: (311, 0), 3: (350, 0), 4: (1060, 0)}
    assert ph.ping(port, 9)[1] == sdk.COMM_RX_TIMEOUT


def test_broadcast_ping_lists_every_servo(bus):
    emu, port, ph = bus
    found, comm = ph.broadcastPing(port)
    assert comm == sdk.COMM_SUCCESS
    assert {i: v[0] for i, v in found.items()} == {1: 1020, 2: 311, 3: 350, 4: 1060}


def test_write_read_round_trip_and_eeprom_lock(bus):
    emu, port, ph = bus
    assert ph.write4ByteTxRx(port, 1, 112, 77) == (sdk.COMM_SUCCESS, 0)
    assert ph.read4ByteTxRx(port, 1, 112) == (77, sdk.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 11, 3) == (sdk.COMM_SUCCESS, 0)  # EEPROM, torque off
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (sdk.COMM_SUCCESS, 0)
    assert emu.torque(1)
    assert ph.write1ByteTxRx(port, 1, 11, 3) == (sdk.COMM_SUCCESS, p.ERR_ACCESS)
    assert ph.read1ByteTxRx(port, 1, 2000)[2] == p.ERR_ACCESS


def test_goal_outside_the_position_limits_is_refused(bus):
    emu, port, ph = bus
    assert ph.write4ByteTxRx(port, 1, 48, 3000)[1] == 0   # max position limit
    assert ph.write4ByteTxRx(port, 1, 116, 3001)[1] == p.ERR_DATA_LIMIT
    assert emu.read_field(1, 'goal_position') == 2048
    assert ph.write4ByteTxRx(port, 1, 116, 2999)[1] == 0
    assert emu.servos[1].goal_log == [2999]


@pytest.mark.parametrize('dxl_id', [1, 3])
def test_motion_at_the_profile_velocity(bus, dxl_id):
    emu, port, ph = bus
    servo = emu.servos[dxl_id]
    fam, info = servo.family, servo.model
    pv, pv_size = ct.field(fam, 'profile_velocity')
    goal, g_size = ct.field(fam, 'goal_position')
    write = {2: ph.write2ByteTxRx, 4: ph.write4ByteTxRx}
    assert write[pv_size](port, dxl_id, pv, 50) == (0, 0)
    assert ph.write1ByteTxRx(port, dxl_id, ct.field(fam, 'torque_enable')[0], 1) == (0, 0)
    start = info.center_tick
    assert write[g_size](port, dxl_id, goal, start + 400) == (0, 0)
    emu.advance(0.25)
    speed = 50 * info.velocity_unit * info.ticks_per_rad  # ticks per second
    pos = servo.get('present_position')
    assert abs(pos - (start + 0.25 * speed)) <= 1
    assert servo.get('moving') == 1
    emu.advance(100.0)
    assert servo.get('present_position') == start + 400
    assert servo.get('moving') == 0


def test_no_motion_without_torque(bus):
    emu, port, ph = bus
    assert ph.write4ByteTxRx(port, 1, 116, 2500) == (0, 0)
    emu.advance(10.0)
    assert emu.read_field(1, 'present_position') == 2048


def test_sync_write_and_sync_read_round_trip(bus):
    emu, port, ph = bus
    _sync_write(port, ph, 116, 4, {1: 1000, 2: 3000, 4: 2100})
    reader = sdk.GroupSyncRead(port, ph, 116, 4)
    for dxl_id in (1, 2, 4):
        reader.addParam(dxl_id)
    assert reader.txRxPacket() == sdk.COMM_SUCCESS
    assert [reader.getData(i, 116, 4) for i in (1, 2, 4)] == [1000, 3000, 2100]


def test_xl320_does_not_answer_sync_read(bus):
    emu, port, ph = bus
    reader = sdk.GroupSyncRead(port, ph, 37, 2)
    reader.addParam(3)
    assert reader.txRxPacket() == sdk.COMM_RX_TIMEOUT
    assert ph.read2ByteTxRx(port, 3, 37) == (512, 0, 0)


def test_bulk_read(bus):
    emu, port, ph = bus
    reader = sdk.GroupBulkRead(port, ph)
    assert reader.addParam(1, 132, 4) and reader.addParam(3, 0, 2)
    assert reader.txRxPacket() == sdk.COMM_SUCCESS
    assert reader.getData(1, 132, 4) == 2048 and reader.getData(3, 0, 2) == 350


def test_indirect_addresses_map_to_their_targets(bus):
    emu, port, ph = bus
    assert ph.write2ByteTxRx(port, 1, 168, 132) == (0, 0)
    assert ph.write2ByteTxRx(port, 1, 170, 133) == (0, 0)
    assert ph.read2ByteTxRx(port, 1, 224) == (2048, 0, 0)


def test_reg_write_waits_for_action(bus):
    emu, port, ph = bus
    assert ph.regWriteTxRx(port, 1, 65, 1, [1]) == (0, 0)
    assert emu.read_field(1, 'led') == 0
    seen = emu.packets_seen
    assert ph.action(port, 1) == 0   # no status packet is awaited: wait for the emulator
    _wait(lambda: emu.packets_seen > seen)
    assert emu.read_field(1, 'led') == 1


def test_hardware_error_alert_and_reboot(bus):
    emu, port, ph = bus
    ph.write1ByteTxRx(port, 1, 64, 1)
    emu.inject_hardware_error(1, 0b100100)  # overheating + overload: both in Shutdown
    assert not emu.torque(1)
    value, comm, error = ph.read1ByteTxRx(port, 1, 70)
    assert (value, comm, error) == (0b100100, 0, p.ERR_ALERT)
    assert ph.write1ByteTxRx(port, 1, 64, 1)[1] == p.ERR_ALERT
    assert not emu.torque(1)
    assert ph.reboot(port, 1) == (0, 0)
    assert ph.read1ByteTxRx(port, 1, 70) == (0, 0, 0)


def test_vanish_and_reappear(bus):
    emu, port, ph = bus
    emu.vanish(2)
    assert ph.ping(port, 2)[1] == sdk.COMM_RX_TIMEOUT
    emu.reappear(2)
    assert ph.ping(port, 2)[:2] == (311, 0)


def test_corrupted_reply_then_recovery(bus):
    emu, port, ph = bus
    emu.corrupt_next_reply(1)
    assert ph.ping(port, 1)[1] == sdk.COMM_RX_CORRUPT
    assert ph.ping(port, 1)[:2] == (1020, 0)


def test_bad_instruction_crc_gets_a_crc_error(bus):
    emu, port, ph = bus
    frame = bytearray(p.encode(1, p.INST_PING))
    frame[-2] ^= 1
    port.writePort(bytes(frame))
    port.setPacketTimeout(11)
    packet, comm = ph.rxPacket(port, False)
    assert comm == 0 and packet[8] == p.ERR_CRC


def test_unknown_instruction_and_factory_reset(bus):
    emu, port, ph = bus
    port.is_using = False
    ph.write4ByteTxRx(port, 1, 112, 99)
    ph.write1ByteTxRx(port, 1, 65, 1)
    assert ph.factoryReset(port, 1, 0xFF) == (0, 0)
    assert emu.read_field(1, 'profile_velocity') == 0 and emu.read_field(1, 'led') == 0
    reply = emu.handle(p.decode(p.encode(1, 0x70)))
    assert p.decode(reply[0]).params == bytes([p.ERR_INSTRUCTION])


def test_bad_construction():
    with pytest.raises(ParameterError, match='out of 0..252'):
        Emulator({300: 'XM430-W350'})
    with pytest.raises(ParameterError, match='at least one'):
        Emulator({})


def test_cli_prints_the_device_and_stops_on_sigint():
    proc = subprocess.Popen([sys.executable, '-m', 'gesture_synth.robot.dynamixel.emulator',
                             '--config', 'config/dynamixel.yaml'], stdout=subprocess.PIPE,
                            text=True, cwd=os.path.dirname(os.path.dirname(__file__)))
    try:
        device = proc.stdout.readline().strip()
        assert device.startswith('/dev/pts/')
        port = sdk.PortHandler(device)
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        assert ph.ping(port, 8)[:2] == (1060, 0)
        port.closePort()
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=10)
        proc.stdout.close()
    assert code == 0


def test_read_only_fields_refuse_writes(bus):
    emu, port, ph = bus
    assert ph.write4ByteTxRx(port, 1, 132, 100)[1] == p.ERR_ACCESS   # present position
    assert ph.write2ByteTxRx(port, 3, 0, 1)[1] == p.ERR_ACCESS       # XL-320 model number
    assert emu.read_field(1, 'present_position') == 2048


def test_reply_delay_beyond_the_timeout_is_no_answer(monkeypatch):
    monkeypatch.setattr(sdk.port_handler, 'LATENCY_TIMER', 100)   # 202 ms to answer
    with Emulator({1: 'XM430-W350'}, reply_delay_s=0.3) as emu:
        port = sdk.PortHandler(emu.device)
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        assert ph.ping(port, 1)[1] == sdk.COMM_RX_TIMEOUT
        emu.reply_delay_s = 0.01
        time.sleep(0.35)                                          # let the late reply pass
        assert ph.ping(port, 1)[:2] == (1020, 0)
        port.closePort()


# -- Bus Watchdog (98), as the ROBOTIS e-manual describes it ---------------------------------
def _start_moving(ph, port, dxl_id=1, goal=3000, watchdog=5):
    assert ph.write4ByteTxRx(port, dxl_id, 112, 50) == (0, 0)         # profile velocity
    assert ph.write1ByteTxRx(port, dxl_id, 98, watchdog) == (0, 0)    # 5 x 20 ms = 100 ms
    assert ph.write1ByteTxRx(port, dxl_id, 64, 1) == (0, 0)           # torque on
    assert ph.write4ByteTxRx(port, dxl_id, 116, goal) == (0, 0)


def test_bus_watchdog_stops_the_servo_and_locks_its_goal(bus):
    emu, port, ph = bus
    info = emu.servos[1].model
    _start_moving(ph, port)
    emu.advance(1.0)                       # silence: it fires 0.1 s after the last packet
    speed = 50 * info.velocity_unit * info.ticks_per_rad
    stopped = ph.read4ByteTxRx(port, 1, 132)[0]
    assert abs(stopped - (2048 + 0.1 * speed)) <= 1
    assert ph.read1ByteTxRx(port, 1, 98) == (0xFF, 0, 0)              # -1: watchdog error
    assert ph.read4ByteTxRx(port, 1, 116)[0] == stopped
    assert ph.write4ByteTxRx(port, 1, 116, 2100)[1] == p.ERR_DATA_RANGE
    assert ph.write1ByteTxRx(port, 1, 98, 5)[1] == p.ERR_DATA_RANGE   # clear it first
    emu.advance(1.0)
    assert ph.read4ByteTxRx(port, 1, 132)[0] == stopped               # it stays stopped
    assert emu.torque(1)                                              # (holding)
    assert ph.write1ByteTxRx(port, 1, 98, 0) == (0, 0)                # 0 clears the error
    assert ph.write4ByteTxRx(port, 1, 116, 2100) == (0, 0)
    emu.advance(10.0)
    assert ph.read4ByteTxRx(port, 1, 132)[0] == 2100


def test_any_packet_to_the_servo_keeps_its_bus_watchdog_quiet(bus):
    emu, port, ph = bus
    _start_moving(ph, port, goal=2148)
    reader = sdk.GroupSyncRead(port, ph, 132, 4)
    assert reader.addParam(1)
    for k in range(20):                    # 2 s in all, never 100 ms without a packet
        emu.advance(0.08)
        if k % 2:
            assert ph.ping(port, 1)[1:] == (0, 0)
        else:
            assert reader.txRxPacket() == sdk.COMM_SUCCESS             # broadcast ID
    assert not emu.watchdog_tripped(1)
    assert emu.read_field(1, 'present_position') == 2148
    for k in range(5):                     # packets to another servo do not count
        emu.advance(0.08)
        assert ph.ping(port, 2)[1] == 0
    assert emu.watchdog_tripped(1)


def test_bus_watchdog_sleeps_while_torque_is_off_and_refuses_bad_values(bus):
    emu, port, ph = bus
    assert ph.write1ByteTxRx(port, 1, 98, 5) == (0, 0)
    emu.advance(5.0)
    assert ph.read1ByteTxRx(port, 1, 98)[0] == 5
    for bad in (128, 200, 0xFF):
        assert ph.write1ByteTxRx(port, 1, 98, bad)[1] == p.ERR_DATA_RANGE
    _start_moving(ph, port)
    emu.advance(1.0)
    assert emu.watchdog_tripped(1)
    assert ph.reboot(port, 1)[0] == 0                                 # a reboot clears it
    assert ph.read1ByteTxRx(port, 1, 98) == (0, 0, 0)
    assert ph.write1ByteTxRx(port, 3, 98, 5)[0] == 0                  # the XL-320 has none
    assert not emu.watchdog_tripped(3)


def test_broadcast_write_and_a_muted_servo(bus):
    emu, port, ph = bus
    for dxl_id in (1, 2, 4):
        assert ph.write1ByteTxRx(port, dxl_id, 64, 1) == (0, 0)
    emu.mute(2)
    assert ph.ping(port, 2)[1] == sdk.COMM_RX_TIMEOUT                 # hears, never answers
    assert ph.write1ByteTxOnly(port, p.BROADCAST_ID, 64, 0) == sdk.COMM_SUCCESS
    assert ph.ping(port, 1)[1] == 0                                   # (after the write)
    assert not any(emu.torque(i) for i in (1, 2, 4))
    emu.mute(2, False)
    assert ph.ping(port, 2)[:2] == (311, 0)


# -- Protocol 1.0 (AX, MX(1.0)), sharing the pty with a 2.0 servo -----------------------------
SERVOS_P1 = {1: 'AX-12A', 2: 'AX-18A', 3: 'MX-28(1.0)', 4: 'MX-64(1.0)', 9: 'XM430-W350'}


@pytest.fixture
def bus1(monkeypatch):
    yield from _sdk_bus(monkeypatch, SERVOS_P1, 1.0)


def _raw1(port, ph, frame):
    """Send a hand-made 1.0 frame; return the status packet (bytes) and the SDK's result."""
    port.writePort(frame)
    port.setPacketTimeout(6)
    packet, comm = ph.rxPacket(port)
    return bytes(packet), comm


def test_protocol1_ping_reads_the_emanual_model_numbers(bus1):
    emu, port, ph = bus1
    got = {i: ph.ping(port, i)[:2] for i in (1, 2, 3, 4)}
    assert got == {1: (12, 0), 2: (18, 0), 3: (29, 0), 4: (310, 0)}
    assert ph.ping(port, 9)[1] == sdk.COMM_RX_TIMEOUT       # a 2.0 servo ignores 1.0
    ph2 = sdk.PacketHandler(2.0)
    assert ph2.ping(port, 9)[:2] == (1020, 0)                # and answers 2.0 on one pty
    assert ph2.ping(port, 1)[1] == sdk.COMM_RX_TIMEOUT       # which AX servos ignore


def test_protocol1_addresses_of_the_ax12a(bus1):
    """The AX-12A control table (e-manual): 24 torque, 30 goal, 32 speed, 36 position."""
    emu, port, ph = bus1
    assert ph.read2ByteTxRx(port, 1, 36) == (512, 0, 0)      # centre of 0..1023
    assert ph.read2ByteTxRx(port, 1, 8) == (1023, 0, 0)      # CCW Angle Limit
    assert ph.read1ByteTxRx(port, 1, 18) == (0x24, 0, 0)     # Shutdown: heat, overload
    assert ph.write2ByteTxRx(port, 1, 32, 100) == (0, 0)
    assert ph.write1ByteTxRx(port, 1, 24, 1) == (0, 0)
    assert ph.write2ByteTxRx(port, 1, 30, 712) == (0, 0)
    emu.advance(0.5)
    speed = 100 * 0.111 / 60.0 * 1023 / 300.0 * 360.0         # ticks per second
    assert abs(ph.read2ByteTxRx(port, 1, 36)[0] - (512 + 0.5 * speed)) <= 1
    assert ph.read1ByteTxRx(port, 1, 46)[0] == 1              # moving
    assert ph.read2ByteTxRx(port, 1, 38)[0] == 100            # CCW: bit 10 clear
    emu.advance(100.0)
    assert ph.read2ByteTxRx(port, 1, 36)[0] == 712
    assert ph.write2ByteTxRx(port, 1, 30, 600) == (0, 0)
    emu.advance(0.1)
    assert ph.read2ByteTxRx(port, 1, 38)[0] == 100 | 1024     # CW: bit 10 set


def test_protocol1_eeprom_is_writable_with_torque_on_and_limits_refuse_goals(bus1):
    emu, port, ph = bus1
    assert ph.write1ByteTxRx(port, 1, 24, 1) == (0, 0)
    assert ph.write2ByteTxRx(port, 1, 8, 700) == (0, 0)       # CCW limit, torque on
    assert ph.write2ByteTxRx(port, 1, 30, 701) == (0, p1.ERRBIT_ANGLE)
    assert emu.read_field(1, 'goal_position') == 512
    assert ph.write2ByteTxRx(port, 1, 36, 5) == (0, p1.ERRBIT_RANGE)   # read-only
    assert ph.write2ByteTxRx(port, 1, 30, 700) == (0, 0)
    assert emu.servos[1].goal_log == [700]


def test_protocol1_has_no_sync_read_and_no_reboot(bus1):
    emu, port, ph = bus1
    reader = sdk.GroupSyncRead(port, ph, 36, 2)
    reader.addParam(1)
    assert reader.txRxPacket() == sdk.COMM_NOT_AVAILABLE     # the SDK says so itself
    assert ph.reboot(port, 1)[0] == sdk.COMM_NOT_AVAILABLE
    status, comm = _raw1(port, ph, p1.encode(1, 0x08))       # sent by hand: refused
    assert comm == 0 and status[4] == p1.ERRBIT_INSTRUCTION


def test_protocol1_sync_write(bus1):
    emu, port, ph = bus1
    _sync_write(port, ph, 30, 2, {1: 300, 2: 800, 3: 3000})
    seen = emu.packets_seen
    _wait(lambda: emu.packets_seen > seen or emu.read_field(3, 'goal_position') == 3000)
    assert [emu.read_field(i, 'goal_position') for i in (1, 2, 3)] == [300, 800, 3000]


def test_protocol1_checksum_error_and_alarm_bits(bus1):
    emu, port, ph = bus1
    frame = bytearray(p1.encode(1, p1.INST_PING))
    frame[-1] ^= 1
    status, comm = _raw1(port, ph, bytes(frame))
    assert comm == 0 and status[4] == p1.ERRBIT_CHECKSUM
    assert ph.write1ByteTxRx(port, 1, 24, 1) == (0, 0)
    assert ph.write2ByteTxRx(port, 1, 30, 900) == (0, 0)
    emu.inject_hardware_error(1, p1.ERRBIT_OVERLOAD)          # in Shutdown: no output
    before = ph.read2ByteTxRx(port, 1, 36)
    assert before[2] == p1.ERRBIT_OVERLOAD                    # in every status packet
    assert ph.read2ByteTxRx(port, 1, 34)[0] == 0              # Torque Limit 0
    emu.advance(10.0)
    assert ph.read2ByteTxRx(port, 1, 36)[0] == before[0]
    assert ph.write1ByteTxRx(port, 1, 24, 1) == (0, 0)        # torque on again clears it
    assert ph.read2ByteTxRx(port, 1, 36)[2] == 0
    emu.advance(10.0)
    assert ph.read2ByteTxRx(port, 1, 36)[0] == 900


def test_protocol1_bulk_read_is_mx_only(bus1):
    emu, port, ph = bus1
    frame = p1.encode(0xFE, p1.INST_BULK_READ, bytes([0, 2, 3, 36, 2, 4, 0]))
    port.writePort(frame)
    port.setPacketTimeout(20)
    assert ph.readRx(port, 3, 2) == ([0x00, 0x08], 0, 0)      # MX-28: 2048
    assert ph.readRx(port, 4, 2) == ([310 & 0xFF, 310 >> 8], 0, 0)
    frame = p1.encode(0xFE, p1.INST_BULK_READ, bytes([0, 2, 1, 36]))
    port.writePort(frame)
    port.setPacketTimeout(8)
    assert ph.readRx(port, 1, 2)[1] == sdk.COMM_RX_TIMEOUT     # an AX has no BULK_READ
