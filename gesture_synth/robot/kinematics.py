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

"""A URDF read into a kinematic tree: joint limits and forward kinematics, without ROS.

Only what the avatar and the servo arms need: ``revolute``, ``continuous``, ``prismatic`` and
``fixed`` joints with ``origin xyz/rpy``, ``axis`` and ``limit``. Forward kinematics is
vectorised over time: T configurations in, one ``(T, 4, 4)`` pose per link out, each
expressed in the root link's frame.
"""

from dataclasses import dataclass
import logging
import os
import xml.etree.ElementTree as ET

import numpy as np

from gesture_synth.errors import ParameterError

logger = logging.getLogger(__name__)

_MOVING = frozenset({'revolute', 'continuous', 'prismatic'})
_KNOWN = _MOVING | {'fixed'}


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint.

    Attributes
    ----------
    name, type, parent, child : str
        As in the URDF (type is revolute, continuous, prismatic or fixed).
    origin : np.ndarray [shape=(4, 4)]
        Pose of the joint frame in the parent link's frame at zero angle.
    axis : np.ndarray [shape=(3,)]
        Unit axis in the joint frame.
    lower, upper : float
        Position limits [rad or m]; ±inf for continuous joints or where the URDF gives none.
    velocity : float
        Velocity limit [rad/s or m/s]; inf where the URDF gives none.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float


@dataclass(frozen=True)
class KinematicModel:
    """A URDF's kinematic tree.

    Attributes
    ----------
    name : str
        The robot's name.
    root : str
        The one link that is nobody's child.
    joints : tuple of UrdfJoint
        Every joint, parents before children (so forward kinematics is one pass).
    links : tuple of str
        Every link.
    """

    name: str
    root: str
    joints: tuple
    links: tuple

    @property
    def moving_joints(self) -> list:
        """The moving (non-fixed: revolute, continuous, prismatic) joints, in tree order.

        The one rule of what moves: what forward kinematics turns, and what player_node
        publishes on joint_states (robot_state_publisher needs every one of them).
        """
        return [j for j in self.joints if j.type in _MOVING]

    @property
    def joint_names(self) -> list:
        """Names of the moving (non-fixed) joints, in tree order: the columns of an array."""
        return [j.name for j in self.moving_joints]

    def joint(self, name: str) -> UrdfJoint:
        """Return the joint called name."""
        for j in self.joints:
            if j.name == name:
                return j
        raise ParameterError(f'The URDF {self.name!r} has no joint {name!r}; '
                             f'it has {[j.name for j in self.joints]}.')


def load_urdf(urdf) -> KinematicModel:
    """Read a URDF (a path, or the XML text itself) into a :class:`KinematicModel`.

    Raises
    ------
    ParameterError
        If the file is missing, not XML, not a robot, has an unknown joint type, or is not a
        tree with one root.
    """
    if isinstance(urdf, KinematicModel):
        return urdf
    text = str(urdf)
    if not text.lstrip().startswith('<'):
        if not os.path.isfile(text):
            raise ParameterError(f'URDF file {text!r} does not exist; give a path to a .urdf '
                                 'file or the XML text.')
        with open(text, encoding='utf-8') as f:
            text = f.read()
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ParameterError(f'The URDF is not well-formed XML: {exc}.') from exc
    if robot.tag != 'robot':
        raise ParameterError(f'The URDF root element is <{robot.tag}>; expected <robot>.')
    links = tuple(link.get('name') for link in robot.findall('link'))
    joints = [_parse_joint(j) for j in robot.findall('joint')]
    children = {j.child for j in joints}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ParameterError(f'The URDF must have exactly one root link; found {roots}.')
    return KinematicModel(robot.get('name', ''), roots[0], _tree_order(joints, roots[0]), links)


def joint_limits(urdf) -> dict:
    """Return ``{joint name: (lower, upper, velocity)}`` of the moving joints of a URDF.

    Units are the URDF's (rad, rad/s for revolute joints); a continuous joint has
    ``(-inf, inf, velocity)``.
    """
    model = load_urdf(urdf)
    return {j.name: (j.lower, j.upper, j.velocity) for j in model.moving_joints}


def collision_boxes(urdf) -> dict:
    """Return ``{link: [(origin, size), ...]}`` of the URDF's box collision geometry.

    ``origin`` [shape=(4, 4)] is the box centre's pose in the link frame, ``size``
    [shape=(3,), m] its edge lengths; links without boxes are left out.
    """
    text = str(urdf)
    if not text.lstrip().startswith('<'):
        with open(text, encoding='utf-8') as f:
            text = f.read()
    out = {}
    for link in ET.fromstring(text).findall('link'):
        for col in link.findall('collision'):
            box = col.find('geometry/box')
            if box is None:
                continue
            origin = np.eye(4)
            o = col.find('origin')
            if o is not None:
                origin[:3, :3] = rpy_matrix(_floats(o.get('rpy', '0 0 0'), 3, 'box rpy'))
                origin[:3, 3] = _floats(o.get('xyz', '0 0 0'), 3, 'box xyz')
            size = _floats(box.get('size'), 3, f'{link.get("name")} box size')
            out.setdefault(link.get('name'), []).append((origin, size))
    return out


