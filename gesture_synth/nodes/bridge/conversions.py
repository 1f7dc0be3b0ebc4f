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

"""Message <-> core conversions: time, duration, trajectory and joint-state messages.

:func:`msg_to_trajectory` checks a JointTrajectory before anything is built from it.
"""

import math

from builtin_interfaces.msg import Duration, Time
import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from gesture_synth.errors import ParameterError
from gesture_synth.motion.trajectory import Trajectory
# at import, not on the first message: messages loads the audio core (numba, scipy.signal),
# which held player_node's first trajectory, and its joint_states, for 2.5-3 s
from gesture_synth.nodes.messages import check_stamp


def to_time_msg(t_s: float) -> Time:
    """Convert seconds to builtin_interfaces/Time, to the nanosecond of the float.

    (``t_s * 1e9`` would round a present-day stamp to 256 ns: the seconds go apart first.)
    """
    sec = math.floor(t_s)
    ns = int(round((t_s - sec) * 1e9))
    sec, ns = sec + ns // 1_000_000_000, ns % 1_000_000_000
    return Time(sec=int(sec), nanosec=int(ns))


def from_time_msg(stamp) -> float:
    """Convert builtin_interfaces/Time (or Duration) to seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def to_duration_msg(t_s: float) -> Duration:
    """Convert seconds (>= 0) to builtin_interfaces/Duration."""
    ns = int(round(t_s * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory_to_msg(traj: Trajectory, start_s: float, frame_id: str = '') -> JointTrajectory:
    """Return traj as a JointTrajectory whose header stamp is when its first point plays."""
    msg = JointTrajectory()
    msg.header.stamp = to_time_msg(start_s)
    msg.header.frame_id = frame_id
    msg.joint_names = list(traj.joint_names)
    t0 = traj.times[0] if len(traj) else 0.0
    for t, row in zip(traj.times, traj.positions):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in row],
                                               time_from_start=to_duration_msg(t - t0)))
    return msg


#: Most points in one JointTrajectory (8 min of 25 ms frames); longer ones are split.
MAX_POINTS = 20000
#: Closest two points of a JointTrajectory [s] (10 kHz).
MIN_POINT_SPACING_S = 1e-4


def msg_to_trajectory(msg: JointTrajectory) -> tuple:
    """Return (Trajectory, start time [s]) of a JointTrajectory; ParameterError if malformed.

    Checked before anything is built: at most :data:`MAX_POINTS` points, times from 0 on
    at least :data:`MIN_POINT_SPACING_S` apart, finite positions, a stream stamp.
    """
    names = list(msg.joint_names)
    if len(set(names)) != len(names):
        raise ParameterError(f'JointTrajectory names a joint twice: {names}.')
    if len(msg.points) > MAX_POINTS:
        raise ParameterError(f'JointTrajectory has {len(msg.points)} points; at most '
                             f'{MAX_POINTS} (send a longer motion in pieces).')
    if not 0 <= msg.header.stamp.nanosec < 1_000_000_000:
        raise ParameterError(f'JointTrajectory header.stamp.nanosec = '
                             f'{msg.header.stamp.nanosec} is not in 0..999999999.')
    start = check_stamp(from_time_msg(msg.header.stamp), 'JointTrajectory header.stamp')
    times = np.array([from_time_msg(p.time_from_start) for p in msg.points], dtype=float)
    if len(times) and (times[0] < 0 or np.any(np.diff(times) < MIN_POINT_SPACING_S)):
        k = 0 if times[0] < 0 else int(np.argmax(np.diff(times) < MIN_POINT_SPACING_S)) + 1
        raise ParameterError(f'JointTrajectory point {k} has time_from_start {times[k]:g} s; '
                             f'times start at >= 0 and grow by >= {MIN_POINT_SPACING_S:g} s.')
    rows = []
    for k, p in enumerate(msg.points):
        if len(p.positions) != len(names):
            raise ParameterError(f'JointTrajectory point {k} has {len(p.positions)} positions '
                                 f'for {len(names)} joints.')
        rows.append(list(p.positions))
    positions = np.asarray(rows, dtype=float).reshape(len(times), len(names))
    if not np.all(np.isfinite(positions)):
        k = int(np.argmax(~np.all(np.isfinite(positions), axis=1)))
        raise ParameterError(f'JointTrajectory point {k} has a NaN or infinite position.')
    return Trajectory(names, times, positions), start


def joint_state_msg(names, positions, stamp_s: float, frame_id: str = '') -> JointState:
    """Return a JointState of positions [rad] at stamp_s [s]."""
    msg = JointState()
    msg.header.stamp = to_time_msg(stamp_s)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    return msg
