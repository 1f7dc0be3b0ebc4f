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

"""Retargeting: the model's BVH arm angles to the joints of a URDF (avatar or servo arms).

The model speaks the motion-capture skeleton's language (§2.2): per arm, the upper arm's and
the forearm's rotation relative to their parents, as Euler angles in the BVH channel order
(``LeftArm_Zrotation``, ``LeftArm_Yrotation``, ``LeftArm_Xrotation`` means
``R = R_Z R_Y R_X``). A URDF arm has other axes, another zero pose and limits. Per arm:

1. The BVH rotations become matrices (channel order honoured) and are turned into the URDF
   frame (``C``: BVH is x left, y up, z forward; REP 103 is x forward, y left, z up).
2. The zero poses differ: BVH zero is the T-pose (the bone along its OFFSET, e.g. +X for
   LeftArm), URDF zero hangs the arm down. ``Q`` is the smallest rotation taking the URDF
   bone direction (-z) onto the BVH one; the upper arm's orientation is
   ``M = C R_arm Cᵀ Q`` and the forearm's, relative to the upper arm,
   ``F = Qᵀ C R_forearm Cᵀ Q``.
3. ``M`` is decomposed exactly into the shoulder's three URDF axes (Euler angles in the
   URDF's joint order) and ``F`` into elbow and forearm roll (the third component, a
   sideways bend that an elbow cannot make, is dropped: the forearm keeps its direction's
   projection onto the elbow plane).
4. Per joint: ``q = sign · scale · angle + offset``; then ``q = neutral + amplitude ·
   (q − neutral)``; then clamped to the URDF limits.

The BVH parents of the arm (clavicle, spine) are not in the model; the arm is taken relative
to an upright torso.
"""

from dataclasses import dataclass, field
import logging
import pathlib
import warnings

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import collision_boxes, forward_kinematics, load_urdf
from gesture_synth.robot.rotations import (euler_from_matrices, matrices_from_euler,
                                           matrix_from_rotvec)
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.resources import share_path

logger = logging.getLogger(__name__)

#: BVH (x left, y up, z forward) to REP 103 (x forward, y left, z up): v_urdf = C v_bvh.
BVH_TO_URDF = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Direction of an arm bone in the URDF zero pose (hanging down).
URDF_BONE = np.array([0.0, 0.0, -1.0])
_AXES = 'XYZ'
#: Largest robot-side gain on the motion around the URDF neutral pose. Not the synthesis's
#: ``amplitude`` (phrase scaling around the pool mean pose, :mod:`gesture_synth.synthesis.
#: amplitude`): the two are different facts, and multiply.
MAX_AMPLITUDE = 3.0
#: The shipped avatar and its retargeting file (share files).
AVATAR_URDF, RETARGET_CONFIG = 'urdf/avatar.urdf', 'config/retarget.yaml'


@dataclass
class JointMap:
    """How one URDF joint follows its decomposed angle: ``sign · scale · angle + offset``.

    ``neutral`` [rad] is the pose that ``amplitude`` scales the motion around.
    """

    sign: float = 1.0
    scale: float = 1.0
    offset: float = 0.0
    neutral: float = 0.0


@dataclass
class ArmChain:
    """One arm: its two BVH joints, its bone direction in the BVH zero pose, its URDF joints."""

    upper_arm: str
    forearm: str
    bone_axis: tuple
    shoulder: tuple
    elbow: str
    forearm_roll: str


