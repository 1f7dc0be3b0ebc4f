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

"""Tests of BVH reading and writing: round trips, the real ZEGGS take, and broken files."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from gesture_synth.motion.bvh import Bvh, BvhJoint, format_bvh, parse_bvh, read_bvh, write_bvh
from gesture_synth.errors import MotionError


def _toy(rng, n_frames=7) -> Bvh:
    rot = ('Zrotation', 'Xrotation', 'Yrotation')
    joints = [BvhJoint('Root', -1, np.array([0.0, 90.0, 0.0]),
                       ('Xposition', 'Yposition', 'Zposition') + rot),
              BvhJoint('A', 0, np.array([1.5, 0.0, -2.25]), rot),
              BvhJoint('B', 1, np.array([0.0, 10.0, 0.0]), rot, np.array([0.0, 5.0, 0.0])),
              BvhJoint('C', 0, np.array([-1.5, 0.0, 0.0]), ('Yrotation',),
                       np.array([-3.0, 0.0, 0.0]))]
    return Bvh(joints, 1 / 60, rng.uniform(-180, 180, (n_frames, 6 + 3 + 3 + 1)))


def _same(a: Bvh, b: Bvh):
    assert a.joint_names == b.joint_names
    for ja, jb in zip(a.joints, b.joints):
        assert (ja.parent, ja.channels) == (jb.parent, jb.channels)
        assert_array_equal(ja.offset, jb.offset)
        assert (ja.end_site is None) == (jb.end_site is None)
        if ja.end_site is not None:
            assert_array_equal(ja.end_site, jb.end_site)
    assert a.frame_time == b.frame_time
    assert_array_equal(a.frames, b.frames)


def test_round_trip_synthetic_exact(rng, tmp_path):
    bvh = _toy(rng)
    write_bvh(bvh, tmp_path / 'toy.bvh')
    back = read_bvh(tmp_path / 'toy.bvh')
    _same(bvh, back)
    assert back.fps == pytest.approx(60.0)
    assert back.joint('B').rotation_order == 'ZXY'


def test_round_trip_fixed_precision(rng, tmp_path):
    bvh = _toy(rng)
    text = format_bvh(bvh, precision=3)
    back = parse_bvh(text)
    assert_allclose(back.frames, bvh.frames, atol=5e-4 + 1e-12, rtol=0)
    # a second pass at the same precision changes nothing
    _same(back, parse_bvh(format_bvh(back, precision=3)))


def test_zeggs_round_trip(zeggs, tmp_path):
    bvh = read_bvh(zeggs['bvh'])
    assert bvh.n_frames == 2065
    assert bvh.fps == pytest.approx(30.0)
    assert {'LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm'} <= set(bvh.joint_names)
    assert bvh.joint('LeftArm').channels == ('Zrotation', 'Yrotation', 'Xrotation')
    write_bvh(bvh, tmp_path / 'z.bvh')
    _same(bvh, read_bvh(tmp_path / 'z.bvh'))


def test_zeggs_first_values_match_text(zeggs):
    bvh = read_bvh(zeggs['bvh'])
    lines = zeggs['bvh'].read_text().splitlines()
    i = lines.index('MOTION')
    first = np.array(lines[i + 3].split(), dtype=float)
    last = np.array(lines[i + 2 + 2065].split(), dtype=float)
    assert_array_equal(bvh.frames[0], first)
    assert_array_equal(bvh.frames[-1], last)


def test_channel_index(rng):
    bvh = _toy(rng)
    assert_array_equal(bvh.channel_index('A'), [6, 7, 8])
    assert_array_equal(bvh.rotation_index('Root'), [3, 4, 5])
    assert_array_equal(bvh.channel_index('C'), [12])
    with pytest.raises(MotionError, match="no joint 'Nope'.*Root, A, B, C"):
        bvh.channel_index('Nope')


@pytest.fixture
def toy_text(rng):
    return format_bvh(_toy(rng, n_frames=4), precision=4)


@pytest.mark.parametrize('edit, match', [
    (lambda s: s.rsplit('\n', 2)[0] + '\n', 'truncated.*declares 4 frames but holds 3'),
    (lambda s: s + s.rsplit('\n', 2)[1] + '\n', 'declares 4 frames but holds 5'),
    (lambda s: s[:s.rindex(' ')] + ' abc\n', 'non-numeric'),
    (lambda s: s[:s.rindex(' ')] + '\n', 'a line is short or long'),
    (lambda s: s[:s.index('MOTION')], 'no MOTION block'),
    (lambda s: s[:s.index('JOINT B')] + 'MOTION\n', 'not closed'),
    (lambda s: 'hello\n' + s, 'not a BVH file'),
    (lambda s: s.replace('Frame Time: ', 'Frame Time: x'), 'bad frame time'),
    (lambda s: s.replace('Yrotation', 'Yrot', 1), 'unknown channels'),
])
def test_broken_files(toy_text, edit, match):
    with pytest.raises(MotionError, match=match):
        parse_bvh(edit(toy_text))


def test_unreadable_file(tmp_path):
    with pytest.raises(MotionError, match='Cannot read BVH file'):
        read_bvh(tmp_path / 'missing.bvh')


def test_bad_frames_shape(rng):
    joints = _toy(rng).joints
    with pytest.raises(MotionError, match=r'expected \(n_frames, 13\)'):
        Bvh(joints, 1 / 30, np.zeros((3, 12)))
    with pytest.raises(MotionError, match='not positive'):
        Bvh(joints, 0.0, np.zeros((3, 13)))


def reference_format_frames(frames):
    """Return the MOTION lines as format_bvh printed them before format_frames: repr each."""
    return '\n'.join(' '.join(map(repr, r)) for r in np.asarray(frames).tolist()) + '\n'


@pytest.mark.parametrize('n, c', [(1, 1), (1, 5), (7, 3), (40, 12)])
def test_format_frames_is_the_repr_of_every_value(rng, n, c):
    from gesture_synth.motion.bvh import format_frames
    frames = rng.normal(scale=50, size=(n, c))
    frames[:, 0] = 95.0                         # held channels, printed once
    if c > 2:
        frames[:, 2] = -0.0
        frames[n // 2:, 1] = 0.0                # 0.0 below -0.0: not one value
        frames[:n // 2, 1] = -0.0
    frames[rng.random((n, c)) < 0.1] = np.round(frames[0, -1], 2)
    if n > 1:
        frames[-1, -1] = 1e-300
        frames[0, -1] = 1.5e17                  # exponents print as repr prints them
    assert format_frames(frames) == reference_format_frames(frames)
    assert format_frames(np.asfortranarray(frames)) == reference_format_frames(frames)
    assert format_frames(np.zeros((0, c))) == ''
