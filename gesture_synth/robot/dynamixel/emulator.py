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
(:class:`~.emulated_servo.Servo`) would. Each servo speaks the protocol of its firmware
(:data:`~.control_table.PROTOCOL`) and ignores packets of the other, as on a real bus; the
stream is split into packets of either framing (:class:`BusParser`: a 2.0 header FF FF FD 00
never starts a valid 1.0 packet).

Protocol 2.0 servos answer PING, READ, WRITE, REG_WRITE/ACTION, SYNC_READ, SYNC_WRITE,
BULK_READ, REBOOT and FACTORY_RESET, with status packets carrying the error code (and the
alert bit 0x80 while a hardware error is set). Protocol 1.0 servos (AX, MX(1.0)) answer PING,
READ, WRITE, REG_WRITE/ACTION, RESET and SYNC_WRITE, and BULK_READ on MX(1.0) only; there is
no SYNC_READ nor REBOOT in 1.0, and an unknown instruction gets the Instruction Error bit.
Faults for tests: a servo that vanishes and comes back, one that hears but never answers
(muted), a corrupted CRC or checksum on the next reply, a reply delay, injected
hardware-error bits.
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
from gesture_synth.robot.dynamixel.emulated_servo import FIRMWARE_VERSION, Servo, SimClock
from gesture_synth.errors import DynamixelError, ParameterError

logger = logging.getLogger(__name__)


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