@dataclass
class Retargeter:
    """Map a Trajectory of BVH arm channels to one of URDF joint angles (see module doc).

    Parameters
    ----------
    urdf : str
        Path (or XML text) of the target URDF; its limits clamp the result.
    chains : list of ArmChain
        The arms to drive.
    joints : dict
        ``{URDF joint name: JointMap}``; a joint not given gets ``JointMap()``.
    amplitude : float
        Gain on the motion around the neutral pose (1 = as the model made it, 0 = stand still).
    avoid_link : str or None
        A link whose collision boxes the hands must stay out of (``'torso'``): the mocap
        actor's torso bends and is slimmer at the waist than a rigid avatar's, so a hand that
        rested on the actor's belly would sink into the avatar. Such frames get more
        shoulder roll (the arm swings out) until the hand link clears the boxes by
        ``avoid_margin`` [m]. None turns this off.
    avoid_margin : float
        Clearance [m] kept between the hand link origin and the boxes.
    """

    urdf: str
    chains: list
    joints: dict = field(default_factory=dict)
    amplitude: float = 1.0
    avoid_link: str = None
    avoid_margin: float = 0.03

    def __post_init__(self):
        self.model_ = load_urdf(self.urdf)
        if not (np.isfinite(self.amplitude) and 0.0 <= self.amplitude <= MAX_AMPLITUDE):
            raise ParameterError(f'amplitude={self.amplitude!r} must be in '
                                 f'[0, {MAX_AMPLITUDE:g}], e.g. 1.0.')
        self.joints = {k: v if isinstance(v, JointMap) else JointMap(**v)
                       for k, v in self.joints.items()}
        self.plans_ = [self._plan(c) for c in self.chains]
        self.joint_names_ = [n for p in self.plans_ for n in p['names']]
        lim = {j.name: (j.lower, j.upper) for j in self.model_.joints}
        self.lower_ = np.array([lim[n][0] for n in self.joint_names_])
        self.upper_ = np.array([lim[n][1] for n in self.joint_names_])
        self.neutral_ = np.clip([self._map(n).neutral for n in self.joint_names_],
                                self.lower_, self.upper_)
        self.boxes_ = []
        if self.avoid_link:
            self.boxes_ = collision_boxes(self.urdf).get(self.avoid_link, [])
            if not self.boxes_:
                raise ParameterError(f'avoid_link={self.avoid_link!r} has no collision box in '
                                     'the URDF; name a link with <collision><box>, or None.')
            self.boxes_ = [(forward_kinematics(self.model_, {})[self.avoid_link] @ o, sz)
                           for o, sz in self.boxes_]

    @classmethod
    def from_yaml(cls, path, urdf_path=None, **overrides) -> 'Retargeter':
        """Build a Retargeter from a YAML mapping (``config/retarget.yaml``).

        ``urdf_path`` overrides the file's ``urdf`` key; other keyword arguments override
        top-level keys (e.g. ``amplitude=0.5``).
        """
        import yaml
        with open(path, encoding='utf-8') as f:
            cfg = yaml.safe_load(f) or {}
        cfg.update(overrides)
        urdf = urdf_path or cfg.get('urdf')
        if not urdf:
            raise ParameterError(f'{path}: no urdf given; pass urdf_path= or set "urdf:".')
        try:
            chains = [ArmChain(c['upper_arm'], c['forearm'], tuple(c['bone_axis']),
                               tuple(c['shoulder']), c['elbow'], c['forearm_roll'])
                      for c in cfg['chains'].values()]
        except (KeyError, TypeError) as exc:
            raise ParameterError(f'{path}: each chain needs upper_arm, forearm, bone_axis, '
                                 f'shoulder (3 joints), elbow, forearm_roll ({exc}).') from exc
        avoid = cfg.get('avoid') or {}
        return cls(str(urdf), chains, dict(cfg.get('joints') or {}),
                   float(cfg.get('amplitude', 1.0)), avoid.get('link'),
                   float(avoid.get('margin', 0.03)))

    @property
    def joint_names(self) -> list:
        """The URDF joints of the output, in order."""
        return list(self.joint_names_)

    def apply(self, traj: Trajectory) -> Trajectory:
        """Return ``traj`` (BVH arm channels, radians) as URDF joint angles [rad], clamped."""
        cols = {name: i for i, name in enumerate(traj.joint_names)}
        out = [self._chain_angles(p, traj.positions, cols) for p in self.plans_]
        q = np.concatenate(out, axis=1) if out else np.zeros((len(traj), 0))
        q = self.neutral_ + self.amplitude * (q - self.neutral_)
        q = np.clip(q, self.lower_, self.upper_)
        if self.boxes_:
            q = self._avoid(q)
        return Trajectory(self.joint_names, traj.times.copy(), q, traj.labels.copy())

    def hand_clearance(self, q: np.ndarray) -> np.ndarray:
        """Signed distance [m] of each hand link outside the avoided boxes [shape=(T, n_arms)].

        Negative inside. ``q`` [shape=(T, n_joints), rad] has the columns of joint_names.
        """
        poses = forward_kinematics(self.model_, dict(zip(self.joint_names_, q.T)))
        out = np.full((len(q), len(self.plans_)), np.inf)
        for a, plan in enumerate(self.plans_):
            hand = poses[plan['hand']][:, :3, 3]
            for origin, size in self.boxes_:
                local = (hand - origin[:3, 3]) @ origin[:3, :3]
                out[:, a] = np.minimum(out[:, a], _box_distance(local, size / 2))
        return out

    def _avoid(self, q: np.ndarray, step: float = 0.02, max_steps: int = 150) -> np.ndarray:
        """Swing arms out at the shoulder roll where a hand is in the boxes (see avoid_link)."""
        q = q.copy()
        for a, plan in enumerate(self.plans_):
            col = self.joint_names_.index(plan['names'][1])
            frames = np.arange(len(q))
            for _ in range(max_steps):
                bad = self.hand_clearance(q[frames])[:, a] < self.avoid_margin
                frames = frames[bad]
                if not len(frames):
                    break
                q[frames, col] = np.clip(q[frames, col] + step * plan['out'],
                                         self.lower_[col], self.upper_[col])
            else:
                warnings.warn(f'{len(frames)} frames keep a hand within {self.avoid_margin} m '
                              f'of {self.avoid_link!r} at the limit of {plan["names"][1]!r}.',
                              stacklevel=3)
        return q

    def _map(self, name: str) -> JointMap:
        return self.joints.get(name, JointMap())

    def _plan(self, chain: ArmChain) -> dict:
        """Read the URDF axes of one arm and check that the decomposition fits them."""
        names = list(chain.shoulder) + [chain.elbow, chain.forearm_roll]
        if len(chain.shoulder) != 3:
            raise ParameterError(f'shoulder={chain.shoulder} must name 3 URDF joints.')
        js = [self.model_.joint(n) for n in names]
        for parent, child in zip(js[:-1], js[1:]):
            if child.parent != parent.child:
                raise ParameterError(f'URDF joint {child.name!r} does not follow '
                                     f'{parent.name!r}; list the arm joints root to hand.')
        for j in js[1:]:
            if not np.allclose(j.origin[:3, :3], np.eye(3)):
                raise ParameterError(f'URDF joint {j.name!r} has a rotated origin; the '
                                     'retargeter needs rpy="0 0 0" inside an arm.')
        axes, signs = zip(*(_axis_letter(j) for j in js))
        if len(set(axes[:3])) != 3 or axes[3] == axes[4]:
            raise ParameterError(f'Arm joints {names} have axes {axes}: the shoulder needs '
                                 'three different axes, elbow and roll two.')
        mount = forward_kinematics(self.model_, {})[js[0].parent][:3, :3] @ js[0].origin[:3, :3]
        missing = (set(_AXES) - {axes[3], axes[4]}).pop()
        hand = _end_link(self.model_, js[-1].child)
        return {'hand': hand, 'out': self._outward(js[1], hand), 'names': names,
                'chain': chain, 'mount': mount, 'q_rest': _rest(chain.bone_axis),
                'shoulder_seq': ''.join(axes[:3]), 'forearm_seq': axes[3] + missing + axes[4],
                'signs': np.array(signs)}

    def _outward(self, joint, hand: str) -> float:
        """Return +1 or -1: the direction of joint that moves the hand away from the body."""
        def lateral(angle):
            p = forward_kinematics(self.model_, {joint.name: angle})
            return abs(p[hand][1, 3] - p[self.model_.root][1, 3])
        return 1.0 if lateral(0.1) > lateral(-0.1) else -1.0

    def _chain_angles(self, plan: dict, pos: np.ndarray, cols: dict) -> np.ndarray:
        chain = plan['chain']
        r_arm = _bvh_rotation(chain.upper_arm, pos, cols)
        r_fore = _bvh_rotation(chain.forearm, pos, cols)
        c, q, mount = BVH_TO_URDF, plan['q_rest'], plan['mount']
        upper = mount.T @ c @ r_arm @ c.T @ q           # M, in the shoulder mount frame
        fore = q.T @ c @ r_fore @ c.T @ q               # F, in the upper-arm frame
        # at a decomposition's singularity (gimbal lock) one of the equal solutions is
        # taken (robot.rotations); the motion through it is still exact
        sh = euler_from_matrices(plan['shoulder_seq'], upper)
        fa = euler_from_matrices(plan['forearm_seq'], fore)[:, [0, 2]]
        angles = np.concatenate([sh, fa], axis=1) * plan['signs']
        angles = np.unwrap(angles, axis=0) if len(angles) > 1 else angles
        maps = [self._map(n) for n in plan['names']]
        sign = np.array([m.sign * m.scale for m in maps])
        offset = np.array([m.offset for m in maps])
        return angles * sign + offset


