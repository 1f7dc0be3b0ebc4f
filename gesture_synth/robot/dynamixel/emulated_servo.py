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

"""One emulated Dynamixel servo: its control table, its motion, its protocol's errors.

A :class:`Servo` keeps its control table as bytes (:mod:`.control_table` layout) and applies
READ and WRITE as the servo's firmware would; :mod:`.emulator` puts a chain of them on a
pty. It refuses writes to read-only fields, EEPROM writes while its torque is on (Protocol
2.0; a Protocol 1.0 servo's EEPROM is writable with the torque on, only Lock (47) would lock
it) and goals outside its position limits (2.0: Data Limit Error; 1.0: the Angle Limit
bit), and moves its present position toward the goal at the profile velocity (1.0: Moving
Speed) on a simulated clock (:class:`SimClock`: ``time_scale`` times faster than real
time, or advanced by hand).

Hardware errors: Protocol 2.0 keeps them in Hardware Error Status, sets the alert bit of
every status packet, and a bit in Shutdown turns the torque off until a REBOOT. Protocol 1.0
has neither register nor REBOOT: the alarm bits (input voltage, overheating, overload) are
in every status packet's error byte while they last, a bit in Shutdown (18) makes Torque
Limit 0 (no output), as the ROBOTIS e-manual says, and a torque-on write clears the
emulated alarms (the emulator's stand-in for "the cause went away").

The Bus Watchdog (98) of X and MX(2.0) servos works as the ROBOTIS e-manual describes: set
to 1..127 (units of 20 ms) while the torque is on, a servo that hears no instruction packet
(its own ID or broadcast, with a good CRC) for that long stops where it is, reads -1 (0xFF),
and answers every Goal Position write with a Data Range Error until 0 is written to it. Its
time is the simulated clock with a manual clock, else real time (``time_scale`` speeds up
motion, not the bus). Protocol 1.0 servos have none.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Optional

from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.dynamixel import protocol as p
from gesture_synth.robot.dynamixel import protocol1 as p1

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
