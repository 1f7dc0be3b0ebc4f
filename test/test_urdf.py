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

"""The avatar URDF and the ROS-free URDF reader (limits, forward kinematics vs yourdfpy)."""

import pathlib

import numpy as np
from numpy.testing import assert_allclose
import pytest

from conftest import require
from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import forward_kinematics, joint_limits, load_urdf

AVATAR = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'avatar.urdf'
ARM = ('shoulder_pitch', 'shoulder_roll', 'shoulder_yaw', 'elbow', 'forearm_roll')

# A small tree with everything the reader supports: rotated origins, a continuous joint,
# a prismatic joint, a branch, odd axes.
TOY = """<?xml version="1.0"?>
<robot name="toy">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.5 1.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="2" effort="1" velocity="3"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="a"/><child link="b"/>
    <origin xyz="0 0.4 0" rpy="-0.7 0.2 0.0"/><axis xyz="1 1 0"/>
    <limit effort="1" velocity="5"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="b"/><child link="c"/>
    <origin xyz="0.05 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.3" effort="1" velocity="0.5"/>
  </joint>
  <joint name="fix" type="fixed">
    <parent link="a"/><child link="d"/><origin xyz="0 0 -0.3" rpy="1.5 0 0"/>
  </joint>
</robot>
"""


def _yourdfpy_poses(path_or_text, names, q, links):
    yourdfpy = require('yourdfpy', 'pip install -e ".[dev]"')
    import io
    if str(path_or_text).lstrip().startswith('<'):
        robot = yourdfpy.URDF.load(io.StringIO(path_or_text), load_meshes=False)
    else:
        robot = yourdfpy.URDF.load(str(path_or_text), load_meshes=False)
    out = {link: [] for link in links}
    for row in q:
        robot.update_cfg(dict(zip(names, row)))
        for link in links:
            out[link].append(robot.get_transform(link, robot.base_link))
    return {link: np.array(v) for link, v in out.items()}


def test_avatar_has_the_fixed_joint_names_and_human_limits():
    limits = joint_limits(AVATAR)
    expected = [f'{side}_{j}' for side in ('left', 'right') for j in ARM]
    assert sorted(limits) == sorted(expected)
    for side in ('left', 'right'):
        lo, hi, vel = limits[f'{side}_elbow']
        assert lo == pytest.approx(0.0) and 2.2 < hi < 2.8  # no hyperextension, ~145 deg
        lo, hi, _ = limits[f'{side}_shoulder_pitch']
        assert lo < -0.5 and hi > 2.5  # extension ~50 deg, flexion ~170 deg
    for name, (lo, hi, vel) in limits.items():
        assert -np.pi <= lo <= 0.0 < hi <= np.pi, name
        assert 1.0 <= vel <= 10.0, name
    # mirrored: both sides have the same ranges
    for j in ARM:
        assert limits[f'left_{j}'] == limits[f'right_{j}']


def test_avatar_rest_pose_hangs_the_arms_at_the_sides():
    poses = forward_kinematics(load_urdf(AVATAR), {})
    model = load_urdf(AVATAR)
    assert model.root == 'base_link'
    left, right = poses['left_hand'][:3, 3], poses['right_hand'][:3, 3]
    shoulder = poses['left_shoulder'][:3, 3]
    assert left[1] > 0 > right[1]
    assert_allclose(left, [0.0, shoulder[1], shoulder[2] - 0.55], atol=1e-12)
    assert_allclose(right * [1, -1, 1], left, atol=1e-12)


def test_positive_angles_mean_the_same_motion_on_both_sides():
    model = load_urdf(AVATAR)
    for joint in ('shoulder_pitch', 'shoulder_roll'):
        p = forward_kinematics(model, {f'left_{joint}': 0.5, f'right_{joint}': 0.5})
        left, right = p['left_hand'][:3, 3], p['right_hand'][:3, 3]
        assert_allclose(right * [1, -1, 1], left, atol=1e-12)
    p = forward_kinematics(model, {'left_shoulder_pitch': 1.0})
    assert p['left_hand'][0, 3] > 0.3  # pitch + raises the arm forward
    p = forward_kinematics(model, {'left_shoulder_roll': 1.0})
    assert p['left_hand'][1, 3] > 0.6  # roll + raises it sideways


@pytest.mark.parametrize('source', ['avatar', 'toy'])
def test_forward_kinematics_matches_yourdfpy(source, rng):
    urdf = AVATAR if source == 'avatar' else TOY
    model = load_urdf(urdf)
    names = model.joint_names
    lim = joint_limits(urdf)
    lo = np.array([max(lim[n][0], -3.0) for n in names])
    hi = np.array([min(lim[n][1], 3.0) for n in names])
    q = lo + (hi - lo) * rng.random((12, len(names)))
    ours = forward_kinematics(model, q)
    ref = _yourdfpy_poses(urdf, names, q, model.links)
    for link in model.links:
        assert_allclose(ours[link], ref[link], atol=1e-10, err_msg=link)


def test_dict_and_array_inputs_agree(rng):
    model = load_urdf(TOY)
    q = rng.normal(size=(5, 3))
    by_array = forward_kinematics(model, q)
    by_dict = forward_kinematics(model, dict(zip(model.joint_names, q.T)))
    for link in model.links:
        assert_allclose(by_dict[link], by_array[link], atol=0)
    single = forward_kinematics(model, q[2])
    assert single['c'].shape == (4, 4)
    assert_allclose(single['c'], by_array['c'][2], atol=1e-15)


def test_toy_limits():
    lim = joint_limits(TOY)
    assert lim['j1'] == (-1.0, 2.0, 3.0)
    assert lim['j2'] == (-np.inf, np.inf, 5.0)
    assert lim['j3'] == (0.0, 0.3, 0.5)
    assert 'fix' not in lim


def test_what_moves_is_one_rule():
    """moving_joints: revolute, continuous and prismatic, the columns of forward kinematics."""
    model = load_urdf(TOY)
    assert [j.name for j in model.moving_joints] == model.joint_names == ['j1', 'j2', 'j3']
    assert set(joint_limits(TOY)) == set(model.joint_names)


@pytest.mark.parametrize('text, match', [
    ('/no/such/robot.urdf', 'does not exist'),
    ('<robot name="x"><link name="a"/>', 'well-formed'),
    ('<model/>', 'expected <robot>'),
    ('<robot name="x"><link name="a"/><link name="b"/></robot>', 'exactly one root'),
    ('<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="ball">'
     '<parent link="a"/><child link="b"/></joint></robot>', "type 'ball'"),
])
def test_bad_urdf_is_refused(text, match):
    with pytest.raises(ParameterError, match=match):
        load_urdf(text)


def test_bad_positions_are_refused():
    model = load_urdf(TOY)
    with pytest.raises(ParameterError, match='Unknown joints'):
        forward_kinematics(model, {'nope': 1.0})
    with pytest.raises(ParameterError, match='expected'):
        forward_kinematics(model, np.zeros((4, 2)))
