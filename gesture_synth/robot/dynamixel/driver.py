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

"""A ROS-free driver of Dynamixel servo arms over the dynamixel-sdk (Protocol 1.0 or 2.0).

:class:`DynamixelArm` is a :class:`~gesture_synth.robot.arm.ServoArm`. It owns the SDK's
``PortHandler`` and ``PacketHandler(protocol)`` (``protocol`` from the config); every bus
transaction runs under one lock, and the SDK's return codes ``(comm_result, dxl_error)`` are
turned into :class:`~gesture_synth.errors.DynamixelError` carrying the SDK's own texts
(``getTxRxResult``, ``getRxPacketError``). Angles are URDF joint angles in radians; the
conversion to ticks applies each joint's offset, direction and gear ratio (:mod:`.config`).

Goals go out in one GroupSyncWrite per address layout (SYNC_WRITE exists in both
protocols); the state comes back in one GroupSyncRead of a 15-byte indirect-address block for
X/MX(2.0) servos (position, velocity, current, voltage, temperature, hardware error, bus
watchdog) and in one READ per servo that has no SYNC_READ: the XL-320, and every Protocol 1.0
servo (the SDK's GroupSyncRead answers COMM_NOT_AVAILABLE there; 1.0's BULK_READ is MX
only, and dynamixel-sdk 4.1.0's GroupBulkRead calls the 1.0 ``bulkReadTx`` with one argument
too many: a TypeError), 8 bytes from Present Position (36) to Present Temperature (43).
Protocol 1.0 servos have no Hardware Error Status: their alarms (voltage, overheating,
overload) are the alarm bits of that READ's status packet. A servo that stops answering is
marked missing and reported in :class:`ArmState`, the others keep going, and
:meth:`DynamixelArm.reping` (called by :meth:`~DynamixelArm.read_state` every
``reping_period_s``) picks it up again.

Two guarantees do not depend on a servo being marked present: torque off goes to every
servo (one broadcast WRITE, then each one written and read back, retried) and raises an
error naming those it could not confirm; and every X/MX(2.0) servo runs its own Bus
Watchdog (``bus_watchdog_s``), so that a process that dies stops the arm within that time.

Protocol 1.0 has no bus watchdog register (:attr:`DynamixelArm.bus_watchdog_s` is None and
``bus_watchdog_s`` of the config is ignored): what stops the arm is the host's torque off on
its exit paths (:class:`~gesture_synth.robot.safety.ArmSupervisor`); a SIGKILL leaves the
servos holding their last goal, torque on. Nor has it REBOOT (:meth:`DynamixelArm.reboot`
raises): an AX/MX(1.0) alarm clears when its cause goes, or with a power cycle.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import threading
import time
from typing import Iterable, Mapping, Optional

import dynamixel_sdk as sdk

from gesture_synth.robot.arm import ArmState
from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.dynamixel.config import ArmConfig, JointConfig
from gesture_synth.errors import DynamixelError, ParameterError

__all__ = ['ArmState', 'DynamixelArm', 'rad_to_tick', 'tick_to_rad', 'velocity_to_rad_s']

logger = logging.getLogger(__name__)


def _signed(value: int, size: int) -> int:
    bits = 8 * size
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


def rad_to_tick(joint: JointConfig, q: float) -> int:
    """Return the goal tick of joint angle ``q`` (rad), clipped to the servo's range."""
    info = joint.info
    tick = info.center_tick + info.ticks_per_rad * (joint.offset
                                                    + joint.direction * joint.gear_ratio * q)
    return int(min(max(round(tick), 0), info.max_tick))


def tick_to_rad(joint: JointConfig, tick: float) -> float:
    """Return the joint angle (rad) of a position tick: the inverse of :func:`rad_to_tick`."""
    info = joint.info
    horn = (tick - info.center_tick) / info.ticks_per_rad
    return (horn - joint.offset) / (joint.direction * joint.gear_ratio)


def velocity_to_rad_s(joint: JointConfig, units: int) -> float:
    """Return the joint velocity (rad/s) of a Present Velocity value (signed units)."""
    return units * joint.info.velocity_unit / (joint.direction * joint.gear_ratio)