def _end_link(model, link: str) -> str:
    """Follow fixed joints from link to the last link (the hand)."""
    nxt = [j for j in model.joints if j.parent == link and j.type == 'fixed']
    return _end_link(model, nxt[0].child) if len(nxt) == 1 else link


def _box_distance(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance of points p [shape=(T, 3)] to a centred box (negative inside)."""
    d = np.abs(p) - half
    return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)


def _axis_letter(joint) -> tuple:
    """Return ('X'|'Y'|'Z', ±1) for a joint whose axis is a signed coordinate axis."""
    k = int(np.argmax(np.abs(joint.axis)))
    if joint.type not in ('revolute', 'continuous') or not np.isclose(abs(joint.axis[k]), 1.0):
        raise ParameterError(f'URDF joint {joint.name!r} (type {joint.type}, axis '
                             f'{joint.axis.tolist()}) must be revolute about ±x, ±y or ±z.')
    return _AXES[k], float(np.sign(joint.axis[k]))


def _rest(bone_axis) -> np.ndarray:
    """Q: the smallest rotation taking the URDF zero bone (-z) onto the BVH zero bone."""
    target = BVH_TO_URDF @ np.asarray(bone_axis, dtype=float)
    norm = np.linalg.norm(target)
    if target.shape != (3,) or norm == 0:
        raise ParameterError(f'bone_axis={bone_axis!r} must be a non-zero 3-vector (the '
                             'direction of the child OFFSET in the BVH, e.g. [1, 0, 0]).')
    target = target / norm
    axis = np.cross(URDF_BONE, target)
    angle = np.arctan2(np.linalg.norm(axis), URDF_BONE @ target)
    if np.linalg.norm(axis) < 1e-12:
        axis = np.array([1.0, 0.0, 0.0])  # parallel or opposite: any perpendicular axis
    return matrix_from_rotvec(axis / np.linalg.norm(axis) * angle)


def _bvh_rotation(joint: str, pos: np.ndarray, cols: dict) -> np.ndarray:
    """Return the joint's rotation matrices over time [shape=(T, 3, 3)] from its channels."""
    found = sorted((cols[f'{joint}_{a}rotation'], a) for a in _AXES
                   if f'{joint}_{a}rotation' in cols)
    if len(found) != 3:
        raise ParameterError(f'The trajectory lacks channels of {joint!r}: expected '
                             f'{joint}_Zrotation, {joint}_Yrotation, {joint}_Xrotation; '
                             f'it has {sorted(cols)}.')
    order = ''.join(a for _, a in found)  # BVH channel order: R = R_order[0] R_.. R_..
    return matrices_from_euler(order, pos[:, [i for i, _ in found]])


def avatar_retargeter(urdf=None, config=None) -> tuple:
    """Return ``(Retargeter, URDF path)`` for a URDF and retargeting YAML.

    Either may be None for the shipped one (AVATAR_URDF, RETARGET_CONFIG): the one home of
    these defaults for the commands that render or export a performance.
    """
    urdf = pathlib.Path(urdf) if urdf else share_path(AVATAR_URDF)
    return Retargeter.from_yaml(config or share_path(RETARGET_CONFIG), str(urdf)), urdf
