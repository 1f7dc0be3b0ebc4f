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

"""Rotation matrices to and from intrinsic Tait-Bryan angles, and from rotation vectors.

The retargeting (BVH joint rotations -> URDF joint angles) needs only these, for sequences
of three different axes ('ZYX', 'XZY', ...; upper case: intrinsic, each rotation about the
axis as already rotated, as in BVH and scipy's ``Rotation.from_euler('ZYX', ...)``). They
are written here so that planning an utterance does not import ``scipy.spatial`` (0.3-1 s
on a 2-core machine, issue 22). At a gimbal lock (middle angle within 1e-7 rad of ±90°)
the third angle is set to 0 and the first carries the whole turn, as scipy does.
"""

import numpy as np

from gesture_synth.errors import ParameterError

_AXIS = {'X': 0, 'Y': 1, 'Z': 2}
#: |cos(middle angle)| below which the first and third axes are taken as aligned (scipy's).
_GIMBAL_EPS = 1e-7


def _sequence(seq: str) -> tuple:
    """Return (i, j, k, sign) of a Tait-Bryan sequence; sign +1 for XYZ, YZX, ZXY."""
    if (not isinstance(seq, str) or len(seq) != 3 or set(seq) - set(_AXIS)
            or len(set(seq)) != 3):
        raise ParameterError(f'seq={seq!r} must be three different axes in upper case '
                             '(intrinsic), e.g. ZYX')
    i, j, k = (_AXIS[a] for a in seq)
    return i, j, k, (1.0 if (j - i) % 3 == 1 else -1.0)


def axis_matrices(axis: int, angles) -> np.ndarray:
    """Return rotations about one coordinate axis (0, 1, 2) [shape=(n, 3, 3)]."""
    a = np.asarray(angles, dtype=float).reshape(-1)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros((len(a), 3, 3))
    j, k = (axis + 1) % 3, (axis + 2) % 3
    out[:, axis, axis] = 1.0
    out[:, j, j] = out[:, k, k] = c
    out[:, j, k], out[:, k, j] = -s, s
    return out


def matrices_from_euler(seq: str, angles) -> np.ndarray:
    """Return R = R_seq[0](a0) R_seq[1](a1) R_seq[2](a2) [shape=(n, 3, 3)].

    ``angles`` [shape=(n, 3) or (3,), rad], in the order of ``seq``.
    """
    i, j, k, _ = _sequence(seq)
    a = np.asarray(angles, dtype=float).reshape(-1, 3)
    return axis_matrices(i, a[:, 0]) @ axis_matrices(j, a[:, 1]) @ axis_matrices(k, a[:, 2])


def euler_from_matrices(seq: str, r) -> np.ndarray:
    """Return the intrinsic angles of rotation matrices [shape=(n, 3), rad].

    The middle angle is in [-π/2, π/2], the others in (-π, π]; ``r`` [shape=(n, 3, 3) or
    (3, 3)] must be rotation matrices (orthonormal, determinant +1).
    """
    i, j, k, s = _sequence(seq)
    r = np.asarray(r, dtype=float).reshape(-1, 3, 3)
    cos_mid = np.hypot(r[:, i, i], r[:, i, j])
    mid = np.arctan2(s * r[:, i, k], cos_mid)
    first = np.arctan2(-s * r[:, j, k], r[:, k, k])
    third = np.arctan2(-s * r[:, i, j], r[:, i, i])
    lock = cos_mid < _GIMBAL_EPS
    if lock.any():   # R = R_i(first) R_j(mid): its j-th column is R_i(first)'s
        third[lock] = 0.0
        first[lock] = np.arctan2(s * r[lock, k, j], r[lock, j, j])
    return np.stack([first, mid, third], axis=1)


def matrix_from_rotvec(rotvec) -> np.ndarray:
    """Return the rotation by |v| radians about v (Rodrigues' formula) [shape=(3, 3)]."""
    v = np.asarray(rotvec, dtype=float).reshape(3)
    angle = float(np.linalg.norm(v))
    if angle == 0.0:
        return np.eye(3)
    x, y, z = v / angle
    cross = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross
