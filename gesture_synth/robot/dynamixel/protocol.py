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

"""Dynamixel Protocol 2.0 framing: CRC-16, byte stuffing, instruction and status packets.

Independent of the dynamixel-sdk, so that the emulator and the tests check the SDK against a
second implementation. A packet on the wire is::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM... | CRC_L CRC_H

where LEN counts INST, the (stuffed) parameters and the two CRC bytes, and the CRC-16
(polynomial 0x8005, initial value 0, no reflection) covers everything before it, header
included, after stuffing. Stuffing inserts 0xFD after every FF FF FD inside INST+PARAM so
that a header never appears inside a packet.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

from gesture_synth.robot.dynamixel.framing import (  # noqa: F401 (the shared codes, as p.*)
    BROADCAST_ID, INST_ACTION, INST_BULK_READ, INST_FACTORY_RESET, INST_PING, INST_READ,
    INST_REG_WRITE, INST_SYNC_WRITE, INST_WRITE, take_frame)

HEADER = b'\xff\xff\xfd\x00'

# the instructions only 2.0 has (those both protocols have: framing.py)
INST_REBOOT = 0x08
INST_STATUS = 0x55
INST_SYNC_READ = 0x82

ERR_RESULT_FAIL = 0x01
ERR_INSTRUCTION = 0x02
ERR_CRC = 0x03
ERR_DATA_RANGE = 0x04
ERR_DATA_LENGTH = 0x05
ERR_DATA_LIMIT = 0x06
ERR_ACCESS = 0x07
ERR_ALERT = 0x80


def _make_table() -> tuple:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


CRC_TABLE = _make_table()


def crc16(data: bytes, crc: int = 0) -> int:
    """Return the Dynamixel CRC-16 of ``data`` (polynomial 0x8005, MSB first, start 0).

    Parameters
    ----------
    data : bytes
        The bytes covered: header up to the last parameter byte.
    crc : int
        A running value, to continue a CRC over several blocks.
    """
    for byte in data:
        crc = ((crc << 8) ^ CRC_TABLE[((crc >> 8) ^ byte) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Insert 0xFD after every FF FF FD in ``body`` (instruction + parameters).

    The pattern is looked for in the body as it continues the header's ``FF FF FD 00 ID
    LEN``; since the bytes before the instruction never end in FF FF, only the body counts.
    """
    out = bytearray()
    for byte in body:
        out.append(byte)
        if byte == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    """Remove the 0xFD that :func:`stuff` inserted after every FF FF FD."""
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if (body[i] == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF
                and i + 1 < len(body) and body[i + 1] == 0xFD):
            i += 1
        i += 1
    return bytes(out)


def encode(dxl_id: int, instruction: int, params: bytes = b'') -> bytes:
    """Return the wire bytes of one packet: header, ID, length, stuffed body, CRC.

    Parameters
    ----------
    dxl_id : int
        0..252, or 254 for broadcast.
    instruction : int
        The instruction byte (0x55 for a status packet, whose first parameter is the error).
    params : bytes
        The parameters before stuffing.
    """
    body = stuff(bytes([instruction]) + bytes(params))
    length = len(body) + 2
    frame = HEADER + bytes([dxl_id, length & 0xFF, length >> 8]) + body
    crc = crc16(frame)
    return frame + bytes([crc & 0xFF, crc >> 8])


def encode_status(dxl_id: int, error: int = 0, params: bytes = b'') -> bytes:
    """Return a status packet (instruction 0x55) with the error byte and parameters."""
    return encode(dxl_id, INST_STATUS, bytes([error]) + bytes(params))


@dataclasses.dataclass(frozen=True)
class Packet:
    """One decoded packet: ``params`` is unstuffed; ``crc_ok`` says whether the CRC matched.

    ``version`` is the protocol that framed it (1.0: :mod:`.protocol1`, whose checksum
    ``crc_ok`` then stands for).
    """

    dxl_id: int
    instruction: int
    params: bytes
    crc_ok: bool = True
    version: float = 2.0


class PacketParser:
    """Incremental decoder of a byte stream into :class:`Packet` objects.

    Bytes before a header are skipped (line noise, echoes); a packet whose CRC does not match
    is returned with ``crc_ok=False`` so that a servo can answer with a CRC error.
    """

    MAX_LENGTH = 1024

    def __init__(self):
        self._buf = bytearray()

    def feed(self, data: bytes) -> list:
        """Add received bytes and return every complete packet found, in order."""
        self._buf.extend(data)
        packets = []
        while True:
            packet = self._next()
            if packet is None:
                return packets
            packets.append(packet)

    def _next(self) -> Optional[Packet]:
        buf = self._buf
        while True:
            start = buf.find(HEADER)
            if start < 0:
                keep = 3 if len(buf) >= 3 else len(buf)
                del buf[:len(buf) - keep]
                return None
            del buf[:start]
            size = len(buf)
            packet = next_packet(buf)
            if packet is not None or len(buf) == size:
                return packet


def _frame_size(head: bytearray) -> Optional[int]:
    """Return the size of the packet whose header is ``head``: 7 bytes + LEN (LEN_L LEN_H).

    None for a LEN that cannot be (below INST + CRC, or above :attr:`PacketParser.MAX_LENGTH`).
    """
    length = head[5] | (head[6] << 8)
    return 7 + length if 3 <= length <= PacketParser.MAX_LENGTH else None


def next_packet(buf: bytearray) -> Optional[Packet]:
    """Take one complete packet off the front of ``buf`` (which starts at the header).

    None while the packet is incomplete or its length impossible (:func:`.framing.take_frame`
    says what then happens to ``buf``); a packet whose CRC does not match comes back with
    ``crc_ok=False``.
    """
    frame = take_frame(buf, 7, _frame_size)
    if frame is None:
        return None
    crc_ok = crc16(frame[:-2]) == (frame[-2] | (frame[-1] << 8))
    body = unstuff(frame[7:-2])
    return Packet(frame[4], body[0], body[1:], crc_ok)


def decode(frame: bytes) -> Packet:
    """Decode exactly one packet from ``frame``; raise ``ValueError`` if there is none."""
    packets = PacketParser().feed(frame)
    if len(packets) != 1:
        raise ValueError(f'expected one Protocol 2.0 packet in {frame.hex(" ")}, '
                         f'found {len(packets)}')
    return packets[0]
