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

"""A Dynamixel bus emulator behind a pseudo-terminal, speaking Protocol 2.0 and 1.0.

:class:`Emulator` opens a pty pair (``os.openpty``, slave in raw mode), and a thread answers
instruction packets written to the slave device (``/dev/pts/N``) exactly as a chain of servos
would. Each servo speaks the protocol of its firmware (:data:`~.control_table.PROTOCOL`) and
ignores packets of the other, as on a real bus; the stream is split into packets of either
framing (a 2.0 header FF FF FD 00 never starts a valid 1.0 packet).

Protocol 2.0 servos answer PING, READ, WRITE, REG_WRITE/ACTION, SYNC_READ, SYNC_WRITE,
BULK_READ, REBOOT and FACTORY_RESET, with status packets carrying the error code (and the
alert bit 0x80 while a hardware error is set). Protocol 1.0 servos (AX, MX(1.0)) answer PING,
READ, WRITE, REG_WRITE/ACTION, RESET and SYNC_WRITE (BULK_READ: MX(1.0) only; no SYNC_READ,
no REBOOT: an unknown instruction gets the Instruction Error bit), with the 1.0 error bits:
Angle Limit for a goal outside the CW/CCW limits, Range for a read-only address, Checksum,
and the alarms (input voltage, overheating, overload) in every status packet while they
last; an alarm in Shutdown (18) makes Torque Limit 0 (no output), as the e-manual says, and
a torque-on write clears the emulated alarms. Their EEPROM is writable with the torque on
(only Lock (47) would lock it). Each servo keeps its control table as bytes (:mod:`control_table`
layout), refuses EEPROM writes while its torque is on, refuses goals outside its position
limits (data limit error) and moves its present position toward the goal at the profile
velocity on a simulated clock (``time_scale`` times faster than real time, or advanced by
hand). Faults for tests: a servo that vanishes and comes back, one that hears but never
answers (muted), a corrupted CRC on the next reply, a reply delay, injected hardware-error
bits.

The Bus Watchdog (98) of X and MX(2.0) servos works as the ROBOTIS e-manual describes: set
to 1..127 (units of 20 ms) while the torque is on, a servo that hears no instruction packet
(its own ID or broadcast, with a good CRC) for that long stops where it is, reads -1 (0xFF),
and answers every Goal Position write with a Data Range Error until 0 is written to it. Its
time is the simulated clock with a manual clock, else real time (``time_scale`` speeds up
motion, not the bus).
"""

from __future__ import annotations

import argparse
import logging
import os
import select
import signal
import threading
import time
import tty
from typing import Mapping, Optional, Union

from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.dynamixel import protocol as p
from gesture_synth.robot.dynamixel import protocol1 as p1
from gesture_synth.errors import DynamixelError, ParameterError

logger = logging.getLogger(__name__)

FIRMWARE_VERSION = 45

# the error byte of each kind of refusal, per protocol
ERRORS = {2.0: {'access': p.ERR_ACCESS, 'range': p.ERR_DATA_RANGE, 'limit': p.ERR_DATA_LIMIT,
                'length': p.ERR_DATA_LENGTH, 'instruction': p.ERR_INSTRUCTION,
                'crc': p.ERR_CRC},
          1.0: {'access': p1.ERRBIT_RANGE, 'range': p1.ERRBIT_RANGE, 'limit': p1.ERRBIT_ANGLE,
                'length': p1.ERRBIT_INSTRUCTION, 'instruction': p1.ERRBIT_INSTRUCTION,
                'crc': p1.ERRBIT_CHECKSUM}}

# factory values that differ per family: baud rate, temperature limit, max and min voltage
# limit (0.1 V), shutdown bits, present voltage (0.1 V)
FACTORY = {'X': (3, 80, 160, 95, 52, 120), 'MX2': (3, 80, 160, 95, 52, 120),
           'XL320': (3, 65, 90, 60, 3, 74),
           'AX': (1, 70, 140, 60, 0x24, 120), 'MX1': (34, 80, 160, 60, 0x24, 120)}