class _Port(sdk.PortHandler):
    """The SDK's port with the USB adapter's latency timer (ms) as a parameter.

    The SDK waits ``tx time + 2 * LATENCY_TIMER + 2`` ms for a status packet with its module
    constant LATENCY_TIMER = 16 ms (an FTDI adapter's default); a slower link (a busy
    machine, an emulator) needs more.
    """

    def __init__(self, port_name: str, latency_timer_ms: float):
        super().__init__(port_name)
        self.latency_timer_ms = float(latency_timer_ms)

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 (the SDK's name)
        """Start the reply timeout of a packet of ``packet_length`` bytes."""
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (self.tx_time_per_byte * packet_length
                               + self.latency_timer_ms * 2.0 + 2.0)


class DynamixelArm:
    """The servo bus of one or more arms, in joint-space radians.

    Parameters
    ----------
    config : ArmConfig
        Port, baud and joints (:func:`~gesture_synth.robot.dynamixel.config.load_config`).

    Examples
    --------
    >>> arm = DynamixelArm(load_config('config/dynamixel.yaml', port='/dev/pts/3'))
    >>> arm.open(); arm.set_torque(True)            # doctest: +SKIP
    >>> arm.write_positions({'left_elbow': 0.5}); arm.read_state().position  # doctest: +SKIP
    """

    def __init__(self, config: ArmConfig):
        self.config = config
        self.joints = {j.name: j for j in config.joints}
        self.port = _Port(config.port, config.latency_timer_ms)
        self.protocol = float(config.protocol)
        self.packet = sdk.PacketHandler(self.protocol)
        self.lock = threading.RLock()
        self.models = {}
        self.missing = set()
        self.torque_wanted = False
        self.errors = collections.deque(maxlen=100)
        self._last_reping = time.monotonic()
        self._sync_read = None
        self.is_open = False

    @contextlib.contextmanager
    def _bus(self):
        """Hold the bus lock for one transaction.

        The SDK's ``port.is_using`` flag is not a lock, and an exception (KeyboardInterrupt)
        inside a transaction leaves it set, after which every call answers "port is in use";
        under our lock it is always safe to clear.
        """
        with self.lock:
            self.port.is_using = False
            try:
                yield
            finally:
                self.port.is_using = False

    # -- SDK return codes ------------------------------------------------------------------
    def _check(self, comm: int, error: int, what: str, dxl_id: Optional[int] = None) -> None:
        """Raise :class:`DynamixelError` for a failed transaction, SDK text included."""
        who = '' if dxl_id is None else f' (ID {dxl_id})'
        bits = ct.STATUS_BITS[self.protocol]
        if comm != sdk.COMM_SUCCESS:
            raise DynamixelError(f'{what}{who}: {self.packet.getTxRxResult(comm)}')
        if error & bits['failed']:
            raise DynamixelError(f'{what}{who}: '
                                 f'{self.packet.getRxPacketError(error & bits["failed"])}')
        if error & bits['alarm']:
            logger.warning('%s%s: %s', what, who, self.packet.getRxPacketError(error))

    def _write(self, dxl_id: int, family: str, name: str, value: int) -> None:
        addr, size = ct.field(family, name)
        fn = {1: self.packet.write1ByteTxRx, 2: self.packet.write2ByteTxRx,
              4: self.packet.write4ByteTxRx}[size]
        with self._bus():
            comm, error = fn(self.port, dxl_id, addr, int(value) & ((1 << 8 * size) - 1))
        self._check(comm, error, f'write {name}={value}', dxl_id)

    def _read(self, dxl_id: int, family: str, name: str) -> int:
        addr, size = ct.field(family, name)
        fn = {1: self.packet.read1ByteTxRx, 2: self.packet.read2ByteTxRx,
              4: self.packet.read4ByteTxRx}[size]
        with self._bus():
            value, comm, error = fn(self.port, dxl_id, addr)
        self._check(comm, error, f'read {name}', dxl_id)
        return value

    # -- life cycle ------------------------------------------------------------------------
    def open(self) -> 'DynamixelArm':
        """Open the port at the configured baud rate, identify and set up every servo.

        Raises
        ------
        DynamixelError
            If the port cannot be opened, or no configured servo answers.
        """
        with self._bus():
            try:
                ok = self.port.openPort() and self.port.setBaudRate(self.config.baud)
            except Exception as exc:  # pyserial raises SerialException (an OSError)
                raise DynamixelError(f'cannot open {self.config.port}: {exc}') from None
            if not ok:
                raise DynamixelError(f'cannot open {self.config.port} at {self.config.baud} '
                                     'baud; use a standard rate such as 57600 or 1000000')
            self.is_open = True
        if self.bus_watchdog_s is None and self.config.bus_watchdog_s > 0:
            logger.info('Protocol %.1f servos have no bus watchdog: bus_watchdog_s=%s is '
                        'ignored (the host turns the torque off on its exit paths)',
                        self.protocol, self.config.bus_watchdog_s)
        found = self.identify()
        if not found:
            self.close()
            raise DynamixelError(f'no servo answers on {self.config.port}: pinged IDs '
                                 f'{[j.dxl_id for j in self.config.joints]}')
        for name in found:
            try:
                self.setup_servo(name)
            except DynamixelError as exc:
                self._lost(name, exc)
        self._build_sync_read()
        return self

    def close(self) -> None:
        """Close the port (torque is left as it is: see the safety supervisor)."""
        with self._bus():
            if self.is_open:
                self.port.closePort()
                self.is_open = False

    def __enter__(self) -> 'DynamixelArm':
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the ServoArm interface beyond commands --------------------------------------------
    @property
    def bus_watchdog_s(self) -> Optional[float]:
        """The servos' Bus Watchdog (s), 0 if off; None on Protocol 1.0, which has none."""
        if self.protocol < 2.0:
            return None
        return self.bus_watchdog_units() * ct.BUS_WATCHDOG_UNIT_S

    def fault_names(self, name: str, bits: int) -> list:
        """Return the names of the set hardware-error ``bits`` of joint ``name``'s servo."""
        return ct.decode_hardware_error(bits, self.family(name))

    # -- identification --------------------------------------------------------------------
    def ping(self, name: str) -> Optional[ct.ModelInfo]:
        """Ping the servo of joint ``name``; return its model, or None if it does not answer."""
        joint = self.joints[name]
        with self._bus():
            number, comm, error = self.packet.ping(self.port, joint.dxl_id)
        if comm != sdk.COMM_SUCCESS:
            return None
        self._check(comm, error, 'ping', joint.dxl_id)
        info = ct.model_by_number(number)
        if info.number != joint.info.number:
            logger.warning('joint %s: ID %d is a %s, the config says %s; using %s', name,
                           joint.dxl_id, info.name, joint.model, info.name)
        return info

    def identify(self) -> dict:
        """Ping every configured ID; return ``{joint: ModelInfo}`` of those that answer."""
        self.models = {}
        for name in self.joints:
            info = self.ping(name)
            if info is None:
                self.missing.add(name)
                logger.warning('joint %s: servo ID %d does not answer', name,
                               self.joints[name].dxl_id)
            else:
                self.models[name] = info
                self.missing.discard(name)
        return dict(self.models)

    def family(self, name: str) -> str:
        """Return the control-table family of joint ``name``'s servo."""
        return (self.models.get(name) or self.joints[name].info).family

    def setup_servo(self, name: str) -> None:
        """Torque off, position mode, position limits, profile, indirect state block.

        On Protocol 1.0 the CW/CCW Angle Limits are the position limits (and, not both 0,
        select joint mode) and Moving Speed the profile velocity; the servo refuses a goal
        outside the limits with an Angle Limit Error.
        """
        joint, fam = self.joints[name], self.family(name)
        dxl_id = joint.dxl_id
        self._write(dxl_id, fam, 'torque_enable', 0)
        if ct.has_field(fam, 'operating_mode'):   # (1.0: angle limits not both 0 = joint mode)
            self._write(dxl_id, fam, 'operating_mode', ct.POSITION_MODE[fam])
        lo, hi = sorted((rad_to_tick(joint, joint.lower), rad_to_tick(joint, joint.upper)))
        self._write(dxl_id, fam, 'min_position_limit', lo)
        self._write(dxl_id, fam, 'max_position_limit', hi)
        info = joint.info
        scale = joint.gear_ratio / info.velocity_unit
        pv = int(round(self.config.profile_velocity * scale))
        self._write(dxl_id, fam, 'profile_velocity', min(pv, ct.MAX_PROFILE_VELOCITY[fam]))
        if ct.has_field(fam, 'profile_acceleration'):
            # 214.577 rev/min^2 per unit
            unit = 214.577 * 2.0 * math.pi / 3600.0
            pa = int(round(self.config.profile_acceleration * joint.gear_ratio / unit))
            self._write(dxl_id, fam, 'profile_acceleration', min(pa, 32767))
        if ct.supports_sync_read(fam):
            base, _ = ct.field(fam, 'indirect_address')
            block = []
            for field_name, size in ct.STATE_BLOCK:
                addr, _ = ct.field(fam, field_name)
                for b in range(size):
                    block += [(addr + b) & 0xFF, (addr + b) >> 8]
            with self._bus():
                comm, error = self.packet.writeTxRx(self.port, dxl_id, base, len(block), block)
            self._check(comm, error, 'write indirect addresses', dxl_id)
        self._arm_bus_watchdog(name)
        if self.torque_wanted:
            self._write(dxl_id, fam, 'torque_enable', 1)

    def bus_watchdog_units(self) -> int:
        """Return the Bus Watchdog (98) setting of ``bus_watchdog_s`` (20 ms units, 0 = off)."""
        seconds = self.config.bus_watchdog_s
        if seconds <= 0:
            return 0
        return min(max(int(round(seconds / ct.BUS_WATCHDOG_UNIT_S)), 1), ct.BUS_WATCHDOG_MAX)

    def _arm_bus_watchdog(self, name: str) -> None:
        """Clear the servo's Bus Watchdog (and an error it holds), then set it."""
        joint, fam = self.joints[name], self.family(name)
        if not ct.has_field(fam, 'bus_watchdog'):
            return
        self._write(joint.dxl_id, fam, 'bus_watchdog', 0)
        units = self.bus_watchdog_units()
        if units:
            self._write(joint.dxl_id, fam, 'bus_watchdog', units)

    def clear_bus_watchdog(self, names: Iterable[str]) -> None:
        """Clear the fired Bus Watchdog of joints ``names`` and set it again.

        The servo stopped where it was when the watchdog fired; the caller follows on from
        the measured pose. A servo that does not answer is marked missing.
        """
        for name in names:
            try:
                self._arm_bus_watchdog(name)
            except DynamixelError as exc:
                self._lost(name, exc)

    def _build_sync_read(self) -> None:
        size = sum(s for _, s in ct.STATE_BLOCK)
        addr, _ = ct.field('X', 'indirect_data')
        group = sdk.GroupSyncRead(self.port, self.packet, addr, size)
        for name in self.joints:
            if name not in self.missing and ct.supports_sync_read(self.family(name)):
                group.addParam(self.joints[name].dxl_id)
        self._sync_read = group

    # -- commands --------------------------------------------------------------------------
    def set_torque(self, on: bool, names: Optional[Iterable[str]] = None, *,
                   attempts: int = 3) -> None:
        """Switch the torque of the joints ``names`` (default: all) on or off.

        Torque on skips the servos marked missing. Torque off goes to every servo, missing
        or not: one broadcast WRITE (X/MX layout), then a WRITE and a read-back per servo,
        retried up to ``attempts`` rounds for those not yet confirmed.

        Raises
        ------
        DynamixelError
            Torque off only: naming every joint whose torque off could not be confirmed.
        """
        if names is None:
            self.torque_wanted = bool(on)
        names = list(self.joints if names is None else names)
        if not on:
            self._torque_off(names, max(1, int(attempts)))
            return
        for name in names:
            if name in self.missing:
                continue
            try:
                self._write(self.joints[name].dxl_id, self.family(name), 'torque_enable',
                            int(bool(on)))
            except DynamixelError as exc:
                self._lost(name, exc)

    def _torque_off(self, names: list, attempts: int) -> None:
        # one broadcast per Torque Enable address on the bus; none at the XL-320's (24),
        # which is Moving Threshold on an X servo of a mixed 2.0 bus
        addrs = sorted({ct.field(self.family(n), 'torque_enable')[0] for n in names
                        if self.family(n) != 'XL320'})
        for addr in addrs if self.is_open else ():
            with self._bus():   # every servo that hears it, also one never identified
                self.packet.write1ByteTxOnly(self.port, sdk.BROADCAST_ID, addr, 0)
        pending, why = list(names), {}
        for _ in range(attempts):
            for name in list(pending):
                dxl_id, fam = self.joints[name].dxl_id, self.family(name)
                try:
                    self._write(dxl_id, fam, 'torque_enable', 0)
                    if self._read(dxl_id, fam, 'torque_enable') == 0:
                        pending.remove(name)
                    else:
                        why[name] = 'torque still on after the write'
                except DynamixelError as exc:
                    why[name] = str(exc)
            if not pending:
                return
        for name in pending:
            if name not in self.missing:
                self._lost(name, DynamixelError(why[name]))
        who = ', '.join(f'{n} (ID {self.joints[n].dxl_id})' for n in pending)
        raise DynamixelError(f'torque off not confirmed for {who} after {attempts} tries '
                             f'(last: {why[pending[-1]]}); those servos may still hold')

    def torque(self, name: str) -> bool:
        """Read back whether joint ``name`` has its torque on."""
        return bool(self._read(self.joints[name].dxl_id, self.family(name), 'torque_enable'))

    def write_positions(self, positions: Mapping[str, float]) -> None:
        """Send goal positions (rad) in one SYNC_WRITE per address layout.

        Joints that are missing are skipped.

        Raises
        ------
        ParameterError
            For a joint name that is not configured (the safety filter rejects those first).
        """
        unknown = set(positions) - set(self.joints)
        if unknown:
            raise ParameterError(f'unknown joints {sorted(unknown)}; configured: '
                                 f'{list(self.joints)}')
        groups = {}
        for name, q in positions.items():
            if name in self.missing:
                continue
            joint = self.joints[name]
            addr, size = ct.field(self.family(name), 'goal_position')
            tick = rad_to_tick(joint, q)
            groups.setdefault((addr, size), []).append(
                (joint.dxl_id, list(tick.to_bytes(size, 'little', signed=True))))
        with self._bus():
            for (addr, size), items in groups.items():
                group = sdk.GroupSyncWrite(self.port, self.packet, addr, size)
                for dxl_id, data in items:
                    group.addParam(dxl_id, data)
                comm = group.txPacket()
                self._check(comm, 0, 'sync write goal position')

    def write_positions_individually(self, positions: Mapping[str, float]) -> None:
        """Send goal positions (rad) with one acknowledged WRITE per servo (the slow way)."""
        for name, q in positions.items():
            if name not in self.missing:
                self._write(self.joints[name].dxl_id, self.family(name), 'goal_position',
                            rad_to_tick(self.joints[name], q))

    # -- state -----------------------------------------------------------------------------
    def read_state(self, *, individually: bool = False) -> ArmState:
        """Read position, velocity, current, voltage, temperature and hardware error.

        Parameters
        ----------
        individually : bool
            Read every servo with its own READ instead of one SYNC_READ (benchmark peer).
        """
        if time.monotonic() - self._last_reping >= self.config.reping_period_s:
            self.reping()
        state = ArmState(stamp=time.monotonic())
        synced = self._read_sync(state) if not individually else set()
        for name in self.joints:
            if name in self.missing or name in synced:
                continue
            try:
                self._read_one(name, state)
            except DynamixelError as exc:
                self._lost(name, exc)
        state.missing = tuple(n for n in self.joints if n in self.missing)
        state.watchdog_tripped = tuple(n for n, v in state.bus_watchdog.items()
                                       if v == ct.BUS_WATCHDOG_TRIPPED)
        return state

    def _read_sync(self, state: ArmState) -> set:
        group = self._sync_read
        if group is None or not group.data_dict:
            return set()
        with self._bus():
            comm = group.txRxPacket()
        if comm != sdk.COMM_SUCCESS:
            text = f'sync read: {self.packet.getTxRxResult(comm)}; reading one by one'
            logger.warning(text)
            self.errors.append(text)
            return set()
        done = set()
        addr, _ = ct.field('X', 'indirect_data')
        for name in self.joints:
            dxl_id = self.joints[name].dxl_id
            if dxl_id not in group.data_dict:
                continue
            values, offset = {}, addr
            for field_name, size in ct.STATE_BLOCK:
                if not group.isAvailable(dxl_id, offset, size):
                    break
                values[field_name] = group.getData(dxl_id, offset, size)
                offset += size
            else:
                self._store(name, values, state)
                done.add(name)
        return done

    def _read_one(self, name: str, state: ArmState) -> None:
        joint, fam = self.joints[name], self.family(name)
        if fam in ct.STATE_READ:
            addr, length = ct.STATE_READ[fam]
            fields = ('present_position', 'present_velocity', 'present_current',
                      'present_input_voltage', 'present_temperature', 'hardware_error_status')
            fields = tuple(f for f in fields if ct.has_field(fam, f))
        else:
            addr, _ = ct.field(fam, 'indirect_data')
            length = sum(s for _, s in ct.STATE_BLOCK)
            fields = tuple(f for f, _ in ct.STATE_BLOCK)
        with self._bus():
            data, comm, error = self.packet.readTxRx(self.port, joint.dxl_id, addr, length)
        alarm = error & ct.STATUS_BITS[self.protocol]['alarm']
        self._check(comm, error & ~alarm, 'read state', joint.dxl_id)
        if fam in ct.STATE_READ:
            values = {f: int.from_bytes(bytes(data[a - addr:a - addr + s]), 'little')
                      for f in fields for a, s in [ct.field(fam, f)]}
            if not ct.has_field(fam, 'hardware_error_status'):   # Protocol 1.0
                values['hardware_error_status'] = alarm
        else:
            values, offset = {}, 0
            for f, size in ct.STATE_BLOCK:
                values[f] = int.from_bytes(bytes(data[offset:offset + size]), 'little')
                offset += size
        self._store(name, values, state)

    def _store(self, name: str, values: dict, state: ArmState) -> None:
        joint, fam = self.joints[name], self.family(name)
        _, vsize = ct.field(fam, 'present_velocity')
        _, psize = ct.field(fam, 'present_position')
        if fam in ct.STATE_READ:            # bit 10 the direction (CW), bits 0..9 the size
            raw, load = values['present_velocity'], values['present_current']
            vel = -(raw & 1023) if raw & 1024 else raw & 1023
            current = -(load & 1023) if load & 1024 else load & 1023
        else:
            vel = _signed(values['present_velocity'], vsize)
            current = _signed(values['present_current'], 2)
        volts = values['present_input_voltage'] / 10.0
        state.position[name] = tick_to_rad(joint, _signed(values['present_position'], psize))
        state.velocity[name] = velocity_to_rad_s(joint, vel)
        state.current[name] = current
        state.voltage[name] = volts
        state.temperature[name] = float(values['present_temperature'])
        state.hardware_error[name] = int(values['hardware_error_status'])
        if 'bus_watchdog' in values:
            state.bus_watchdog[name] = int(values['bus_watchdog'])

    # -- faults ----------------------------------------------------------------------------
    def _lost(self, name: str, exc: Exception) -> None:
        if name not in self.missing:
            logger.warning('joint %s (ID %d) is missing: %s', name, self.joints[name].dxl_id,
                           exc)
            self.errors.append(f'{name}: {exc}')
        self.missing.add(name)
        self._build_sync_read()

    def reping(self) -> list:
        """Ping every missing servo; set up those that answer again and return their names."""
        self._last_reping = time.monotonic()
        back = []
        for name in sorted(self.missing):
            info = self.ping(name)
            if info is None:
                continue
            self.models[name] = info
            self.missing.discard(name)
            try:
                self.setup_servo(name)
            except DynamixelError as exc:
                self.missing.add(name)
                logger.warning('joint %s answered but could not be set up: %s', name, exc)
                continue
            logger.info('joint %s (ID %d) is back', name, self.joints[name].dxl_id)
            back.append(name)
        if back:
            self._build_sync_read()
        return back

    def hardware_error(self, name: str) -> int:
        """Read the Hardware Error Status byte of joint ``name``."""
        return self._read(self.joints[name].dxl_id, self.family(name), 'hardware_error_status')

    def reboot(self, name: str) -> None:
        """Reboot the servo of joint ``name`` (clears a hardware error) and set it up again.

        Raises
        ------
        ParameterError
            For an unknown joint name.
        DynamixelError
            If the servo does not answer the reboot, or on Protocol 1.0 (no REBOOT there).
        """
        if name not in self.joints:
            raise ParameterError(f'unknown joint {name!r}; configured: {list(self.joints)}')
        if self.protocol < 2.0:
            raise DynamixelError(f'joint {name}: Protocol 1.0 has no REBOOT; an alarm clears '
                                 'when its cause goes, or power-cycle the servo')
        dxl_id = self.joints[name].dxl_id
        with self._bus():
            comm, error = self.packet.reboot(self.port, dxl_id)
        self._check(comm, error & ~0x80, 'reboot', dxl_id)
        deadline = time.monotonic() + 1.0
        while self.ping(name) is None:
            if time.monotonic() > deadline:
                raise DynamixelError(f'ID {dxl_id} did not come back within 1 s of a reboot')
            time.sleep(0.01)
        self.missing.discard(name)
        self.setup_servo(name)
        self._build_sync_read()
