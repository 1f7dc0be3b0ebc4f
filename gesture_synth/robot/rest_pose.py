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

"""The arms' rest pose: one file, read by everything that holds the arms still.

player_node idles at it and blends into and out of it, speech_gestures' utterances rise
from it and return to it, dynamixel_arms moves slowly to it on its watchdog and at
shutdown, and ``gesture-synth say`` rests at it. One pose for all: with two (the player at
all zeros, the servos at their YAML's shoulder roll 0.1 and elbow 0.3) idle arms held one
pose, then moved to the other at Ctrl-C.

The file (:data:`REST_POSE_FILE` in the package share) maps URDF joint names to angles
[rad] under ``rest_pose:``; a joint it does not name rests at 0 (the avatar's arms hang).
"""

import math
import pathlib
from typing import Mapping, Optional, Sequence, Union

import numpy as np
import yaml

from gesture_synth.errors import ParameterError
from gesture_synth.resources import share_path

#: The shipped rest pose, relative to the package share.
REST_POSE_FILE = 'config/rest_pose.yaml'


def load_rest_pose(path: Optional[Union[str, pathlib.Path]] = None) -> dict:
    """Return ``{URDF joint name: rest angle [rad]}`` of a rest-pose YAML.

    ``path`` '' or None: the shipped :data:`REST_POSE_FILE`. Raises ParameterError, naming
    the file and the entry, for an unreadable file or a value that is not a finite angle.
    """
    path = pathlib.Path(path) if path else share_path(REST_POSE_FILE)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f'cannot read the rest pose {path}: {exc}') from None
    pose = data.get('rest_pose') if isinstance(data, Mapping) else None
    if not isinstance(pose, Mapping):
        raise ParameterError(f'{path} has no `rest_pose:` mapping of URDF joint names to '
                             'angles in rad, e.g. `rest_pose: {left_elbow: 0.3}`')
    out = {}
    for name, q in pose.items():
        if isinstance(q, bool) or not isinstance(q, (int, float)) or not math.isfinite(q):
            raise ParameterError(f'{path}: rest_pose.{name} = {q!r} is not a finite angle '
                                 'in rad')
        out[str(name)] = float(q)
    return out


def rest_vector(joint_names: Sequence[str], pose: Mapping[str, float],
                limits: Optional[Sequence[tuple]] = None) -> np.ndarray:
    """Return the rest angles of ``joint_names`` in order [shape=(n_joints,), rad].

    For the consumers that know every joint of the URDF (the player, the say node): a pose
    entry for a joint they lack is a typo or another robot's file, and raises
    ParameterError naming it; so does a rest angle outside ``limits`` (one ``(lower,
    upper)`` [rad] per joint), which the arms could not hold.
    """
    unknown = sorted(set(pose) - set(joint_names))
    if unknown:
        raise ParameterError(f'the rest pose names {unknown}, which are not joints here '
                             f'({list(joint_names)}); fix the names in its file')
    rest = np.array([pose.get(name, 0.0) for name in joint_names], dtype=float)
    for name, q, (lo, hi) in zip(joint_names, rest, limits or ()):
        if not lo <= q <= hi:
            raise ParameterError(f'the rest pose puts {name} at {q:g} rad, outside its '
                                 f'limits [{lo:g}, {hi:g}]; move it inside')
    return rest
