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

"""Playback of planned trajectories on a wall clock: a queue sampled at any time t.

What the player node does between the decoder and the joint-state stream, without ROS:
trajectories arrive with the time their first point plays; at each tick the player asks
for the pose at time t. Inside a trajectory the pose is its linear interpolation; within
``blend_s`` before its start and after its end the pose moves smoothly between the rest
pose and the trajectory's first/last point; elsewhere the arms rest. A trajectory that
starts while an earlier one is still playing replaces it from its start on. Every pose is
clamped to the joint limits.

:meth:`TrajectoryPlayer.step` is what a joint-state stream publishes: the sampled pose, then
moved from the last published pose by at most the joint's velocity limit times the time
since it (and at most one tick). Whatever the queue holds (a blend shorter than the move, a
late trajectory, one that replaces another mid-motion), no published step is faster than
the URDF allows. A new stream's trajectory that arrives late, away from where the resting
arm is, gets a join (``enqueue(..., now_s=...)``): from the arm's pose the motion blends
onto the trajectory with a smoothstep long enough that the blend itself stays under
:data:`~gesture_synth.robot.blend_defaults.BLEND_SPEED_SHARE` of each joint's velocity limit,
so the arm joins it from where it is instead of being clipped along by the limiter. A late
chunk of a stream that is playing gets no join: the limiter chases it at full speed (a
slower join per chunk made the arm lag further behind at every chunk).
"""

from dataclasses import dataclass
import logging

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.robot.blend_defaults import BLEND_RANGE_S, BLEND_S, BLEND_SPEED_SHARE
from gesture_synth.motion.trajectory import Trajectory

logger = logging.getLogger(__name__)

#: Peak slope of the smoothstep 3x² − 2x³ (at x = 1/2).
SMOOTHSTEP_PEAK = 1.5


@dataclass
class _Join:
    start: float            # when the join begins [s]
    pose: np.ndarray        # where the arm is then [shape=(n_joints,), rad]
    duration: float         # [s]


@dataclass
class _Segment:
    start: float            # absolute time of the first point [s]
    times: np.ndarray       # absolute sample times [shape=(n,), s]
    positions: np.ndarray   # [shape=(n, n_joints), rad], every joint of the player

    @property
    def end(self) -> float:
        return float(self.times[-1])


def _interp_row(seg: _Segment, t_s: float) -> np.ndarray:
    """Return the linear interpolation of every joint of ``seg`` at t_s (ends held)."""
    k = int(np.searchsorted(seg.times, t_s, side='right'))
    if k == 0:
        return seg.positions[0]
    if k >= len(seg.times):
        return seg.positions[-1]
    t0, t1 = seg.times[k - 1], seg.times[k]
    w = (t_s - t0) / (t1 - t0)
    return (1.0 - w) * seg.positions[k - 1] + w * seg.positions[k]