class SimClock:
    """Simulated time in seconds: real time times ``scale``, or manual if ``scale`` is None."""

    def __init__(self, scale: Optional[float] = 1.0):
        self.scale = scale
        self._t0 = time.monotonic()
        self._manual = 0.0
        self._lock = threading.Lock()

    def now(self) -> float:
        """Return the simulated time (s)."""
        with self._lock:
            if self.scale is None:
                return self._manual
            return (time.monotonic() - self._t0) * self.scale + self._manual

    def advance(self, dt: float) -> None:
        """Move the simulated time on by ``dt`` seconds (both modes)."""
        with self._lock:
            self._manual += float(dt)

    def wall(self) -> float:
        """Return the bus time (s): the manual time, or real time plus what was advanced."""
        with self._lock:
            if self.scale is None:
                return self._manual
            return time.monotonic() - self._t0 + self._manual

    def sim_at(self, wall: float) -> float:
        """Return the simulated time (s) at bus time ``wall`` (see :meth:`wall`)."""
        with self._lock:
            if self.scale is None:
                return wall
            return (wall - self._manual) * self.scale + self._manual


class Servo:
    """One emulated servo: control table bytes, motion and torque semantics."""

    def __init__(self, dxl_id: int, model: ct.ModelInfo, clock: SimClock):
        self.dxl_id = dxl_id
        self.model = model
        self.family = model.family
        self.protocol = ct.PROTOCOL[model.family]
        self.errors = ERRORS[self.protocol]
        self.alarm = 0          # Protocol 1.0: the alarm bits (no Hardware Error Status)
        self.clock = clock
        self.present = False
        self.goal_log = []
        self.pending = None
        self.factory_reset()
        self.present = True

    # -- table access --------------------------------------------------------------------
    def get(self, name: str) -> int:
        """Return field ``name`` as an unsigned integer (after a motion update)."""
        addr, size = ct.field(self.family, name)
        self.update()
        return int.from_bytes(self.table[addr:addr + size], 'little')

    def raw(self, name: str) -> int:
        """Return field ``name`` as stored, without a motion update."""
        addr, size = ct.field(self.family, name)
        return int.from_bytes(self.table[addr:addr + size], 'little')

    def set(self, name: str, value: int) -> None:
        """Store field ``name`` without any access check (emulator-side)."""
        addr, size = ct.field(self.family, name)
        self.table[addr:addr + size] = (int(value) & ((1 << 8 * size) - 1)).to_bytes(size,
                                                                                     'little')

    def factory_reset(self) -> None:
        """Reset the control table to factory values (as FACTORY_RESET does)."""
        m = self.model
        self.table = bytearray(ct.TABLE_SIZE[self.family])
        self.set('model_number', m.number)
        self.set('firmware_version', FIRMWARE_VERSION)
        self.set('id', self.dxl_id)
        baud, temperature, vmax, vmin, shutdown, _ = FACTORY[self.family]
        self.set('baud_rate', baud)
        self.set('return_delay_time', 250)
        if ct.has_field(self.family, 'operating_mode'):
            self.set('operating_mode', ct.POSITION_MODE[self.family])
        self.set('temperature_limit', temperature)
        self.set('max_voltage_limit', vmax)
        self.set('min_voltage_limit', vmin)
        if ct.has_field(self.family, 'max_torque'):
            self.set('max_torque', 1023)
        if ct.has_field(self.family, 'velocity_limit'):
            self.set('velocity_limit', m.default_velocity_limit)
        self.set('max_position_limit', m.max_tick)
        self.set('min_position_limit', 0)
        self.set('status_return_level', 2)
        self.set('shutdown', shutdown)
        if ct.has_field(self.family, 'alarm_led'):
            self.set('alarm_led', shutdown)
        if ct.has_field(self.family, 'indirect_address'):
            base, _ = ct.field(self.family, 'indirect_address')
            data, _ = ct.field(self.family, 'indirect_data')
            for k in range(ct.INDIRECT_SLOTS):
                self.table[base + 2 * k:base + 2 * k + 2] = (data + k).to_bytes(2, 'little')
        self._reset_ram()

    def _reset_ram(self) -> None:
        if not hasattr(self, 'position'):
            self.position = float(self.model.center_tick)
        self.set('torque_enable', 0)
        self.alarm = 0
        if ct.has_field(self.family, 'hardware_error_status'):
            self.set('hardware_error_status', 0)
        if ct.has_field(self.family, 'torque_limit'):
            self.set('torque_limit', self.raw('max_torque'))
        self.set('goal_position', int(round(self.position)))
        self.set('present_position', int(round(self.position)))
        self.set('present_input_voltage', FACTORY[self.family][5])
        self.set('present_temperature', 35)
        if ct.has_field(self.family, 'bus_watchdog'):
            self.set('bus_watchdog', 0)
        self.velocity = 0.0
        self.last_t = self.clock.now()
        self.last_heard = self.clock.wall()

    def reboot(self) -> None:
        """Clear hardware errors and RAM, torque off (as REBOOT does)."""
        self._reset_ram()

    @property
    def torque(self) -> bool:
        """Whether torque is on."""
        addr, _ = ct.field(self.family, 'torque_enable')
        return bool(self.table[addr])

    @property
    def hardware_error(self) -> int:
        """The Hardware Error Status byte (Protocol 1.0: the alarm bits)."""
        if not ct.has_field(self.family, 'hardware_error_status'):
            return self.alarm
        addr, _ = ct.field(self.family, 'hardware_error_status')
        return self.table[addr]

    @property
    def watchdog_tripped(self) -> bool:
        """Whether the Bus Watchdog has fired (reads -1) and goal writes are refused."""
        if not ct.has_field(self.family, 'bus_watchdog'):
            return False
        addr, _ = ct.field(self.family, 'bus_watchdog')
        return self.table[addr] == ct.BUS_WATCHDOG_TRIPPED

    def heard(self) -> None:
        """Note an instruction packet for this servo (restarts the Bus Watchdog's interval)."""
        self.update()
        self.last_heard = self.clock.wall()

    def _watchdog_expiry(self) -> Optional[float]:
        """Bus time at which the Bus Watchdog fires, or None while it is off or torque off."""
        if not ct.has_field(self.family, 'bus_watchdog') or not self.torque:
            return None
        addr, _ = ct.field(self.family, 'bus_watchdog')
        units = self.table[addr]
        if not 1 <= units <= ct.BUS_WATCHDOG_MAX:
            return None
        return self.last_heard + units * ct.BUS_WATCHDOG_UNIT_S

    def inject_hardware_error(self, bits: int) -> None:
        """Set hardware-error bits; a bit in Shutdown stops the output.

        Protocol 2.0: Hardware Error Status, and the torque goes off. Protocol 1.0: the
        alarm bits of the status packets, and Torque Limit becomes 0.
        """
        addr, _ = ct.field(self.family, 'shutdown')
        if self.protocol < 2.0:
            self.update()
            self.alarm |= bits
            if bits & self.table[addr]:
                self.set('torque_limit', 0)
            return
        self.set('hardware_error_status', self.hardware_error | bits)
        if bits & self.table[addr]:
            self.set('torque_enable', 0)

    def _map(self, addr: int) -> int:
        if ct.has_field(self.family, 'indirect_data'):
            data, _ = ct.field(self.family, 'indirect_data')
            if data <= addr < data + ct.INDIRECT_SLOTS:
                base, _ = ct.field(self.family, 'indirect_address')
                k = addr - data
                return int.from_bytes(self.table[base + 2 * k:base + 2 * k + 2], 'little')
        return addr

    def read(self, addr: int, length: int) -> tuple:
        """Return ``(error, data)`` of a READ of ``length`` bytes at ``addr``."""
        if length < 1 or addr + length > len(self.table):
            return self.errors['access'], b''
        self.update()
        data = bytes(self.table[self._map(a)] for a in range(addr, addr + length))
        return self.status_error(), data

    def write(self, addr: int, data: bytes) -> int:
        """Apply a WRITE at ``addr``; return the error byte (0 if it was applied)."""
        err = self.errors
        if not data or addr + len(data) > len(self.table):
            return err['access']
        self.update()
        targets = [self._map(a) for a in range(addr, addr + len(data))]
        if any(lo <= a < hi for a in targets for lo, hi in ct.READ_ONLY[self.family]):
            return err['access'] | self._alert()
        if (self.torque and min(targets) < ct.EEPROM_END[self.family]
                and ct.EEPROM_LOCKED_BY_TORQUE[self.family]):
            return err['access'] | self._alert()
        goal, gsize = ct.field(self.family, 'goal_position')
        if ct.has_field(self.family, 'bus_watchdog'):
            dog, _ = ct.field(self.family, 'bus_watchdog')
            if dog in targets:
                value = data[targets.index(dog)]
                if value > ct.BUS_WATCHDOG_MAX or (self.watchdog_tripped and value != 0):
                    return err['range'] | self._alert()
            if goal in targets and self.watchdog_tripped:
                return err['range'] | self._alert()
        if goal in targets:
            value = int.from_bytes(bytes(data[targets.index(goal):][:gsize]), 'little',
                                   signed=True)
            lo, hi = self.get('min_position_limit'), self.get('max_position_limit')
            if not lo <= value <= hi:
                return err['limit'] | self._alert()
            self.goal_log.append(value)
        torque_addr, _ = ct.field(self.family, 'torque_enable')
        self.update()
        for a, byte in zip(targets, data):
            if a == torque_addr and byte and self.hardware_error:
                if self.protocol >= 2.0:
                    continue                # 2.0: only a REBOOT clears it
                self.alarm = 0              # 1.0 (no REBOOT): torque on again clears it
                self.set('torque_limit', self.raw('max_torque'))
            self.table[a] = byte
        if torque_addr in targets and self.torque:
            self.last_t = self.clock.now()
        return self._alert()

    def _alert(self) -> int:
        if self.protocol < 2.0:
            return self.alarm
        return p.ERR_ALERT if self.hardware_error else 0

    def status_error(self) -> int:
        """Return the error byte of a status packet with no instruction error."""
        return self._alert()

    # -- motion --------------------------------------------------------------------------
    def _speed_ticks(self) -> float:
        """Profile speed in ticks per simulated second (0 means the velocity limit)."""
        addr, size = ct.field(self.family, 'profile_velocity')
        units = int.from_bytes(self.table[addr:addr + size], 'little')
        if units == 0:
            units = self.model.default_velocity_limit
            if ct.has_field(self.family, 'velocity_limit'):
                a, s = ct.field(self.family, 'velocity_limit')
                units = int.from_bytes(self.table[a:a + s], 'little') or units
        return units * self.model.velocity_unit * self.model.ticks_per_rad

    def update(self) -> None:
        """Move the present position toward the goal for the simulated time since last call.

        If the Bus Watchdog fired meanwhile, the motion stops at the moment it fired.
        """
        expiry = self._watchdog_expiry()
        if expiry is not None and self.clock.wall() > expiry:
            self._move_until(self.clock.sim_at(expiry))
            self.set('goal_position', int(round(self.position)))
            self.set('bus_watchdog', ct.BUS_WATCHDOG_TRIPPED)
            logger.info('servo %d: bus watchdog fired: stopped, goals refused until cleared',
                        self.dxl_id)
        self._move_until(self.clock.now())

    def _move_until(self, now: float) -> None:
        dt, self.last_t = max(0.0, now - self.last_t), max(now, self.last_t)
        addr, size = ct.field(self.family, 'goal_position')
        goal = int.from_bytes(self.table[addr:addr + size], 'little', signed=True)
        error = goal - self.position
        output = not ct.has_field(self.family, 'torque_limit') or self.table[
            ct.field(self.family, 'torque_limit')[0]:][:2] != b'\x00\x00'
        if self.torque and output and error != 0.0 and dt > 0.0:
            speed = self._speed_ticks()
            step = min(abs(error), speed * dt)
            self.position += step if error > 0 else -step
            arrived = step == abs(error)
            self.velocity = 0.0 if arrived else speed * (1 if error > 0 else -1)
        elif not self.torque or error == 0.0:
            self.velocity = 0.0             # (no time passed: the velocity is what it was)
        moving = self.torque and abs(goal - self.position) > 0.5
        vel_units = int(round(self.velocity / (self.model.ticks_per_rad
                                               * self.model.velocity_unit)))
        if self.family in ct.STATE_READ:    # XL-320, 1.0: bit 10 the direction
            vel_units = abs(vel_units) | (1024 if vel_units < 0 else 0)
        self.set('present_position', int(round(self.position)))
        self.set('present_velocity', vel_units)
        self.set('present_current', 40 if moving else 5)
        self.set('moving', int(moving))


