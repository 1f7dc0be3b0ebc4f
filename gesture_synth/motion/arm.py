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

"""Arm joint angles from motion capture, and the gesture features of §2.2 (eq. 6–7).

The paper analyses four joints, left arm, left forearm, right arm and right forearm, each as
three Euler angles ``θ_k^i`` and their first derivatives. :func:`arm_motion` takes them out
of a BVH of any skeleton (in each joint's own channel order), converts them to radians and
resamples them to the motion grid (30 fps); :func:`gesture_features` builds eq. 6–7;
:func:`apply_arm_motion` puts a (synthesized) arm motion back on a skeleton for viewing.
"""

from dataclasses import dataclass
import logging

import numpy as np

from gesture_synth.motion.bvh import Bvh, BvhJoint
from gesture_synth.errors import MotionError, ParameterError
from gesture_synth.timing import MOTION_FPS
from gesture_synth.motion.trajectory import Trajectory

logger = logging.getLogger(__name__)

#: The four joints of §2.2, in the order of eq. 7 (names of the ZEGGS/Mixamo skeletons).
DEFAULT_ARM_JOINTS = ('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')
_REST_MODES = frozenset({'reference', 'zero'})
#: Relative frame-rate difference below which a take is treated as already on the grid.
_SAME_RATE_RTOL = 1e-3


@dataclass
class ArmMotion:
    """Euler angles of the arm joints on a uniform time grid.

    Attributes
    ----------
    joint_names : tuple of str
        Joint names as in the source skeleton (four for the paper's model, eq. 7 order).
    channel_orders : tuple of str
        Per joint, the axes of its three angles in order, e.g. ``'ZYX'`` (the BVH channel
        order, i.e. intrinsic rotations ``R = R_Z R_Y R_X``).
    angles : np.ndarray [shape=(n_frames, n_joints, 3), rad]
        ``angles[k, i, a]`` is the angle about axis ``channel_orders[i][a]`` of joint i at
        frame k; continuous in time (unwrapped, no ±π jumps).
    fps : float
        Frame rate [frames/s].
    """

    joint_names: tuple
    channel_orders: tuple
    angles: np.ndarray
    fps: float = MOTION_FPS

    def __post_init__(self):
        self.joint_names = tuple(self.joint_names)
        self.channel_orders = tuple(self.channel_orders)
        self.angles = np.asarray(self.angles, dtype=float)
        n = len(self.joint_names)
        if self.angles.ndim != 3 or self.angles.shape[1:] != (n, 3):
            raise ParameterError(f'ArmMotion angles have shape {self.angles.shape}; '
                                 f'expected (n_frames, {n}, 3).')
        if len(self.channel_orders) != n or any(
                sorted(o) != ['X', 'Y', 'Z'] for o in self.channel_orders):
            raise ParameterError(f'channel_orders {self.channel_orders} must give one '
                                 f'permutation of "XYZ" per joint ({n} joints).')
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ParameterError(f'fps={self.fps!r} must be positive, e.g. 30.')

    def __len__(self) -> int:
        return int(self.angles.shape[0])

    @property
    def times(self) -> np.ndarray:
        """Frame times [shape=(n_frames,), s]."""
        return np.arange(len(self)) / self.fps

    def channel_names(self) -> list:
        """Return one name per angle, e.g. ``'LeftArm_Zrotation'`` [len = 3·n_joints]."""
        return [f'{j}_{a}rotation' for j, o in zip(self.joint_names, self.channel_orders)
                for a in o]

    def to_trajectory(self) -> Trajectory:
        """Return the angles as a Trajectory (joints named by :meth:`channel_names`)."""
        return Trajectory(self.channel_names(), self.times,
                          self.angles.reshape(len(self), -1))

    @classmethod
    def from_trajectory(cls, traj: Trajectory, channel_orders, *, fps: float = MOTION_FPS):
        """Build an ArmMotion from a Trajectory named as by :meth:`channel_names`.

        The trajectory is sampled on a uniform grid at fps from its first to its last time.
        """
        names = list(traj.joint_names)
        if len(names) % 3 or len(names) // 3 != len(channel_orders):
            raise ParameterError(f'{len(names)} trajectory joints do not make '
                                 f'{len(channel_orders)} joints of 3 angles.')
        joints = tuple(n.rsplit('_', 1)[0] for n in names[::3])
        n = int(np.floor((traj.times[-1] - traj.times[0]) * fps + 1e-9)) + 1
        pos = traj.sample(traj.times[0] + np.arange(n) / fps)
        return cls(joints, tuple(channel_orders), pos.reshape(n, len(joints), 3), fps)


