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

"""What every node shares: QoS profiles, the logging bridge, message <-> core conversions.

The core logs with :mod:`logging`; :func:`bridge_logging` forwards those records to the
node's ROS logger so that they reach ``/rosout``. Only rclpy API that Humble also has.
"""

import logging
import math
import os
import pathlib
import signal
import sys
import threading

from builtin_interfaces.msg import Duration, Time
import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..errors import ParameterError
from ..trajectory import Trajectory

PACKAGE = 'gesture_synth'

#: Audio chunks: reliable (a lost chunk is a gap in the prosody), deep enough for 2 s of
#: 20 ms chunks. Matches audio_common's capture node (reliable, depth 10).
AUDIO_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)
#: Latched topics (audio_info, robot_description style): a late subscriber gets the last one.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
#: Planned trajectories and labels: reliable, a few in flight.
TRAJECTORY_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                            history=HistoryPolicy.KEEP_LAST)
#: joint_states: reliable publisher (matches robot_state_publisher's best-effort
#: subscription and reliable ones alike), shallow: only the newest pose matters.
JOINT_STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST)


class RosLogHandler(logging.Handler):
    """A logging handler that writes records to a ROS node's logger."""

    def __init__(self, node):
        super().__init__()
        self._log = node.get_logger()

    def emit(self, record: logging.LogRecord) -> None:
        """Forward one record at the matching ROS severity."""
        msg = self.format(record)
        if record.levelno >= logging.ERROR:
            self._log.error(msg)
        elif record.levelno >= logging.WARNING:
            self._log.warning(msg)
        elif record.levelno >= logging.INFO:
            self._log.info(msg)
        else:
            self._log.debug(msg)


def bridge_logging(node, name: str = PACKAGE, level: int = logging.INFO) -> RosLogHandler:
    """Send the core's log records (logger ``name``) to the node's ROS logger."""
    handler = RosLogHandler(node)
    handler.setFormatter(logging.Formatter('%(name)s: %(message)s'))
    core = logging.getLogger(name)
    core.addHandler(handler)
    core.setLevel(level)
    return handler


def unbridge_logging(handler: RosLogHandler, name: str = PACKAGE) -> None:
    """Undo :func:`bridge_logging` (call before destroying the node)."""
    logging.getLogger(name).removeHandler(handler)


def share_path(relative: str) -> str:
    """Return the path of ``relative`` (e.g. ``'urdf/avatar.urdf'``) in the package share.

    The installed share directory when the package is in the ament index (colcon install),
    else the source tree (pip / editable install).
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        base = get_package_share_directory(PACKAGE)
    except (ImportError, LookupError, ValueError):
        base = str(pathlib.Path(__file__).resolve().parents[2])
    path = os.path.join(base, relative)
    if not os.path.exists(path):
        raise ParameterError(f'{relative!r} is not in the package share ({base}); give an '
                             'absolute path instead.')
    return path


def describe(description: str, *, lo=None, hi=None, step=0.0, read_only=False,
             kind=None) -> ParameterDescriptor:
    """Return a ParameterDescriptor with a description and an optional [lo, hi] range."""
    d = ParameterDescriptor(description=description, read_only=read_only)
    if kind is not None:
        d.type = kind
    if lo is not None and isinstance(lo, int) and isinstance(hi, int):
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=int(step))]
        d.type = ParameterType.PARAMETER_INTEGER
    elif lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=float(step))]
        d.type = ParameterType.PARAMETER_DOUBLE
    return d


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
    from .messages import check_stamp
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


#: After Ctrl-C or SIGTERM a node's process ends within this [s], whatever its cleanup does.
STOP_DEADLINE_S = 1.0


def run(node_class, name: str, args=None, *, exit_process: bool = True) -> int:
    """Spin one node until shut down (the body of each node's ``main``).

    Ctrl-C (SIGINT) and SIGTERM end it with 0 (:func:`spin_until_stopped`). Then the node
    is destroyed and the context shut down, and the process exits at once (``os._exit``
    after flushing: the interpreter's own teardown of DDS and numba took about 2 s). Should
    the cleanup itself hang, the process exits anyway after :data:`STOP_DEADLINE_S`. With
    ``exit_process=False`` the exit code is returned.
    """
    init_with_python_signals(args)
    node, code = None, 0
    try:
        node = node_class()
        spin_until_stopped(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, RuntimeError, ParameterException) as exc:
        if rclpy.ok():                  # (not: the wait set of a context a signal shut down)
            print(f'{name}: {exc}', file=sys.stderr)
            code = 1
    finally:
        _exit_by_deadline(code)
        try:
            if node is not None:
                node.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()
        except KeyboardInterrupt:                   # a second Ctrl-C during the cleanup
            pass
    if exit_process:
        flush_and_exit(code)
    return code


def flush_and_exit(code: int) -> None:
    """Flush Python's and C's output streams (rcutils logs through C stdio); exit now."""
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        import ctypes
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    os._exit(code)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def init_with_python_signals(args=None) -> None:
    """``rclpy.init`` without rclpy's signal handlers: SIGINT and SIGTERM raise KeyboardInterrupt.

    rclpy's own handlers shut the context down from a thread of their own; under load a
    SIGTERM so handled was sometimes never seen by the spinning thread (decoder_node hung
    for good, 1 stop in about 20; SIGTERM also ended in an ExternalShutdownException
    traceback and exit code 1). Python's handlers run in the main thread, which
    :func:`spin_until_stopped` returns to at least every :data:`SPIN_POLL_S`.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)


#: Longest wait of the spinning loop [s]: how soon a signal is seen.
SPIN_POLL_S = 0.1


def spin_until_stopped(node) -> None:
    """Spin ``node`` on its own executor until its context shuts down or a signal arrives.

    Raises
    ------
    KeyboardInterrupt
        On SIGINT or SIGTERM (see :func:`init_with_python_signals`).
    """
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok():
            executor.spin_once(timeout_sec=SPIN_POLL_S)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.0)


def _exit_by_deadline(code: int) -> None:
    """Make the process exit with ``code`` after STOP_DEADLINE_S, even if teardown hangs."""
    timer = threading.Timer(STOP_DEADLINE_S, flush_and_exit, (code,))
    timer.daemon = True
    timer.start()
