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

"""What the Dynamixel Protocol 1.0 and 2.0 framings share: codes, and cutting off a packet.

:mod:`.protocol` (2.0) and :mod:`.protocol1` (1.0) differ in their headers, in how the
length is written and in what checks a packet; the broadcast ID and the codes of the
instructions both have are the same (ROBOTIS e-manual), and so is taking a packet's bytes
off a receive buffer once its header says how long it is. Those live here; each protocol
module offers the codes under its own name too (``protocol.INST_PING``, ``protocol1.INST_PING``).
"""

from __future__ import annotations

from typing import Callable, Optional

BROADCAST_ID = 0xFE

INST_PING = 0x01
INST_READ = 0x02
INST_WRITE = 0x03
INST_REG_WRITE = 0x04
INST_ACTION = 0x05
INST_FACTORY_RESET = 0x06   # (1.0 calls it RESET)
INST_SYNC_WRITE = 0x83
INST_BULK_READ = 0x92


def take_frame(buf: bytearray, head: int,
               frame_size: Callable[[bytearray], Optional[int]]) -> Optional[bytes]:
    """Take one complete packet's bytes off the front of ``buf`` (which starts at a header).

    Parameters
    ----------
    buf : bytearray
        The bytes received so far; the packet, when complete, is removed from it.
    head : int
        How many bytes from the start tell the packet's length.
    frame_size : callable
        Given ``buf`` (at least ``head`` bytes long), the whole packet's size in bytes, or
        None when the length is impossible for the protocol.

    Returns None while the packet is incomplete, and also when the length is impossible:
    then the first byte is dropped (``buf`` is shorter) so that the caller looks for the
    next header.
    """
    if len(buf) < head:
        return None
    total = frame_size(buf)
    if total is None:
        del buf[:1]
        return None
    if len(buf) < total:
        return None
    frame = bytes(buf[:total])
    del buf[:total]
    return frame
