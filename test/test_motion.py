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

"""Tests of the arm motion (§2.2): joint selection, channel order, resampling, eq. 6–7."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from gesture_synth.motion.bvh import Bvh, BvhJoint, read_bvh
from gesture_synth.errors import MotionError, ParameterError
from gesture_synth.motion.arm import (DEFAULT_ARM_JOINTS, ArmMotion, apply_arm_motion, arm_motion,
                                      gesture_features)

POS = ('Xposition', 'Yposition', 'Zposition')


def _skeleton(order='ZYX', names=DEFAULT_ARM_JOINTS):
    rot = tuple(f'{a}rotation' for a in order)
    joints = [BvhJoint('Hips', -1, np.zeros(3), POS + rot), BvhJoint('Spine', 0, np.ones(3), rot)]
    for k, name in enumerate(names):
        parent = 1 if k % 2 == 0 else len(joints) - 1
        joints.append(BvhJoint(name, parent, np.array([10.0, 0, 0]), rot))
    return joints


def _bvh(angles_deg, *, fps=30.0, order='ZYX', names=DEFAULT_ARM_JOINTS):
    """Make a take whose arm joints carry angles_deg [shape=(n, 4, 3)] in the given order."""
    n = len(angles_deg)
    frames = np.zeros((n, 6 + 3 + 3 * len(names)))
    frames[:, 1] = 90.0
    frames[:, 9:] = np.asarray(angles_deg).reshape(n, -1)
    return Bvh(_skeleton(order, names), 1.0 / fps, frames)


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    return {'X': np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            'Y': np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            'Z': np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def _matrix(order, angles):
    """Multiply elementary rotations as BVH does: R = R_{order[0]} R_{order[1]} R_{order[2]}."""
    m = np.eye(3)
    for axis, a in zip(order, angles):
        m = m @ _rot(axis, a)
    return m


def test_zeggs_arm_motion(zeggs):
    bvh = read_bvh(zeggs['bvh'])
    m = arm_motion(bvh)
    assert m.angles.shape == (2065, 4, 3)
    assert m.fps == 30.0
    assert m.channel_orders == ('ZYX',) * 4
    assert m.channel_names()[:3] == ['LeftArm_Zrotation', 'LeftArm_Yrotation',
                                     'LeftArm_Xrotation']
    cols = bvh.rotation_index('RightForeArm')
    direct = np.unwrap(np.deg2rad(bvh.frames[:, cols]), axis=0)
    assert_allclose(m.angles[:, 3, :], direct, rtol=0, atol=1e-12)
    assert gesture_features(m).shape == (2065, 24)


def test_missing_joints_error_lists_skeleton():
    bvh = _bvh(np.zeros((5, 4, 3)), names=('l_up', 'l_fore', 'r_up', 'r_fore'))
    with pytest.raises(MotionError, match=r"'LeftArm', 'LeftForeArm', 'RightArm', "
                                          r"'RightForeArm'.*Hips, Spine, l_up.*joints="):
        arm_motion(bvh)
    m = arm_motion(bvh, joints=('l_up', 'l_fore', 'r_up', 'r_fore'))
    assert m.joint_names == ('l_up', 'l_fore', 'r_up', 'r_fore')


def test_joint_without_three_rotations():
    joints = _skeleton()
    joints[2].channels = ('Zrotation', 'Xrotation')
    bvh = Bvh(joints, 1 / 30, np.zeros((4, 6 + 3 + 2 + 9)))
    with pytest.raises(MotionError, match="'LeftArm'.*need exactly one X, Y and Z"):
        arm_motion(bvh)


@pytest.mark.parametrize('fps_in, atol_deg', [(60.0, 1e-9), (50.0, 0.05), (120.0, 1e-9)])
def test_resample_sinusoid(fps_in, atol_deg):
    t = np.arange(int(3 * fps_in) + 1) / fps_in
    ang = 40.0 * np.sin(2 * np.pi * 1.3 * t)[:, None, None] * np.ones((1, 4, 3))
    m = arm_motion(_bvh(ang, fps=fps_in))
    t30 = np.arange(91) / 30.0
    assert m.angles.shape == (91, 4, 3)
    assert_allclose(np.rad2deg(m.angles[:, 2, 1]), 40.0 * np.sin(2 * np.pi * 1.3 * t30),
                    rtol=0, atol=atol_deg)


def test_resample_unwraps_through_180():
    t = np.arange(61) / 60.0
    deg = (170.0 + 40.0 * t + 180.0) % 360.0 - 180.0  # crosses +180 -> -180
    m = arm_motion(_bvh(np.repeat(deg[:, None, None], 4, 1).repeat(3, 2), fps=60.0))
    assert_allclose(np.rad2deg(m.angles[:, 0, 0]), 170.0 + 40.0 * np.arange(31) / 30.0,
                    rtol=0, atol=1e-9)


def test_channel_order_honoured(rng):
    ang = rng.uniform(-60, 60, (6, 4, 3))  # per joint: (X, Y, Z) in file order
    m = arm_motion(_bvh(ang, order='XYZ'))
    assert m.channel_orders == ('XYZ',) * 4
    assert m.channel_names()[3:6] == ['LeftForeArm_Xrotation', 'LeftForeArm_Yrotation',
                                      'LeftForeArm_Zrotation']
    assert_allclose(m.angles, np.deg2rad(ang), rtol=0, atol=1e-12)


def test_gesture_features_layout(rng):
    fps = 30.0
    ang = np.cumsum(rng.normal(0, 0.05, (20, 4, 3)), axis=0)
    f = gesture_features(ArmMotion(DEFAULT_ARM_JOINTS, ('ZYX',) * 4, ang, fps))
    assert f.shape == (20, 24)
    for k in range(20):
        lo, hi = max(k - 1, 0), min(k + 1, 19)
        for i in range(4):
            assert_allclose(f[k, 6 * i:6 * i + 3], ang[k, i], rtol=0, atol=1e-15)
            vel = (ang[hi, i] - ang[lo, i]) / ((hi - lo) / fps)
            assert_allclose(f[k, 6 * i + 3:6 * i + 6], vel, rtol=1e-12, atol=1e-12)


def test_to_trajectory_round_trip(rng):
    m = ArmMotion(DEFAULT_ARM_JOINTS, ('ZYX',) * 4, rng.normal(size=(10, 4, 3)), 30.0)
    traj = m.to_trajectory()
    assert traj.joint_names == m.channel_names()
    assert_allclose(traj.times, np.arange(10) / 30.0)
    back = ArmMotion.from_trajectory(traj, m.channel_orders)
    assert back.joint_names == DEFAULT_ARM_JOINTS
    assert_allclose(back.angles, m.angles, rtol=0, atol=1e-12)


def test_apply_arm_motion_same_order(rng):
    template = _bvh(rng.uniform(-20, 20, (3, 4, 3)))
    template.frames[:, 3:9] = rng.uniform(-10, 10, (3, 6))
    m = ArmMotion(DEFAULT_ARM_JOINTS, ('ZYX',) * 4, rng.uniform(-1, 1, (12, 4, 3)), 25.0)
    out = apply_arm_motion(template, m)
    assert out.n_frames == 12 and out.fps == pytest.approx(25.0)
    assert_allclose(out.frames[:, :9], np.tile(template.frames[0, :9], (12, 1)))
    back = arm_motion(out, fps=25.0)
    assert_allclose(back.angles, m.angles, rtol=0, atol=1e-12)
    zero = apply_arm_motion(template, m, rest='zero')
    assert_array_equal(zero.frames[:, 3:9], 0.0)
    assert_array_equal(zero.frames[:, :3], np.tile(template.frames[0, :3], (12, 1)))


def test_apply_arm_motion_converts_order(rng):
    template = _bvh(np.zeros((1, 4, 3)), order='XYZ')
    m = ArmMotion(DEFAULT_ARM_JOINTS, ('ZYX',) * 4, rng.uniform(-1, 1, (5, 4, 3)), 30.0)
    out = arm_motion(apply_arm_motion(template, m))
    assert out.channel_orders == ('XYZ',) * 4
    for k in range(5):
        for i in range(4):
            assert_allclose(_matrix('XYZ', out.angles[k, i]), _matrix('ZYX', m.angles[k, i]),
                            rtol=0, atol=1e-12)


def test_apply_arm_motion_errors(rng):
    m = ArmMotion(DEFAULT_ARM_JOINTS, ('ZYX',) * 4, np.zeros((2, 4, 3)), 30.0)
    with pytest.raises(ParameterError, match="rest='pose'"):
        apply_arm_motion(_bvh(np.zeros((1, 4, 3))), m, rest='pose')
    other = _bvh(np.zeros((1, 4, 3)), names=('a', 'b', 'c', 'd'))
    with pytest.raises(MotionError, match="no joint 'LeftArm'.*Hips, Spine, a"):
        apply_arm_motion(other, m)


def test_arm_motion_validation():
    with pytest.raises(ParameterError, match='shape'):
        ArmMotion(DEFAULT_ARM_JOINTS, ('ZYX',) * 4, np.zeros((3, 4, 2)))
    with pytest.raises(ParameterError, match='permutation'):
        ArmMotion(DEFAULT_ARM_JOINTS, ('ZYY',) * 4, np.zeros((3, 4, 3)))
    with pytest.raises(ParameterError, match='fps'):
        arm_motion(_bvh(np.zeros((3, 4, 3))), fps=0.0)