def forward_kinematics(model, joint_positions) -> dict:
    """Return the pose of every link in the root frame, for T configurations at once.

    Parameters
    ----------
    model : KinematicModel or str
        The tree (or a URDF path / text, read with :func:`load_urdf`).
    joint_positions : dict or np.ndarray
        Either ``{joint name: angle}`` with scalars or arrays of shape (T,) (a missing joint
        is at 0), or an array of shape (T, n) or (n,) whose columns follow
        ``model.joint_names``. Radians (metres for prismatic joints).

    Returns
    -------
    dict
        ``{link name: pose}``, pose of shape (T, 4, 4), or (4, 4) if every input was a
        scalar / the array was 1-D.
    """
    model = load_urdf(model)
    q, scalar = _positions(model, joint_positions)
    n_t = q.shape[0]
    col = {name: i for i, name in enumerate(model.joint_names)}
    poses = {model.root: np.broadcast_to(np.eye(4), (n_t, 4, 4))}
    for j in model.joints:
        local = np.broadcast_to(j.origin, (n_t, 4, 4))
        if j.type in _MOVING:
            local = local @ _motion(j, q[:, col[j.name]])
        poses[j.child] = poses[j.parent] @ local
    if scalar:
        return {name: p[0].copy() for name, p in poses.items()}
    return {name: np.array(p) for name, p in poses.items()}


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = (float(a) for a in rpy)
    return _rot(2, y) @ _rot(1, p) @ _rot(0, r)


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, k = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(3)
    m[i, i] = m[k, k] = c
    m[i, k], m[k, i] = -s, s
    return m


def _floats(text, n: int, what: str) -> np.ndarray:
    try:
        vals = np.array([float(v) for v in (text or '').split()], dtype=float)
    except ValueError as exc:
        raise ParameterError(f'{what}={text!r} is not {n} numbers.') from exc
    if vals.shape != (n,):
        raise ParameterError(f'{what}={text!r} must be {n} numbers.')
    return vals


def _parse_joint(el) -> UrdfJoint:
    name, kind = el.get('name'), el.get('type')
    if kind not in _KNOWN:
        raise ParameterError(f'Joint {name!r} has type {kind!r}; this reader knows '
                             f'{sorted(_KNOWN)}.')
    origin = np.eye(4)
    o = el.find('origin')
    if o is not None:
        origin[:3, :3] = rpy_matrix(_floats(o.get('rpy', '0 0 0'), 3, f'{name} origin rpy'))
        origin[:3, 3] = _floats(o.get('xyz', '0 0 0'), 3, f'{name} origin xyz')
    a = el.find('axis')
    axis = _floats(a.get('xyz'), 3, f'{name} axis') if a is not None else np.array([1., 0, 0])
    norm = np.linalg.norm(axis)
    if kind in _MOVING and norm == 0:
        raise ParameterError(f'Joint {name!r} has a zero axis; give e.g. xyz="0 0 1".')
    lim = el.find('limit')
    lower, upper, velocity = -np.inf, np.inf, np.inf
    if lim is not None:
        velocity = float(lim.get('velocity', np.inf))
        if kind != 'continuous':
            lower, upper = float(lim.get('lower', 0.0)), float(lim.get('upper', 0.0))
    if lower > upper:
        raise ParameterError(f'Joint {name!r} has lower={lower} > upper={upper}.')
    return UrdfJoint(name, kind, el.find('parent').get('link'), el.find('child').get('link'),
                     origin, axis / (norm or 1.0), lower, upper, velocity)


def _tree_order(joints: list, root: str) -> tuple:
    by_parent = {}
    for j in joints:
        by_parent.setdefault(j.parent, []).append(j)
    ordered, stack = [], [root]
    while stack:
        link = stack.pop()
        for j in by_parent.get(link, []):
            ordered.append(j)
            stack.append(j.child)
    if len(ordered) != len(joints):
        raise ParameterError('The URDF joints do not form one tree under the root link '
                             f'{root!r} (a cycle or a detached part).')
    return tuple(ordered)


def _positions(model: KinematicModel, joint_positions):
    names = model.joint_names
    if isinstance(joint_positions, dict):
        unknown = sorted(set(joint_positions) - set(names))
        if unknown:
            raise ParameterError(f'Unknown joints {unknown}; the URDF moves {names}.')
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in joint_positions.items()}
        scalar = all(np.ndim(v) == 0 for v in joint_positions.values())
        n_t = max([len(v) for v in arrays.values()], default=1)
        q = np.zeros((n_t, len(names)))
        for i, name in enumerate(names):
            if name in arrays:
                q[:, i] = arrays[name]
        return q, scalar
    q = np.asarray(joint_positions, dtype=float)
    scalar = q.ndim == 1
    q = np.atleast_2d(q)
    if q.ndim != 2 or q.shape[1] != len(names):
        raise ParameterError(f'joint_positions has shape {np.shape(joint_positions)}; expected '
                             f'(T, {len(names)}) with columns {names}.')
    return q, scalar


def _motion(j: UrdfJoint, q: np.ndarray) -> np.ndarray:
    """Return the joint's own motion for angles q [shape=(T,)] as (T, 4, 4) transforms."""
    out = np.tile(np.eye(4), (len(q), 1, 1))
    if j.type == 'prismatic':
        out[:, :3, 3] = q[:, None] * j.axis
        return out
    x, y, z = j.axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    out[:, :3, :3] = np.eye(3) + s * k + (1 - c) * (k @ k)  # Rodrigues
    return out