class BusParser:
    """Incremental decoder of a byte stream that carries Protocol 2.0 and 1.0 packets.

    Every packet starts at FF FF; FF FF FD 00 is a 2.0 header (:func:`.protocol1.is_protocol2`),
    anything else a 1.0 one. Bytes before a header are skipped.
    """

    def __init__(self):
        self._buf = bytearray()

    def feed(self, data: bytes) -> list:
        """Add received bytes; return every complete packet found (``Packet.version`` set)."""
        buf = self._buf
        buf.extend(data)
        packets = []
        while True:
            start = buf.find(p1.HEADER)
            if start < 0:
                del buf[:-1 if buf.endswith(b'\xff') else len(buf)]
                return packets
            del buf[:start]
            if len(buf) < 4:
                return packets
            size = len(buf)
            take = p.next_packet if p1.is_protocol2(buf) else p1.next_packet
            packet = take(buf)
            if packet is not None:
                packets.append(packet)
            elif len(buf) == size:          # incomplete: wait for more bytes
                return packets


ServoSpec = Union[str, int, ct.ModelInfo]


def _model(spec: ServoSpec) -> ct.ModelInfo:
    if isinstance(spec, ct.ModelInfo):
        return spec
    if isinstance(spec, int):
        return ct.model_by_number(spec)
    return ct.model_by_name(spec)


