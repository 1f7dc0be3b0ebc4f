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

"""Retargeting BVH arm angles onto the avatar URDF: known poses, bone directions, limits."""

import pathlib

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy.spatial.transform import Rotation

from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import collision_boxes, forward_kinematics, joint_limits
from gesture_synth.robot.retarget import BVH_TO_URDF, Retargeter
from gesture_synth.motion.trajectory import Trajectory

REPO = pathlib.Path(__file__).resolve().parents[1]
URDF = REPO / 'urdf' / 'avatar.urdf'
YAML = REPO / 'config' / 'retarget.yaml'
BONES = ('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')
NAMES = [f'{b}_{a}rotation' for b in BONES for a in 'ZYX']
HALF_PI = np.pi / 2


def _traj(rows) -> Trajectory:
    """Return one frame per row of {channel: radians}; channels left out are 0."""
    pos = np.array([[r.get(n, 0.0) for n in NAMES] for r in rows])
    return Trajectory(NAMES, np.arange(len(rows)) / 30.0, pos)


def _raw(**kw) -> Retargeter:
    """Return the shipped mapping, but without the torso avoidance."""
    return Retargeter.from_yaml(YAML, URDF, avoid=None, **kw)


def _q(out: Trajectory, row: int = 0) -> dict:
    return dict(zip(out.joint_names, out.positions[row]))


@pytest.fixture(scope='module')
def zeggs_traj(zeggs):
    from gesture_synth.motion.bvh import read_bvh
    from gesture_synth.motion.arm import arm_motion
    return arm_motion(read_bvh(zeggs['bvh'])).to_trajectory()


def test_arms_down_is_the_urdf_zero_pose():
    out = _raw().apply(_traj([{'LeftArm_Zrotation': -HALF_PI, 'RightArm_Zrotation': HALF_PI}]))
    assert_allclose(out.positions[0], 0.0, atol=1e-9)


def test_arm_raised_forward_with_palm_in():
    # From the T-pose: turn the arm forward about the vertical axis, and twist it about its
    # own axis so that the palm faces the body: the URDF pitches 90 degrees and nothing else.
    row = {'LeftArm_Yrotation': -HALF_PI, 'LeftArm_Xrotation': -HALF_PI,
           'RightArm_Yrotation': HALF_PI, 'RightArm_Xrotation': -HALF_PI}
    q = _q(_raw().apply(_traj([row])))
    for side in ('left', 'right'):
        assert q[f'{side}_shoulder_pitch'] == pytest.approx(HALF_PI, abs=1e-9)
        for j in ('shoulder_roll', 'shoulder_yaw', 'elbow', 'forearm_roll'):
            assert q[f'{side}_{j}'] == pytest.approx(0.0, abs=1e-9)


def test_elbow_flexed_forward():
    row = {'LeftArm_Zrotation': -HALF_PI, 'LeftForeArm_Yrotation': -HALF_PI,
           'RightArm_Zrotation': HALF_PI, 'RightForeArm_Yrotation': HALF_PI}
    out = _raw().apply(_traj([row]))
    q = _q(out)
    assert q['left_elbow'] == pytest.approx(HALF_PI, abs=1e-9)
    assert q['right_elbow'] == pytest.approx(HALF_PI, abs=1e-9)
    poses = forward_kinematics(URDF, q)
    hand = poses['left_hand'][:3, 3] - poses['left_shoulder'][:3, 3]
    assert_allclose(hand, [0.26, 0.0, -0.29], atol=1e-9)  # forearm straight ahead


def test_mirrored_motion_gives_equal_angles(rng):
    # Mirroring through the body's midplane (BVH x -> -x) keeps X angles, negates Y and Z.
    ang = rng.uniform(-0.6, 0.6, size=(40, 6)) + [-1.0, 0, 0, 0, -1.2, 0]
    left = np.concatenate([ang, ang * [-1, -1, 1, -1, -1, 1]], axis=1)
    out = _raw(amplitude=1.0).apply(Trajectory(NAMES, np.arange(40) / 30.0, left))
    assert_allclose(out.positions[:, :5], out.positions[:, 5:], atol=1e-9)


def test_bone_directions_follow_the_mocap(zeggs_traj):
    # Where nothing is clamped, the URDF's upper arm and forearm point exactly where the BVH
    # bones point (turned into the URDF frame), for every frame of the real take.
    rt = _raw()
    out = rt.apply(zeggs_traj)
    free = np.all((out.positions > rt.lower_ + 1e-6) & (out.positions < rt.upper_ - 1e-6),
                  axis=1)
    assert free.mean() > 0.8
    poses = forward_kinematics(URDF, dict(zip(out.joint_names, out.positions.T)))
    pos = zeggs_traj.positions
    for k, (side, sign) in enumerate((('left', 1.0), ('right', -1.0))):
        r_arm = Rotation.from_euler('ZYX', pos[:, 6 * k:6 * k + 3])
        r_fore = Rotation.from_euler('ZYX', pos[:, 6 * k + 3:6 * k + 6])
        bone = [sign, 0.0, 0.0]
        want_upper = r_arm.apply(bone) @ BVH_TO_URDF.T
        want_fore = (r_arm * r_fore).apply(bone) @ BVH_TO_URDF.T
        shoulder = poses[f'{side}_shoulder'][:, :3, 3]
        elbow = poses[f'{side}_elbow_link'][:, :3, 3]
        wrist = poses[f'{side}_hand'][:, :3, 3]
        got_upper = (elbow - shoulder) / 0.29
        got_fore = (wrist - elbow) / 0.26
        assert_allclose(got_upper[free], want_upper[free], atol=1e-6)
        # the forearm loses only its sideways bend (which an elbow cannot make)
        cos = np.sum(got_fore[free] * want_fore[free], axis=1)
        assert np.median(cos) > 0.99