def arm_motion(bvh: Bvh, *, joints=DEFAULT_ARM_JOINTS, fps: float = MOTION_FPS) -> ArmMotion:
    """Take the arm joint angles out of a BVH and resample them to fps (§2.2).

    Parameters
    ----------
    bvh : Bvh
        A take of any skeleton; its rotation channels are read in their own order.
    joints : sequence of str
        Names of the joints to use, in eq. 7 order (left arm, left forearm, right arm,
        right forearm). Pass your skeleton's names if they differ, e.g.
        ``joints=('l_upperarm', 'l_forearm', 'r_upperarm', 'r_forearm')``.
    fps : float
        Output frame rate [frames/s].

    Returns
    -------
    ArmMotion
        Angles in radians [shape=(n_out, len(joints), 3)], ``n_out = floor(duration·fps) + 1``.

    Notes
    -----
    Resampling works on Euler angles: each angle is unwrapped over time (no ±180° jumps) and
    then interpolated by a not-a-knot cubic spline at the new frame times (linear if there
    are fewer than 4 frames). Slerp would be the alternative; Euler splines are chosen
    because eq. 6–7 are defined on the Euler angles themselves, so interpolating them keeps
    the features smooth, and at mocap rates the difference is far below capture noise.
    A take whose rate is within 0.1% of fps is relabelled, not resampled.
    """
    joints = tuple(joints)
    if not joints:
        raise ParameterError('joints is empty; pass e.g. DEFAULT_ARM_JOINTS.')
    if not (np.isfinite(fps) and fps > 0):
        raise ParameterError(f'fps={fps!r} must be positive, e.g. {MOTION_FPS}.')
    have = set(bvh.joint_names)
    missing = [j for j in joints if j not in have]
    if missing:
        raise MotionError(
            f'The BVH has no joint(s) {", ".join(map(repr, missing))}. Its joints are: '
            f'{", ".join(bvh.joint_names)}. Pass the names of your skeleton\'s upper-arm and '
            f'forearm joints (left arm, left forearm, right arm, right forearm) with joints=.')
    orders, cols = [], []
    for name in joints:
        j = bvh.joint(name)
        order = j.rotation_order
        if sorted(order) != ['X', 'Y', 'Z']:
            raise MotionError(f'Joint {name!r} has channels {j.channels}; need exactly one '
                              'X, Y and Z rotation channel.')
        orders.append(order)
        cols.append(bvh.rotation_index(name))
    if bvh.n_frames == 0:
        raise MotionError('The BVH has no frames.')
    ang = np.deg2rad(bvh.frames[:, np.concatenate(cols)])
    ang = np.unwrap(ang, axis=0)
    ang = resample_angles(ang, bvh.fps, fps)
    return ArmMotion(joints, tuple(orders), ang.reshape(len(ang), len(joints), 3), fps)


