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


"""Protocol 1.0 framing against the SDK's own packet builder, and the two-protocol parser."""

import pytest
from dynamixel_sdk import Protocol1PacketHandler

from gesture_synth.robot.dynamixel import protocol as p
from gesture_synth.robot.dynamixel import protocol1 as p1
from gesture_synth.robot.dynamixel.emulator import BusParser


class CapturePort:
    """Takes what the SDK writes; answers nothing."""

    is_using = False

    def __init__(self):
        self.sent = b''

    def clearPort(self):  # noqa: N802 (the SDK's names)
        pass

    def writePort(self, packet):  # noqa: N802
        self.sent += bytes(packet)
        return len(packet)


def _sdk_packet(dxl_id, inst, params):
    port = CapturePort()
    txpacket = [0, 0, dxl_id, len(params) + 2, inst] + list(params) + [0]
    assert Protocol1PacketHandler().txPacket(port, txpacket) == 0
    return port.sent


@pytest.mark.parametrize('dxl_id, inst, params', [
    (1, p1.INST_PING, b''),
    (1, p1.INST_READ, bytes([36, 8])),                 # AX: Present Position .. Temperature
    (0xFE, p1.INST_WRITE, bytes([3, 1])),              # broadcast: ID := 1
    (7, p1.INST_WRITE, bytes([30, 0x00, 0x02])),       # Goal Position 512
    (0xFE, p1.INST_SYNC_WRITE, bytes([30, 2, 1, 0x10, 0x02, 2, 0xFF, 0x03])),
    (1, p1.INST_ACTION, b''),
])
def test_encode_agrees_with_the_sdk(dxl_id, inst, params):
    assert p1.encode(dxl_id, inst, params) == _sdk_packet(dxl_id, inst, params)


def test_encode_and_the_emanual_ping():
    # the e-manual's PING of ID 1, and the status packet of a servo without errors
    assert p1.encode(1, p1.INST_PING) == bytes.fromhex('FF FF 01 02 01 FB')
    assert p1.encode_status(1, 0) == bytes.fromhex('FF FF 01 02 00 FC')


def test_checksum_agrees_with_the_sdk(rng):
    for _ in range(200):
        params = bytes(rng.integers(0, 256, int(rng.integers(0, 20))).tolist())
        dxl_id, inst = int(rng.integers(0, 254)), int(rng.integers(0, 256))
        assert p1.encode(dxl_id, inst, params) == _sdk_packet(dxl_id, inst, params)


def test_a_protocol2_header_is_no_protocol1_packet():
    frame = p.encode(1, p.INST_PING)
    assert p1.is_protocol2(frame)
    assert not p1.is_protocol2(p1.encode(0xFD, p1.INST_PING))


def test_the_bus_parser_splits_both_protocols_noise_and_split_input():
    wire = (b'\x00\x13' + p1.encode(1, p1.INST_READ, bytes([36, 8])) + b'\xff'
            + p.encode(2, p.INST_READ, bytes([132, 0, 4, 0])) + p1.encode(3, p1.INST_PING))
    parser, packets = BusParser(), []
    for k in range(0, len(wire), 3):
        packets += parser.feed(wire[k:k + 3])
    assert [(q.version, q.dxl_id, q.instruction, q.params, q.crc_ok) for q in packets] == [
        (1.0, 1, p1.INST_READ, bytes([36, 8]), True),
        (2.0, 2, p.INST_READ, bytes([132, 0, 4, 0]), True),
        (1.0, 3, p1.INST_PING, b'', True)]


def test_the_bus_parser_flags_a_bad_checksum():
    frame = bytearray(p1.encode(4, p1.INST_WRITE, bytes([24, 1])))
    frame[-1] ^= 0x55
    (packet,) = BusParser().feed(bytes(frame))
    assert packet.version == 1.0 and not packet.crc_ok


@pytest.mark.parametrize('take, packet, bad', [
    (p.next_packet, p.encode(1, p.INST_PING), p.HEADER + bytes([1, 2, 0])),   # LEN < 3
    (p1.next_packet, p1.encode(1, p1.INST_PING), b'\xff\xff\x01\x01'),       # LEN < 2
    (p1.next_packet, p1.encode(1, p1.INST_PING), b'\xff\xff\xff\x02'),       # ID 0xFF
], ids=['protocol2', 'protocol1', 'protocol1-third-ff'])
def test_next_packet_waits_for_the_rest_and_drops_a_byte_of_an_impossible_header(
        take, packet, bad):
    buf = bytearray(packet[:-1])
    assert take(buf) is None and buf == packet[:-1]            # incomplete: untouched
    buf.extend(packet[-1:])
    assert take(buf).crc_ok and buf == b''
    buf = bytearray(bad + packet)
    assert take(buf) is None and buf == bad[1:] + packet       # one byte off, then resync