class Emulator:
    """A chain of emulated Protocol 2.0 servos served on a pseudo-terminal.

    Parameters
    ----------
    servos : dict
        ID (0..252) -> model name (``'XM430-W350'``), model number or :class:`ModelInfo`.
    time_scale : float or None
        Simulated seconds per real second (motion); None for a manual clock (:meth:`advance`).
    reply_delay_s : float
        Real time waited before every reply (a slow bus).
    """

    def __init__(self, servos: Mapping[int, ServoSpec], *, time_scale: Optional[float] = 1.0,
                 reply_delay_s: float = 0.0):
        if not servos:
            raise ParameterError('Emulator needs at least one servo, e.g. {1: "XM430-W350"}')
        for dxl_id in servos:
            if not 0 <= int(dxl_id) <= 252:
                raise ParameterError(f'servo ID {dxl_id} is out of 0..252')
        self.clock = SimClock(time_scale)
        self.servos = {int(i): Servo(int(i), _model(m), self.clock) for i, m in servos.items()}
        self.reply_delay_s = float(reply_delay_s)
        self.packets_seen = 0
        self._corrupt = set()
        self._muted = set()
        self._lock = threading.RLock()
        self._thread = None
        self._stop = threading.Event()
        self._master = self._slave = None
        self.device = None

    # -- life cycle ----------------------------------------------------------------------
    def start(self) -> str:
        """Open the pty, start serving in a thread, and return the device path."""
        if self._thread is not None:
            return self.device
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name='dxl-emulator', daemon=True)
        self._thread.start()
        logger.info('Dynamixel emulator serving %d servo(s) on %s', len(self.servos),
                    self.device)
        return self.device

    def stop(self) -> None:
        """Stop serving and close the pty."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._thread = None
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self._master = self._slave = None

    def __enter__(self) -> 'Emulator':
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- fault injection and inspection --------------------------------------------------
    def vanish(self, dxl_id: int) -> None:
        """Make servo ``dxl_id`` stop answering (unplugged)."""
        with self._lock:
            self.servos[dxl_id].present = False

    def reappear(self, dxl_id: int) -> None:
        """Make a vanished servo answer again (plugged back in: torque off, as after power-up)."""
        with self._lock:
            servo = self.servos[dxl_id]
            if not servo.present:
                servo.reboot()
            servo.present = True

    def mute(self, dxl_id: int, muted: bool = True) -> None:
        """Make servo ``dxl_id`` hear and obey every packet but never answer (or answer again)."""
        with self._lock:
            (self._muted.add if muted else self._muted.discard)(dxl_id)

    def corrupt_next_reply(self, dxl_id: Optional[int] = None) -> None:
        """Send the next status packet (of ``dxl_id``, or of any servo) with a wrong CRC."""
        with self._lock:
            self._corrupt.add(dxl_id)

    def inject_hardware_error(self, dxl_id: int, bits: int) -> None:
        """Set Hardware Error Status bits of a servo (see :data:`HARDWARE_ERROR_BITS`)."""
        with self._lock:
            self.servos[dxl_id].inject_hardware_error(bits)

    def advance(self, dt: float) -> None:
        """Move the simulated clock on by ``dt`` seconds."""
        self.clock.advance(dt)

    def torque(self, dxl_id: int) -> bool:
        """Whether servo ``dxl_id`` has its torque on."""
        with self._lock:
            return self.servos[dxl_id].torque

    def watchdog_tripped(self, dxl_id: int) -> bool:
        """Whether servo ``dxl_id``'s Bus Watchdog has fired (goal writes refused)."""
        with self._lock:
            servo = self.servos[dxl_id]
            servo.update()
            return servo.watchdog_tripped

    def read_field(self, dxl_id: int, name: str) -> int:
        """Return a control-table field of a servo (unsigned)."""
        with self._lock:
            return self.servos[dxl_id].get(name)

    # -- serving -------------------------------------------------------------------------
    def _serve(self) -> None:
        parser = BusParser()
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self._master, 4096)
            except OSError:
                break
            for packet in parser.feed(data):
                with self._lock:
                    self.packets_seen += 1
                    replies = self.handle(packet)
                if replies:
                    if self.reply_delay_s > 0:
                        time.sleep(self.reply_delay_s)
                    self._write(b''.join(replies))

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view and not self._stop.is_set():
            try:
                n = os.write(self._master, view)
            except BlockingIOError:  # nobody reads the slave: wait, or drop on stop
                time.sleep(0.0005)
                continue
            except OSError:
                return
            view = view[n:]

    def _status(self, servo: Servo, error: int, params: bytes = b'') -> bytes:
        encode = p.encode_status if servo.protocol >= 2.0 else p1.encode_status
        frame = bytearray(encode(servo.dxl_id, error, params))
        for key in (servo.dxl_id, None):
            if key in self._corrupt:
                self._corrupt.discard(key)
                frame[-1] ^= 0xFF
                break
        return bytes(frame)

    def _live(self, dxl_id: int, version: Optional[float] = None) -> Optional[Servo]:
        servo = self.servos.get(dxl_id)
        if servo is None or not servo.present or (version is not None
                                                  and servo.protocol != version):
            return None
        return servo

    def handle(self, packet: p.Packet) -> list:
        """Return the status packets (wire bytes) that the bus sends in answer to ``packet``.

        Only the servos that speak the packet's protocol hear it.
        """
        inst, prm, version = packet.instruction, packet.params, packet.version
        if packet.crc_ok:
            for servo in self.servos.values():
                if (servo.present and servo.protocol == version
                        and packet.dxl_id in (servo.dxl_id, p.BROADCAST_ID)):
                    servo.heard()
        if packet.dxl_id == p.BROADCAST_ID:
            if not packet.crc_ok:
                return []
            if version < 2.0:
                return self._broadcast1(inst, prm)
            return self._broadcast(inst, prm)
        servo = self._live(packet.dxl_id, version)
        if servo is None or servo.dxl_id in self._muted:
            return []
        if not packet.crc_ok:
            return [self._status(servo, servo.errors['crc'])]
        level = servo.get('status_return_level')
        unicast = self._unicast if version >= 2.0 else self._unicast1
        error, params = unicast(servo, inst, prm)
        if error is None or (level == 0 and inst != p.INST_PING) or (
                level == 1 and inst not in (p.INST_PING, p.INST_READ)):
            return []
        return [self._status(servo, error, params)]

    def _unicast(self, servo: Servo, inst: int, prm: bytes) -> tuple:
        if inst == p.INST_PING:
            return servo.status_error(), (servo.model.number.to_bytes(2, 'little')
                                          + bytes([FIRMWARE_VERSION]))
        if inst == p.INST_READ:
            if len(prm) != 4:
                return p.ERR_DATA_LENGTH, b''
            addr, length = int.from_bytes(prm[:2], 'little'), int.from_bytes(prm[2:], 'little')
            return servo.read(addr, length)
        if inst == p.INST_WRITE:
            if len(prm) < 3:
                return p.ERR_DATA_LENGTH, b''
            return servo.write(int.from_bytes(prm[:2], 'little'), prm[2:]), b''
        if inst == p.INST_REG_WRITE:
            if len(prm) < 3:
                return p.ERR_DATA_LENGTH, b''
            servo.pending = (int.from_bytes(prm[:2], 'little'), bytes(prm[2:]))
            return servo.status_error(), b''
        if inst == p.INST_ACTION:
            self._action(servo)
            return servo.status_error(), b''
        if inst == p.INST_REBOOT:
            servo.reboot()
            return 0, b''
        if inst == p.INST_FACTORY_RESET:
            if servo.torque:
                return p.ERR_ACCESS, b''
            servo.factory_reset()
            return 0, b''
        return p.ERR_INSTRUCTION, b''

    @staticmethod
    def _unicast1(servo: Servo, inst: int, prm: bytes) -> tuple:
        """Answer one Protocol 1.0 instruction: ``(error bits, data)``, or None: no reply."""
        bad = p1.ERRBIT_INSTRUCTION | servo.status_error()
        if inst == p1.INST_PING:
            return servo.status_error(), b''
        if inst == p1.INST_READ:
            if len(prm) != 2:
                return bad, b''
            return servo.read(prm[0], prm[1])
        if inst in (p1.INST_WRITE, p1.INST_REG_WRITE):
            if len(prm) < 2:
                return bad, b''
            if inst == p1.INST_REG_WRITE:
                servo.pending = (prm[0], bytes(prm[1:]))
                return servo.status_error(), b''
            return servo.write(prm[0], prm[1:]), b''
        if inst == p1.INST_ACTION:
            if servo.pending is None:
                return bad, b''
            Emulator._action(servo)
            return servo.status_error(), b''
        if inst == p1.INST_RESET:
            servo.factory_reset()
            return 0, b''
        return bad, b''                     # SYNC_READ, REBOOT, ...: not in Protocol 1.0

    def _broadcast1(self, inst: int, prm: bytes) -> list:
        """Apply a Protocol 1.0 broadcast; only BULK_READ (MX) is answered."""
        live = [s for i, s in sorted(self.servos.items()) if self._live(i, 1.0) is not None]
        if inst == p1.INST_ACTION:
            for servo in live:
                self._action(servo)
        elif inst == p1.INST_WRITE and len(prm) >= 2:
            for servo in live:
                servo.write(prm[0], prm[1:])
        elif inst == p1.INST_SYNC_WRITE and len(prm) >= 2 and prm[1] > 0:
            addr, step = prm[0], prm[1] + 1
            block = prm[2:]
            for k in range(0, len(block) - step + 1, step):
                servo = self._live(block[k], 1.0)
                if servo is not None:
                    servo.write(addr, block[k + 1:k + step])
        elif inst == p1.INST_BULK_READ and len(prm) % 3 == 1:
            replies = []                    # 0x00, then (length, ID, address) per servo
            for k in range(1, len(prm), 3):
                length, dxl_id, addr = prm[k], prm[k + 1], prm[k + 2]
                servo = self._live(dxl_id, 1.0)
                if servo is None or dxl_id in self._muted or servo.family != 'MX1':
                    break
                error, data = servo.read(addr, length)
                replies.append(self._status(servo, error, data))
            return replies
        return []

    @staticmethod
    def _action(servo: Servo) -> None:
        if servo.pending is not None:
            servo.write(*servo.pending)
            servo.pending = None

    def _broadcast(self, inst: int, prm: bytes) -> list:
        replies = []
        if inst == p.INST_PING:
            for dxl_id in sorted(self.servos):
                servo = self._live(dxl_id, 2.0)
                if servo is not None and dxl_id not in self._muted:
                    error, params = self._unicast(servo, inst, prm)
                    replies.append(self._status(servo, error, params))
        elif inst == p.INST_ACTION:
            for servo in self.servos.values():
                if servo.present and servo.protocol == 2.0:
                    self._action(servo)
        elif inst == p.INST_WRITE and len(prm) >= 3:
            for servo in self.servos.values():
                if servo.present and servo.protocol == 2.0:
                    servo.write(int.from_bytes(prm[:2], 'little'), prm[2:])
        elif inst in (p.INST_SYNC_WRITE, p.INST_SYNC_READ) and len(prm) >= 4:
            addr, length = int.from_bytes(prm[:2], 'little'), int.from_bytes(prm[2:4], 'little')
            if inst == p.INST_SYNC_WRITE:
                self._sync_write(addr, length, prm[4:])
            else:
                replies = self._chain([(i, addr, length) for i in prm[4:]], inst)
        elif inst == p.INST_BULK_READ and len(prm) % 5 == 0:
            items = [(prm[k], int.from_bytes(prm[k + 1:k + 3], 'little'),
                      int.from_bytes(prm[k + 3:k + 5], 'little')) for k in range(0, len(prm), 5)]
            replies = self._chain(items, inst)
        return replies

    def _sync_write(self, addr: int, length: int, block: bytes) -> None:
        step = length + 1
        for k in range(0, len(block) - step + 1, step):
            servo = self._live(block[k], 2.0)
            if servo is not None:
                servo.write(addr, block[k + 1:k + step])

    def _chain(self, items: list, inst: int) -> list:
        """Answer a SYNC_READ/BULK_READ: each servo in turn; a silent one stops the chain.

        The XL-320 does not answer SYNC_READ.
        """
        replies = []
        for dxl_id, addr, length in items:
            servo = self._live(dxl_id, 2.0)
            no_sync = servo is not None and not ct.supports_sync_read(servo.family)
            if servo is None or dxl_id in self._muted or (inst == p.INST_SYNC_READ
                                                          and no_sync):
                break
            error, data = servo.read(addr, length)
            replies.append(self._status(servo, error, data))
        return replies


