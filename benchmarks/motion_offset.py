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

"""How far a stamped joint_states stream trails its plan: the ROS benchmarks' one measure.

Imported by ``bench_audio_sync.py`` and ``bench_say.py`` (run with this folder on
``sys.path``); numpy only. :func:`stream_offset` is the measure: the shift that lays the
plan best onto the stream's stamped poses (least squares), which sampling does not bias;
:func:`utterance_motion` applies it to one utterance, with the measure before it beside it
(the first tick that leaves the rest pose, which says where the ticks fall: 0-20 ms at
50 Hz for a stream that carries the plan exactly).
"""

import numpy as np

#: The motion is matched over this much of its planned onset [s] (the sound: 0.5 s too).
MOTION_WINDOW_S = 0.5
#: The motion's shift is looked for this far either side of its plan [s], in these steps
#: (the rise from rest that opens every plan keeps a beat period's shift from fitting).
MAX_SHIFT_S, SHIFT_STEP_S = 0.5, 1e-4


def planned_motion(trajs: list, start: float):
    """Return the utterance's trajectory, its points' times [s] and its onset, or None.

    ``trajs``: (Trajectory, header stamp [s]) pairs, as ``msg_to_trajectory`` gives them.
    The onset is when the planned motion leaves its first pose: the last point before the
    first one that differs (the player interpolates from it, so its pose moves right after
    that point). None if no trajectory has that start or it never moves.
    """
    for traj, stamp in trajs:
        if abs(stamp - start) < 1e-6 and len(traj):
            moved = np.abs(traj.positions - traj.positions[0]).max(axis=1) > 0
            if moved.any():
                times = stamp + traj.times - traj.times[0]
                return traj, times, float(times[max(0, int(np.argmax(moved)) - 1)])
    return None


def stream_offset(stamps, poses, times, positions, onset: float,
                  window_s: float = MOTION_WINDOW_S, max_shift_s: float = MAX_SHIFT_S,
                  step_s: float = SHIFT_STEP_S) -> float:
    """Return how far a sampled joint stream trails its plan [s] (< 0: ahead; NaN: unknown).

    ``stamps`` [shape=(n,)] and ``poses`` [shape=(n, J)]: the stream; ``times``
    [shape=(m,)] and ``positions`` [shape=(m, J)]: the plan's points (the same J joints),
    linearly interpolated, ends held. The answer is the shift d on a grid of ``step_s``
    within +-``max_shift_s`` that minimises the squared distance between the stream's poses
    at its stamps in [onset, onset + window_s] and the plan at those stamps - d. Sampling
    does not bias it: a stream that carries the plan's pose at every stamp gives 0 at any
    tick rate and phase. NaN without ticks in the window or motion in the plan there.
    """
    stamps, poses = np.asarray(stamps, float), np.asarray(poses, float)
    times, positions = np.asarray(times, float), np.asarray(positions, float)
    sel = (stamps >= onset) & (stamps <= onset + window_s)
    if not sel.any():
        return np.nan
    ts, q = stamps[sel], poses[sel]
    n = int(round(max_shift_s / step_s))
    shifts = step_s * np.arange(-n, n + 1)                          # (0 exactly among them)
    at = ts[None, :] - shifts[:, None]                               # (shift, tick)
    cost = np.zeros(len(shifts))
    for j in range(positions.shape[1]):
        cost += ((np.interp(at, times, positions[:, j]) - q[None, :, j]) ** 2).sum(axis=1)
    if np.ptp(cost) <= 0.0:
        return np.nan                                   # no motion there: no shift tells
    best = np.flatnonzero(cost == cost.min())
    return float(shifts[best[len(best) // 2]])


def utterance_motion(stamps, poses, names: list, trajs: list, start: float,
                     delay_s: float = 0.0) -> tuple:
    """Return (motion - plan, first moving tick - plan) [s] of one utterance (NaN: unknown).

    ``stamps`` [shape=(n,)], ``poses`` [shape=(n, J)] and ``names`` (J joint names): the
    recorded joint_states; ``trajs``: the gesture_trajectory messages, (Trajectory, stamp)
    pairs; ``start``: the utterance's start stamp [s]; ``delay_s``: player_node's delay_s
    (the plan plays that much after its stamp). *motion - plan* is :func:`stream_offset`
    over the plan's onset; *first moving tick - plan* the stamp of the first tick (from 0.1 s
    before the onset on) that differs from the stream's first pose, less the onset.
    """
    plan = planned_motion(trajs, start)
    if plan is None or not len(stamps):
        return np.nan, np.nan
    stamps, poses = np.asarray(stamps, float), np.asarray(poses, float)
    traj, times, onset = plan
    times, onset = times + delay_s, onset + delay_s
    cols = [list(names).index(n) for n in traj.joint_names]
    motion = stream_offset(stamps, poses[:, cols], times, traj.positions, onset)
    moving = np.abs(poses - poses[0]).max(axis=1) > 0
    after = stamps[(stamps >= onset - 0.1) & moving]
    return motion, (after[0] if len(after) else np.nan) - onset
