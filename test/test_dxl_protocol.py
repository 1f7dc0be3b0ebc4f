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

"""Protocol 2.0 framing against the e-manual's example packets and the SDK's own code."""

import pytest
from dynamixel_sdk import Protocol2PacketHandler

from gesture_synth.robot.dynamixel import protocol as p

# (id, instruction, params, wire bytes) from the Protocol 2.0 e-manual's examples
EMANUAL = [
    (1, p.INST_PING, b'', 'FF FF FD 00 01 03 00 01 19 4E'),
    (1, p.INST_STATUS, bytes([0, 0x06, 0x04, 0x26]), 'FF FF FD 00 01 07 00 55 00 06 04 26 65 5D'),
    (1, p.INST_READ, bytes([0x84, 0, 4, 0]), 'FF FF FD 00 01 07 00 02 84 00 04 00 1D 15'),
    (1, p.INST_STATUS, bytes([0, 0xA6, 0, 0, 0]),
     'FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0'),
    (1, p.INST_WRITE, bytes([0x74, 0, 0, 2, 0, 0]),
     'FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89'),
    (p.BROADCAST_ID, p.INST_SYNC_READ, bytes([0x84, 0, 4, 0, 1, 2]),
     'FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA'),
    (p.BROADCAST_ID, p.INST_SYNC_WRITE,
     bytes([0x74, 0, 4, 0, 1, 0x96, 0, 0, 0, 2, 0xAA, 0, 0, 0]),
     'FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87'),
    (1, p.INST_REBOOT, b'', 'FF FF FD 00 01 03 00 08 2F 4E'),
    (1, p.INST_ACTION, b'', 'FF FF FD 00 01 03 00 05 02 CE'),
    (1, p.INST_FACTORY_RESET, bytes([1]), 'FF FF FD 00 01 04 00 06 01 A1 E6'),
]


@pytest.mark.parametrize('dxl_id, inst, params, wire', EMANUAL)
def test_encode_matches_emanual_examples(dxl_id, inst, params, wire):
    assert p.encode(dxl_id, inst, params) == bytes.fromhex(wire)


@pytest.mark.parametrize('dxl_id, inst, params, wire', EMANUAL)
def test_decode_matches_emanual_examples(dxl_id, inst, params, wire):
    packet = p.decode(bytes.fromhex(wire))
    assert (packet.dxl_id, packet.instruction, packet.params, packet.crc_ok) == (
        dxl_id, inst, params, True)


def test_crc_agrees_with_sdk(rng):
    sdk = Protocol2PacketHandler()
    for n in (0, 1, 7, 64, 300):
        data = rng.integers(0, 256, n).astype(int).tolist()
        assert p.crc16(bytes(data)) == sdk.updateCRC(0, data, n)


def test_crc_table_is_the_sdk_table():
    sdk = Protocol2PacketHandler()
    for i in range(256):
        assert sdk.updateCRC(0, [i, 0], 2) == p.crc16(bytes([i, 0]))
    assert p.CRC_TABLE[1] == 0x8005


def _with_headers(rng, n):
    body = bytearray(rng.integers(0, 256, n).astype(int).tolist())
    for k in rng.integers(0, max(n - 3, 1), 4):
        body[k:k + 3] = b'\xff\xff\xfd'
    return bytes(body)


def test_stuffing_round_trip(rng):
    for n in (3, 10, 50, 200):
        body = _with_headers(rng, n)
        stuffed = p.stuff(body)
        assert b'\xff\xff\xfd' not in stuffed.replace(b'\xff\xff\xfd\xfd', b'')
        assert stuffed.count(b'\xff\xff\xfd\xfd') >= 1
        assert p.unstuff(stuffed) == body


def test_stuffing_agrees_with_sdk(rng):
    sdk = Protocol2PacketHandler()
    for n in (4, 20, 120):
        params = _with_headers(rng, n)
        body = bytes([p.INST_WRITE]) + params
        length = len(body) + 2
        packet = list(p.HEADER + bytes([1, length & 0xFF, length >> 8]) + body + b'\0\0')
        sdk_out = sdk.addStuffing(packet)
        ours = p.encode(1, p.INST_WRITE, params)
        assert bytes(sdk_out[:-2]) == ours[:-2]
        assert p.decode(ours).params == params


def test_parser_skips_noise_and_handles_split_input():
    a = p.encode(3, p.INST_PING)
    b = p.encode_status(3, 0, b'\x01\x02')
    stream = b'\x00\xff\x12' + a + b'\xff\xff' + b
    parser = p.PacketParser()
    got = []
    for k in range(0, len(stream), 3):
        got += parser.feed(stream[k:k + 3])
    assert [(g.dxl_id, g.instruction, g.params) for g in got] == [
        (3, p.INST_PING, b''), (3, p.INST_STATUS, b'\x00\x01\x02')]


def test_parser_flags_a_bad_crc():
    frame = bytearray(p.encode(1, p.INST_PING))
    frame[-1] ^= 0x55
    packet = p.decode(bytes(frame))
    assert not packet.crc_ok


def test_decode_refuses_no_packet():
    with pytest.raises(ValueError, match='expected one'):
        p.decode(b'\x01\x02\x03')
