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

"""What the Dynamixel Protocol 1.0 and 2.0 framings share: cutting a packet off a buffer.

:mod:`.protocol` (2.0) and :mod:`.protocol1` (1.0) differ in their headers, in how the
length is written and in what checks a packet; once a header says how long its packet is,
taking the packet's bytes off a receive buffer is the same, and lives here.
"""

from __future__ import annotations

from typing import Callable, Optional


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
