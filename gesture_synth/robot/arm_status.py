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

"""Each joint of a servo arm as a status line: how it is, and what was measured (no ROS).

dynamixel_arms publishes one diagnostic status per joint from these: :data:`ERROR` when its
servo does not answer, :data:`WARN` with the names of the hardware error it reports (the
:class:`~gesture_synth.robot.safety.ArmSupervisor`'s ``faults``), else :data:`OK`; the
values are the servo's id and model, the supervisor's mode, and what the last read measured
of it (:data:`MEASURED`).
"""

from dataclasses import dataclass
from typing import List

#: The levels of a joint's status.
OK, WARN, ERROR = 'ok', 'warn', 'error'
#: The fields of an :class:`~gesture_synth.robot.arm.ArmState` shown, where it has the joint.
MEASURED = ('position', 'velocity', 'voltage', 'temperature', 'hardware_error')


@dataclass
class JointStatus:
    """One joint's status: its name, the servo's id, a level, a message and the values."""

    name: str
    hardware_id: str
    level: str
    message: str
    values: dict


def joint_statuses(joints, state, faults: dict, mode: str) -> List[JointStatus]:
    """Return the status of every configured joint, in order.

    Parameters
    ----------
    joints : sequence of JointConfig
        The arm's joints (``name``, ``dxl_id``, ``model``).
    state : ArmState
        The last read.
    faults : dict
        Joint name -> names of its hardware error (the supervisor's ``faults``).
    mode : str
        The supervisor's mode.
    """
    out = []
    for j in joints:
        values = {'id': j.dxl_id, 'model': j.model, 'mode': mode}
        if j.name in state.missing:
            level, message = ERROR, 'servo does not answer'
        elif j.name in faults:
            level, message = WARN, 'hardware error: ' + ', '.join(faults[j.name])
        else:
            level, message = OK, 'ok'
        for key in MEASURED:
            if j.name in getattr(state, key):
                values[key] = getattr(state, key)[j.name]
        out.append(JointStatus(j.name, f'dxl-id-{j.dxl_id}', level, message, values))
    return out
