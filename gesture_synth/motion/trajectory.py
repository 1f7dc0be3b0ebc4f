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

"""A joint trajectory: named joints, sample times and angles; what every stage hands on."""

from dataclasses import dataclass, field

import numpy as np

from gesture_synth.errors import ParameterError


@dataclass
class Trajectory:
    """Joint angles over time.

    Attributes
    ----------
    joint_names : list of str
        One name per column of positions.
    times : np.ndarray [shape=(n,), s]
        Sample times, strictly increasing, relative to the start of the speech.
    positions : np.ndarray [shape=(n, len(joint_names)), rad]
        Joint angles.
    labels : np.ndarray [shape=(n,), int], optional
        The gesture class that each sample belongs to (-1 where unknown).
    """

    joint_names: list
    times: np.ndarray
    positions: np.ndarray
    labels: np.ndarray = field(default=None)

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float)
        self.positions = np.asarray(self.positions, dtype=float).reshape(
            len(self.times), len(self.joint_names))
        if self.labels is None:
            self.labels = np.full(len(self.times), -1, dtype=int)
        self.labels = np.asarray(self.labels, dtype=int)
        if len(self.times) > 1 and np.any(np.diff(self.times) <= 0):
            raise ParameterError('Trajectory times must be strictly increasing.')

    def __len__(self) -> int:
        return len(self.times)

    @property
    def duration_s(self) -> float:
        """Time of the last sample [s] (0 for an empty trajectory)."""
        return float(self.times[-1]) if len(self.times) else 0.0

    def sample(self, t_s) -> np.ndarray:
        """Linearly interpolate the positions at times t_s [shape=(m, n_joints), rad]."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        return np.stack([np.interp(t, self.times, self.positions[:, j])
                         for j in range(self.positions.shape[1])], axis=1)


def join_trajectories(parts: list, joint_names) -> Trajectory:
    """Join consecutive trajectory pieces (same joints, increasing times) into one."""
    parts = [p for p in parts if len(p)]
    if not parts:
        return Trajectory(list(joint_names), np.zeros(0), np.zeros((0, len(joint_names))))
    for p in parts:
        if list(p.joint_names) != list(joint_names):
            raise ParameterError('Cannot join trajectories of different joints: '
                                 f'{list(p.joint_names)} vs {list(joint_names)}.')
    return Trajectory(list(joint_names), np.concatenate([p.times for p in parts]),
                      np.concatenate([p.positions for p in parts]),
                      np.concatenate([p.labels for p in parts]))


def slew_limit(frames: np.ndarray, max_step: np.ndarray, prev: np.ndarray = None) -> np.ndarray:
    """Return ``frames`` with no step larger than ``max_step`` [rad], from ``prev`` if given.

    Parameters
    ----------
    frames : np.ndarray [shape=(n, n_channels), rad]
    max_step : float or np.ndarray [shape=(n_channels,), rad]
        Largest change per sample of each channel.
    prev : np.ndarray [shape=(n_channels,), rad], optional
        The sample before ``frames[0]`` (default: ``frames[0]`` itself).

    The recursion y_k = y_{k-1} + clip(x_k - y_{k-1}, -max_step, max_step) runs in a numba
    kernel (:mod:`gesture_synth.motion._slew_kernel`), bit-identical to that loop in numpy.
    """
    x = np.asarray(frames, dtype=float)
    if len(x) == 0:
        return np.empty_like(x)
    flat = x.reshape(len(x), -1)
    start = flat[0] if prev is None else np.asarray(prev, dtype=float).reshape(-1)
    # imported here: the kernel (compiled, or numba's JIT) stays off this module's import path
    from gesture_synth.motion._slew_kernel import slew_kernel
    out = slew_kernel(np.ascontiguousarray(flat), _per_channel(max_step, flat.shape[1]),
                      _per_channel(start, flat.shape[1], copy=True))
    return out.reshape(x.shape)


def _per_channel(value, n: int, *, copy: bool = False) -> np.ndarray:
    """Return ``value`` as a contiguous float array of n channels (broadcast if need be).

    Broadcasting only what is not one value per channel already: the live timing slew-limits
    a sample or two at a time, where two np.broadcast_to calls cost more than the kernel.
    """
    v = np.asarray(value, dtype=float)
    if v.shape != (n,):
        v = np.broadcast_to(v, (n,))
    return v.copy() if copy else np.ascontiguousarray(v)