def smoothstep(x: np.ndarray) -> np.ndarray:
    """Return 3x² − 2x³ of x clipped to [0, 1]: 0 → 1 with zero slope at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def smoothstep_s(distance, velocity) -> float:
    """Return the shortest smoothstep [s] over ``distance`` within the blend's speed share.

    ``distance`` [shape=(n_joints,), rad] and ``velocity`` (the limits, rad/s) per joint:
    no joint moves faster than
    :data:`~gesture_synth.robot.blend_defaults.BLEND_SPEED_SHARE` times its limit (0 for no move).
    """
    need = SMOOTHSTEP_PEAK * np.abs(distance) / (BLEND_SPEED_SHARE * np.asarray(velocity))
    return float(np.max(need, initial=0.0))


class TrajectoryPlayer:
    """A queue of timed trajectories, sampled with blending to and from rest and clamping.

    Parameters
    ----------
    joint_names : list of str
        The joints of every pose returned.
    rest : array_like [shape=(n_joints,), rad]
        Pose when idle.
    lower, upper : array_like [shape=(n_joints,), rad]
        Joint limits; every pose is clamped to them (rest too).
    blend_s : float
        Time [s] to move between rest and a trajectory's first/last point (0 = jump).
    velocity : array_like [shape=(n_joints,), rad/s], optional
        Velocity limits of :meth:`step` (inf: none; default none).
    """

    def __init__(self, joint_names, rest, lower, upper, *, blend_s: float = BLEND_S,
                 velocity=None):
        self.joint_names = list(joint_names)
        n = len(self.joint_names)
        self.rest = np.asarray(rest, dtype=float).reshape(n)
        self.lower = np.asarray(lower, dtype=float).reshape(n)
        self.upper = np.asarray(upper, dtype=float).reshape(n)
        if np.any(self.lower > self.upper):
            raise ParameterError('TrajectoryPlayer lower limits exceed the upper ones.')
        self.velocity = (np.full(n, np.inf) if velocity is None
                         else np.asarray(velocity, dtype=float).reshape(n))
        if np.any(np.isnan(self.velocity)) or np.any(self.velocity <= 0):
            raise ParameterError(f'TrajectoryPlayer velocity limits {self.velocity} must be '
                                 '> 0 rad/s (inf for none).')
        self.blend_s = blend_s
        self._segments = []
        self._join = None           # the blend from the arm's pose onto a late start
        self.last = None            # (time [s], pose) last returned by step()

    @property
    def blend_s(self) -> float:
        """Blend time [s] between rest and a trajectory."""
        return self._blend_s

    @blend_s.setter
    def blend_s(self, value: float):
        lo, hi = BLEND_RANGE_S
        if not (np.isfinite(value) and lo <= value <= hi):
            raise ParameterError(f'blend_s={value!r} must be in [{lo:g}, {hi:g}] s, e.g. '
                                 f'{BLEND_S:g}.')
        self._blend_s = float(value)

    def __len__(self) -> int:
        return len(self._segments)

    def enqueue(self, traj: Trajectory, start_s: float, now_s: float = None) -> None:
        """Queue traj so that its first point plays at absolute time start_s [s].

        Joints of the player that traj does not name hold their rest pose. A trajectory
        naming a joint the player does not have is refused (``ParameterError``). With
        ``now_s`` (the wall time) a start already past is joined from where the arm is (see
        the module doc); one still ahead plays with the queue's own blend.
        """
        unknown = sorted(set(traj.joint_names) - set(self.joint_names))
        if unknown:
            raise ParameterError(f'Trajectory joints {unknown} are not among the player '
                                 f'joints {self.joint_names}.')
        if len(traj) == 0:
            return
        if not np.all(np.isfinite(traj.positions)):
            raise ParameterError('Trajectory positions contain NaN or inf.')
        pos = np.tile(self.rest, (len(traj), 1))
        idx = [self.joint_names.index(n) for n in traj.joint_names]
        pos[:, idx] = traj.positions
        times = start_s + traj.times - traj.times[0]
        join_from = self._join_origin(start_s, now_s)
        kept = []
        for seg in self._segments:   # the newcomer replaces what plays from its start on
            if seg.start >= start_s:
                continue
            keep = seg.times < start_s
            if keep.any():
                kept.append(_Segment(seg.start, seg.times[keep], seg.positions[keep]))
        kept.append(_Segment(float(start_s), times, pos))
        self._segments = sorted(kept, key=lambda s: s.start)
        if join_from is not None:
            self._plan_join(*join_from)

    def _join_origin(self, start_s: float, now_s: float):
        """Return (time, pose) a start at start_s is joined from, or None if it needs none."""
        if now_s is None or start_s > now_s:
            return None              # on time: the queue's own blend (never before its start)
        if not self.idle(float(now_s)):
            return None              # a chunk of a playing stream: the limiter chases it at
            #                          full speed (a slower join per chunk made the arm lag)
        if self.last is not None:
            return max(float(now_s), self.last[0]), self.last[1].copy()
        return float(now_s), self.sample(float(now_s))

    def _plan_join(self, t0: float, pose: np.ndarray) -> None:
        """Blend from ``pose`` at t0 onto the queue, under BLEND_SPEED_SHARE of the limits."""
        duration = smoothstep_s(self._queued(t0) - pose, self.velocity)
        if duration > 1e-6:                       # (a continuation keeps a running join)
            self._join = _Join(t0, pose, duration)

    def clear(self) -> None:
        """Forget every queued trajectory (the arms go back to rest, blended)."""
        self._segments = []
        self._join = None

    def prune(self, t_s: float) -> None:
        """Drop trajectories that ended more than blend_s before t_s."""
        self._segments = [s for s in self._segments if s.end + self.blend_s >= t_s]

    def idle(self, t_s: float) -> bool:
        """Return True if nothing moves the arms at t_s (the rest pose is played)."""
        return all(self._weight(s, t_s) == 0.0 for s in self._segments)

    def sample(self, t_s: float) -> np.ndarray:
        """Return the pose at absolute time t_s [shape=(n_joints,), rad], clamped.

        The queue's pose, or during a join the blend from the arm's pose onto it.
        """
        pose = self._queued(t_s)
        j = self._join
        if j is not None and j.start <= t_s < j.start + j.duration:
            w = float(smoothstep((t_s - j.start) / j.duration))
            pose = np.clip(j.pose + w * (pose - j.pose), self.lower, self.upper)
        return pose

    def _queued(self, t_s: float) -> np.ndarray:
        """Return the pose of the queue alone at t_s (rest blends included), clamped."""
        total = np.zeros_like(self.rest)
        weight = 0.0
        for seg in self._segments:
            w = self._weight(seg, t_s)
            if w > 0.0:
                total += w * (_interp_row(seg, t_s) - self.rest)
                weight += w
        pose = self.rest + total / max(1.0, weight)
        return np.clip(pose, self.lower, self.upper)

    def step(self, t_s: float, max_dt_s: float = np.inf) -> np.ndarray:
        """Return the pose to publish at t_s: :meth:`sample`, velocity-limited.

        Each joint moves from the pose of the previous call by at most ``velocity *
        min(t_s - t_previous, max_dt_s)`` (``max_dt_s``: one tick of the stream). The first
        call returns the sample.
        """
        pose = self.sample(t_s)
        if self.last is not None:
            t_last, q_last = self.last
            dt = min(max(t_s - t_last, 0.0), max_dt_s)
            limit = self.velocity * dt
            pose = q_last + np.clip(pose - q_last, -limit, limit)
            pose = np.clip(pose, self.lower, self.upper)
        self.last = (float(t_s), pose.copy())
        return pose

    def _weight(self, seg: _Segment, t_s: float) -> float:
        if seg.start <= t_s <= seg.end:
            return 1.0
        if self.blend_s == 0.0:
            return 0.0
        gap = seg.start - t_s if t_s < seg.start else t_s - seg.end
        return float(smoothstep(1.0 - gap / self.blend_s))