def servos_from_config(config) -> dict:
    """Return ``{id: model}`` of every joint of an :class:`~.config.ArmConfig`."""
    return {j.dxl_id: j.model for j in config.joints}


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``gesture-synth dxl-emulator``."""
    parser = argparse.ArgumentParser(prog='gesture-synth dxl-emulator',
                                     description='Serve emulated Dynamixel servos on a pty.')
    parser.add_argument('--config', default='config/dynamixel.yaml',
                        help='the ROS 2 parameter file naming the joints (id, model)')
    parser.add_argument('--time-scale', type=float, default=1.0,
                        help='simulated seconds per real second of servo motion')
    return parser


def main_emulator(args: Optional[argparse.Namespace] = None) -> int:
    """Serve the servos of ``args.config`` on a pty: print the device path, run until Ctrl-C.

    Stops on SIGINT or SIGTERM and returns 0.
    """
    from gesture_synth.robot.dynamixel.config import load_config

    args = build_parser().parse_args([]) if args is None else args
    config = load_config(args.config)
    emulator = Emulator(servos_from_config(config), time_scale=args.time_scale)
    stop = threading.Event()
    old = {sig: signal.signal(sig, lambda *_: stop.set())
           for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        print(emulator.start(), flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        emulator.stop()
        for sig, handler in old.items():
            signal.signal(sig, handler)
    return 0


def main(argv: Optional[list] = None) -> int:
    """Run :func:`main_emulator` with command-line ``argv`` (``python -m ...emulator``)."""
    try:
        return main_emulator(build_parser().parse_args(argv))
    except DynamixelError as exc:
        print(f'error: {exc}')
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
