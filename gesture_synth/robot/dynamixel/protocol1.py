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


"""Dynamixel Protocol 1.0 framing: checksum, instruction and status packets.

Independent of the dynamixel-sdk, as :mod:`.protocol` is for 2.0, so that the emulator
checks the SDK's ``Protocol1PacketHandler`` against a second implementation. A packet on the
wire is (ROBOTIS e-manual, "DYNAMIXEL Protocol 1.0")::

    FF FF | ID | LEN | INST (or ERROR, in a status packet) | PARAM... | CHECKSUM

where LEN counts the parameters plus 2 (INST/ERROR and the checksum), and CHECKSUM is
``~(ID + LEN + INST + sum(PARAM)) & 0xFF``. There is no byte stuffing, and no SYNC_READ or
REBOOT instruction; READ and WRITE take a one-byte address (the tables end below 256) and
READ a one-byte length. A status packet's ERROR byte is a bit field (:data:`ERRBIT_*`),
not 2.0's error code plus alert bit.

A Protocol 2.0 header (FF FF FD 00) never starts a valid 1.0 packet (ID 253 with LEN 0), so
one byte stream can carry both: :func:`is_protocol2` tells them apart.
"""

from __future__ import annotations

from typing import Optional

from gesture_synth.robot.dynamixel.framing import (  # noqa: F401 (the shared codes, as p1.*)
    BROADCAST_ID, INST_ACTION, INST_BULK_READ, INST_FACTORY_RESET, INST_PING, INST_READ,
    INST_REG_WRITE, INST_SYNC_WRITE, INST_WRITE, take_frame)
from gesture_synth.robot.dynamixel.protocol import Packet

HEADER = b'\xff\xff'
INST_RESET = INST_FACTORY_RESET     # 1.0's name for it (the codes: framing.py)

ERRBIT_VOLTAGE = 0x01       # alarm: input voltage out of the limits
ERRBIT_ANGLE = 0x02         # a goal position outside the CW/CCW angle limits
ERRBIT_OVERHEAT = 0x04      # alarm: temperature above its limit
ERRBIT_RANGE = 0x08         # a value out of range (or a read-only address written)
ERRBIT_CHECKSUM = 0x10      # the instruction packet's checksum is wrong
ERRBIT_OVERLOAD = 0x20      # alarm: the load exceeds the torque
ERRBIT_INSTRUCTION = 0x40   # an unknown instruction, or ACTION without REG_WRITE


def checksum(body: bytes) -> int:
    """Return the checksum of ``body`` (ID, LEN, INST/ERROR and parameters)."""
    return ~sum(body) & 0xFF


def encode(dxl_id: int, instruction: int, params: bytes = b'') -> bytes:
    """Return the wire bytes of one instruction packet (or, with the error byte, a status).

    The arguments are those of 2.0's :func:`.protocol.encode`, but for three things: an ID may
    be 253 too, a status packet has its error byte in ``instruction``, and the parameters go
    on the wire as they are (1.0 has no byte stuffing).
    """
    body = bytes([dxl_id, len(params) + 2, instruction]) + bytes(params)
    return HEADER + body + bytes([checksum(body)])


def encode_status(dxl_id: int, error: int = 0, params: bytes = b'') -> bytes:
    """Return a status packet: the error bits in the instruction's place, then the data."""
    return encode(dxl_id, error, params)


def is_protocol2(frame: bytes) -> bool:
    """Whether ``frame`` (starting at a FF FF) begins a Protocol 2.0 packet (FF FF FD 00)."""
    return frame[2:4] == b'\xfd\x00'


def _frame_size(head: bytearray) -> Optional[int]:
    """Return the size of the 1.0 packet whose header is ``head``: 4 bytes + LEN.

    None for a LEN below INST/ERROR + checksum, or an ID of 0xFF (a third FF: not a header).
    """
    length = head[3]
    return None if length < 2 or head[2] == 0xFF else 4 + length


def next_packet(buf: bytearray) -> Optional[Packet]:
    """Take one complete 1.0 packet off the front of ``buf`` (which starts at FF FF).

    None while the packet is incomplete or its length impossible (:func:`.framing.take_frame`
    says what then happens to ``buf``); a packet whose checksum does not match comes back
    with ``crc_ok=False``.
    """
    frame = take_frame(buf, 4, _frame_size)
    if frame is None:
        return None
    ok = checksum(frame[2:-1]) == frame[-1]
    return Packet(frame[2], frame[4], frame[5:-1], ok, version=1.0)