def test_zeggs_motion_respects_limits_and_keeps_hands_out_of_the_torso(zeggs_traj):
    rt = Retargeter.from_yaml(YAML, URDF)
    out = rt.apply(zeggs_traj)
    lim = joint_limits(URDF)
    for j, name in enumerate(out.joint_names):
        lo, hi, _ = lim[name]
        assert np.all(out.positions[:, j] >= lo) and np.all(out.positions[:, j] <= hi), name
    poses = forward_kinematics(URDF, dict(zip(out.joint_names, out.positions.T)))
    (origin, size), = collision_boxes(URDF)['torso']
    torso = poses['torso'][0] @ origin
    for side in ('left', 'right'):
        hand = (poses[f'{side}_hand'][:, :3, 3] - torso[:3, 3]) @ torso[:3, :3]
        inside = np.all(np.abs(hand) < size / 2, axis=1)
        assert not inside.any(), f'{side} hand inside the torso in {inside.sum()} frames'
    # the raw mapping does put a hand into the torso (the actor rests it on the belly)
    raw = _raw().apply(zeggs_traj)
    assert np.min(rt.hand_clearance(raw.positions)) < 0.0


def test_amplitude_scales_around_the_neutral_pose(rng):
    ang = rng.uniform(-0.3, 0.3, size=(20, 12)) + np.tile([-1.0, 0, 0, 0, -1.0, 0], 2) * [
        1, 1, 1, 1, 1, 1, -1, -1, 1, -1, -1, 1]
    traj = Trajectory(NAMES, np.arange(20) / 30.0, ang)
    full, half = _raw().apply(traj), _raw(amplitude=0.5).apply(traj)
    still = _raw(amplitude=0.0).apply(traj)
    rt = _raw()
    assert_allclose(still.positions, np.broadcast_to(rt.neutral_, (20, 10)), atol=1e-12)
    free = np.all((full.positions > rt.lower_) & (full.positions < rt.upper_), axis=1)
    assert free.any()
    assert_allclose(half.positions[free] - rt.neutral_,
                    0.5 * (full.positions[free] - rt.neutral_), atol=1e-9)


def test_channel_order_is_honoured():
    # The same rotation given as X-Y-Z channels (R = Rx Ry Rz) gives the same URDF angles.
    r = Rotation.from_euler('ZYX', [-1.0, 0.3, 0.2])
    zyx = {'LeftArm_Zrotation': -1.0, 'LeftArm_Yrotation': 0.3, 'LeftArm_Xrotation': 0.2}
    x, y, z = r.as_euler('XYZ')
    names = ['LeftArm_Xrotation', 'LeftArm_Yrotation', 'LeftArm_Zrotation'] + NAMES[3:]
    pos = [x, y, z] + [0.0] * 9
    a = _raw().apply(_traj([zyx]))
    b = _raw().apply(Trajectory(names, [0.0], [pos]))
    assert_allclose(a.positions, b.positions, atol=1e-9)


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match='lacks channels'):
        _raw().apply(Trajectory(['LeftArm_Zrotation'], [0.0], [[0.0]]))
    with pytest.raises(ParameterError, match='amplitude'):
        _raw(amplitude=-1.0)
    with pytest.raises(ParameterError, match='no urdf'):
        Retargeter.from_yaml(YAML, urdf=None)


@pytest.mark.parametrize('seq', ['XYZ', 'XZY', 'YXZ', 'YZX', 'ZXY', 'ZYX'])
def test_tait_bryan_angles_equal_scipys(rng, seq):
    """robot.rotations (no scipy.spatial at import, issue 22) is scipy's Rotation."""
    from gesture_synth.robot.rotations import euler_from_matrices, matrices_from_euler
    angles = rng.uniform(-3.0, 3.0, size=(200, 3))
    angles[:, 1] = rng.uniform(-1.5, 1.5, size=200)
    angles[:10, 1] = np.pi / 2 * np.sign(rng.standard_normal(10))   # gimbal lock
    ref = Rotation.from_euler(seq, angles)
    assert_allclose(matrices_from_euler(seq, angles), ref.as_matrix(), rtol=0, atol=1e-14)
    with pytest.warns(UserWarning, match='Gimbal lock'):
        want = ref.as_euler(seq)
    got = euler_from_matrices(seq, ref.as_matrix())
    assert_allclose(np.angle(np.exp(1j * (got - want))), 0.0, rtol=0, atol=1e-12)


def test_rotation_vectors_and_bad_sequences():
    from gesture_synth.robot.rotations import matrices_from_euler, matrix_from_rotvec
    v = np.array([0.3, -1.2, 0.5])
    assert_allclose(matrix_from_rotvec(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-15)
    assert_allclose(matrix_from_rotvec(np.zeros(3)), np.eye(3))
    with pytest.raises(ParameterError, match='three different axes'):
        matrices_from_euler('ZXZ', [0.0, 0.0, 0.0])