def resample_angles(angles: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """Resample continuous (unwrapped) angles from fps_in to fps_out by cubic splines.

    Parameters
    ----------
    angles : np.ndarray [shape=(n, m), rad]
        Unwrapped angles, one column per channel.
    fps_in, fps_out : float
        Input and output frame rates [frames/s].

    Returns
    -------
    np.ndarray [shape=(floor((n-1)·fps_out/fps_in) + 1, m), rad]
    """
    n = len(angles)
    if abs(fps_in - fps_out) <= _SAME_RATE_RTOL * fps_out or n == 1:
        return angles.copy()
    duration = (n - 1) / fps_in
    t_out = np.arange(int(np.floor(duration * fps_out + 1e-9)) + 1) / fps_out
    t_in = np.arange(n) / fps_in
    if n < 4:
        return np.stack([np.interp(t_out, t_in, a) for a in angles.T], axis=1)
    logger.debug('resampling %d frames from %.3f to %.3f fps', n, fps_in, fps_out)
    from scipy.interpolate import CubicSpline   # here: synthesis never resamples a take
    return CubicSpline(t_in, angles, axis=0)(t_out)


def gesture_features(motion: ArmMotion) -> np.ndarray:
    """Return the gesture feature vectors of eq. 6–7.

    Per joint i, ``f_k^{Ji} = [θ_k^i, Δθ_k^i]`` (eq. 6): its three angles (in the joint's
    channel order) then their first derivatives; the joints are concatenated in order
    (eq. 7). The derivative is the central difference ``Δθ_k = (θ_{k+1} - θ_{k-1})·fps/2``
    (one-sided ``(θ_1 - θ_0)·fps`` and ``(θ_{T-1} - θ_{T-2})·fps`` at the ends), i.e.
    ``numpy.gradient`` in rad/s.

    Parameters
    ----------
    motion : ArmMotion
        Angles [shape=(T, n_joints, 3), rad].

    Returns
    -------
    np.ndarray [shape=(T, 6·n_joints)]
        Columns ``6i..6i+2``: angles of joint i [rad]; ``6i+3..6i+5``: derivatives [rad/s].
        (T, 24) for the four arm joints.
    """
    ang = motion.angles
    if len(ang) < 2:
        raise ParameterError(f'gesture_features needs at least 2 frames, got {len(ang)}.')
    vel = np.gradient(ang, 1.0 / motion.fps, axis=0)
    return np.concatenate([ang, vel], axis=2).reshape(len(ang), -1)


def apply_arm_motion(template: Bvh, motion: ArmMotion, *, rest: str = 'reference') -> Bvh:
    """Put an arm motion on a skeleton: a BVH to view a synthesized gesture sequence.

    Parameters
    ----------
    template : Bvh
        The skeleton (its hierarchy is copied; frames give the reference pose).
    motion : ArmMotion
        Arm angles; each joint's angles are converted to the template joint's channel order
        if the two differ (same rotation, other Euler order).
    rest : {'reference', 'zero'}
        What the other joints do: hold the template's first frame, or zero rotation (the
        root's position channels keep the first frame's values so the body stays in place).

    Returns
    -------
    Bvh
        ``len(motion)`` frames at ``motion.fps``; rotations in degrees.
    """
    if rest not in _REST_MODES:
        raise ParameterError(f'rest={rest!r}; expected one of {sorted(_REST_MODES)}.')
    if template.n_frames == 0:
        raise MotionError('The template BVH has no frames to take a reference pose from.')
    base = template.frames[0].copy()
    if rest == 'zero':
        for name in template.joint_names:
            base[template.rotation_index(name)] = 0.0
    frames = np.tile(base, (len(motion), 1))
    for i, name in enumerate(motion.joint_names):
        if name not in template.joint_names:
            raise MotionError(f'The template skeleton has no joint {name!r}; its joints are: '
                              f'{", ".join(template.joint_names)}.')
        joint: BvhJoint = template.joint(name)
        order = joint.rotation_order
        if sorted(order) != ['X', 'Y', 'Z']:
            raise MotionError(f'Template joint {name!r} has channels {joint.channels}; need '
                              'one X, Y and Z rotation channel.')
        ang = motion.angles[:, i, :]
        if order != motion.channel_orders[i] and len(ang):
            from scipy.spatial.transform import Rotation   # here: most skeletons agree
            ang = Rotation.from_euler(motion.channel_orders[i], ang).as_euler(order)
            ang = np.unwrap(ang, axis=0)
        frames[:, template.rotation_index(name)] = np.rad2deg(ang)
    return Bvh(template.joints, 1.0 / motion.fps, frames)
