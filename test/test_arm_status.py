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

"""The servo arm's per-joint status, without ROS: gone, faulty or ok, with what was read."""

from types import SimpleNamespace

from gesture_synth.robot.arm import ArmState
from gesture_synth.robot.arm_status import ERROR, joint_statuses, OK, WARN


def _joint(name, dxl_id):
    return SimpleNamespace(name=name, dxl_id=dxl_id, model='XM430-W350')


def test_a_missing_servo_is_an_error_a_faulty_one_a_warning_the_rest_ok():
    joints = [_joint('l_arm', 1), _joint('l_forearm', 2), _joint('r_arm', 3)]
    state = ArmState(position={'l_forearm': 0.5, 'r_arm': -0.2},
                     velocity={'r_arm': 0.1}, voltage={'r_arm': 12.1},
                     temperature={'l_forearm': 41.0}, hardware_error={'l_forearm': 4},
                     missing=('l_arm',))
    got = joint_statuses(joints, state, {'l_forearm': ['overheating', 'overload']},
                         'following')
    assert [(s.name, s.hardware_id, s.level) for s in got] == [
        ('l_arm', 'dxl-id-1', ERROR), ('l_forearm', 'dxl-id-2', WARN), ('r_arm', 'dxl-id-3', OK)]
    assert [s.message for s in got] == ['servo does not answer',
                                        'hardware error: overheating, overload', 'ok']
    assert got[0].values == {'id': 1, 'model': 'XM430-W350', 'mode': 'following'}
    assert got[1].values == {'id': 2, 'model': 'XM430-W350', 'mode': 'following',
                             'position': 0.5, 'temperature': 41.0, 'hardware_error': 4}
    assert list(got[2].values) == ['id', 'model', 'mode', 'position', 'velocity', 'voltage']


def test_a_missing_servo_stays_an_error_even_with_an_old_fault():
    state = ArmState(missing=('a',))
    (status,) = joint_statuses([_joint('a', 9)], state, {'a': ['input voltage']}, 'relaxed')
    assert status.level == ERROR and status.values['mode'] == 'relaxed'
