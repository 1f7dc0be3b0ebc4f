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

"""The arms' one rest pose: its file, and that every consumer reads that file."""

import pathlib

import numpy as np
import pytest
import yaml

from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import joint_limits
from gesture_synth.robot.rest_pose import load_rest_pose, rest_vector

REPO = pathlib.Path(__file__).resolve().parents[1]
URDF = REPO / 'urdf' / 'avatar.urdf'


def test_the_shipped_pose_names_urdf_joints_within_their_limits():
    pose = load_rest_pose()
    limits = joint_limits(str(URDF))
    assert set(pose) == set(limits)
    for name, q in pose.items():
        assert limits[name][0] <= q <= limits[name][1], name


def test_rest_vector_orders_fills_and_refuses_unknown_names():
    np.testing.assert_array_equal(rest_vector(['b', 'a'], {'a': 0.3}), [0.0, 0.3])
    with pytest.raises(ParameterError, match=r"names \['elbw'\], which are not joints here"):
        rest_vector(['elbow'], {'elbw': 0.3})
    with pytest.raises(ParameterError, match=r'puts elbow at 3 rad, outside its limits '
                                             r'\[0, 2.5\]; move it inside'):
        rest_vector(['elbow'], {'elbow': 3.0}, [(0.0, 2.5)])


@pytest.mark.parametrize('text, match', [
    ('rest_pose: {left_elbow: .nan}', r'rest_pose.left_elbow = nan is not a finite angle'),
    ('rest_pose: {left_elbow: up}', r"rest_pose.left_elbow = 'up' is not a finite angle"),
    ('rest_pose: [0.1, 0.3]', r'has no `rest_pose:` mapping'),
    ('left_elbow: 0.3', r'has no `rest_pose:` mapping'),
    ('rest_pose: {a: [1', 'cannot read the rest pose'),
])
def test_a_bad_file_is_refused_naming_the_entry(tmp_path, text, match):
    path = tmp_path / 'rest.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError, match=match):
        load_rest_pose(path)


def test_no_node_keeps_a_rest_pose_of_its_own():
    """Each rest angle is in config/rest_pose.yaml only: the parameter files point to it."""
    nodes = yaml.safe_load((REPO / 'config' / 'gesture_synth.yaml').read_text())
    for name in ('player_node', 'speech_gestures'):
        params = nodes[name]['ros__parameters']
        assert 'rest' not in params and params['rest_pose'] == '', name
    arms = yaml.safe_load((REPO / 'config' / 'dynamixel.yaml').read_text())
    for name, joint in arms['dynamixel_arms']['ros__parameters']['joints'].items():
        assert 'rest' not in joint, name


def test_the_servos_rest_where_the_player_rests():
    from gesture_synth.robot.dynamixel.config import load_config
    config = load_config(REPO / 'config' / 'dynamixel.yaml')
    pose = load_rest_pose()
    names = sorted(joint_limits(str(URDF)))
    player = dict(zip(names, rest_vector(names, pose)))
    assert config.rest_pose() == {n: player[n] for n in config.names}
