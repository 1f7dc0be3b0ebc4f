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
node's ROS logger so that they reach ``/rosout``. Also the halves that several nodes are
made of: the model parameters, :func:`guarded` callbacks, :class:`AudioInput` (the audio
subscriber of prosody_node and gesture_pipeline) and :class:`GestureOutput` (the trajectory
publisher of decoder_node and gesture_pipeline); their stream policies live in the core
(:mod:`gesture_synth.synthesis.stream_policy`). No node imports another. Only rclpy API that Humble
also has.
"""

import contextlib
import logging
import math
import os
import signal
import sys
import threading
import time
import warnings

from builtin_interfaces.msg import Duration, Time
import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from gesture_synth.audio.process_group import kill_all_groups
from gesture_synth.errors import GestureSynthError, ParameterError
from gesture_synth.resources import share_path
from gesture_synth.motion.trajectory import Trajectory
# at import, not on the first message: messages loads the audio core (numba, scipy.signal),
# which held player_node's first trajectory, and its joint_states, for 2.5-3 s
from gesture_synth.nodes.messages import check_stamp
from gesture_synth.synthesis.amplitude import check_amplitude, MAX_AMPLITUDE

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


def run(node_class, name: str, args=None, *, exit_process: bool = True,
        threads: int = 1) -> int:
    """Spin one node until shut down (the body of each node's ``main``).

    Ctrl-C (SIGINT) and SIGTERM end it with 0 (:func:`spin_until_stopped`). Then the node's
    endpoints are destroyed (:func:`release_endpoints`) and the process exits at once
    (``os._exit`` after flushing: the interpreter's own teardown of DDS and numba took about
    2 s). Should the cleanup itself hang, the process exits anyway after
    :data:`STOP_DEADLINE_S`. With ``exit_process=False`` the node is destroyed, the context
    shut down and the exit code returned; ``threads`` as :func:`spin_until_stopped`.
    """
    init_with_python_signals(args)
    node, code = None, 0
    try:
        node = node_class()
        spin_until_stopped(node, threads)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, RuntimeError, ParameterException) as exc:
        if rclpy.ok():                  # (not: the wait set of a context a signal shut down)
            print(f'{name}: {exc}', file=sys.stderr)
            code = 1
    finally:
        _exit_by_deadline(code)
        try:
            if exit_process:
                release_endpoints(node)
            else:
                if node is not None:
                    node.destroy_node()
                if rclpy.ok():
                    rclpy.shutdown()
        except KeyboardInterrupt:                   # (Ctrl-C in a terminal without the handler)
            pass
    if exit_process:
        flush_and_exit(code)
    return code


def release_endpoints(node) -> None:
    """Destroy a node's publishers, subscriptions, services, clients and timers, not the node.

    For a process about to ``os._exit``: peers drop the endpoints at once, and the OS
    releases everything else. The node handle itself and the context are left alone:
    destroying them hung for good about once in a few hundred stops (1 in 720 stops of six
    nodes here, 1 in 120 in a CI run; py-spy: the main thread inside
    ``Node.destroy_node``'s ``rcl`` node fini, busy-waiting with the GIL held, so no Python
    thread, the exit deadline's included, could run). The participant without endpoints
    then leaves the peers' graph when its DDS lease runs out.
    """
    if node is None:
        return
    for entities, destroy in ((node.publishers, node.destroy_publisher),
                              (node.subscriptions, node.destroy_subscription),
                              (node.clients, node.destroy_client),
                              (node.services, node.destroy_service),
                              (node.timers, node.destroy_timer)):
        for entity in list(entities):
            destroy(entity)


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
    exit_now(code)


def exit_now(code: int) -> None:
    """Kill the TTS process groups this process runs (sessions of their own), then exit."""
    kill_all_groups()
    os._exit(code)


#: Set by SIGINT/SIGTERM; :func:`spin_until_stopped` returns when it is.
STOP_REQUESTED = threading.Event()


def _request_stop(signum, frame) -> None:
    """Signal handler: ask the spinning loop to stop; never raise inside a callback.

    Raising KeyboardInterrupt from the handler (as Python's default does) interrupts
    whatever the main thread runs at that instant: inside rclpy's C++ conversion of a
    callback argument it became "Unable to convert call argument" and exit code 1, inside
    numba's compiler it left a broken cache and a player that hung. A flag is seen by the
    loop within :data:`SPIN_POLL_S` of the callback that is running; a callback that runs
    longer (a loaded host) cannot hold the process: the signal also starts the exit
    deadline, so the process ends within STOP_DEADLINE_S + SPIN_POLL_S of the first signal.
    """
    if _DEADLINE_ON_SIGNAL and not STOP_REQUESTED.is_set():
        _exit_by_deadline(0, STOP_DEADLINE_S + SPIN_POLL_S)   # whatever a callback is doing
    STOP_REQUESTED.set()


#: Whether a signal also starts the exit deadline (False: dynamixel_arms, whose safe stop
#: must run to its end).
_DEADLINE_ON_SIGNAL = True


def init_with_python_signals(args=None, *, deadline: bool = True) -> None:
    """``rclpy.init`` without rclpy's signal handlers: SIGINT and SIGTERM request a stop.

    rclpy's own handlers shut the context down from a thread of their own; under load a
    SIGTERM so handled was sometimes never seen by the spinning thread (decoder_node hung
    for good, 1 stop in about 20; SIGTERM also ended in an ExternalShutdownException
    traceback and exit code 1). Python's handlers run in the main thread, which
    :func:`spin_until_stopped` returns to at least every :data:`SPIN_POLL_S`.
    """
    global _DEADLINE_ON_SIGNAL
    _DEADLINE_ON_SIGNAL = bool(deadline)
    STOP_REQUESTED.clear()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _request_stop)
    if deadline:
        _watch_signals()


def _watch_signals() -> None:
    """Start the exit deadline on SIGINT/SIGTERM even if the main thread never sees them.

    A Python handler runs only when the main thread returns to the interpreter; one blocked
    for good inside a C call that released the GIL never does, and then nothing would start
    the deadline. The interpreter also writes each signal's number to a wakeup file
    descriptor from its C-level handler; a thread blocked on reading it starts the deadline
    at once. (A C call that keeps the GIL blocks this thread too: that is why the stop does
    not destroy the node handle, see :func:`release_endpoints`.)
    """
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    stops = {int(signal.SIGINT), int(signal.SIGTERM)}

    def watch() -> None:
        while not stops.intersection(os.read(read_fd, 64)):
            pass
        if not STOP_REQUESTED.is_set():
            _exit_by_deadline(0, STOP_DEADLINE_S + SPIN_POLL_S)

    threading.Thread(target=watch, name='signal-watch', daemon=True).start()


#: Longest wait of the spinning loop [s]: how soon a signal is seen.
SPIN_POLL_S = 0.1


def spin_until_stopped(node, threads: int = 1) -> None:
    """Spin ``node`` on its own executor until its context shuts down or a signal arrives.

    ``threads`` > 1: a multi-threaded executor (callbacks of reentrant groups in parallel).
    """
    executor = (SingleThreadedExecutor(context=node.context) if threads <= 1 else
                MultiThreadedExecutor(num_threads=threads, context=node.context))
    executor.add_node(node)
    try:
        while node.context.ok() and not STOP_REQUESTED.is_set():
            executor.spin_once(timeout_sec=SPIN_POLL_S)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.0)


def _exit_by_deadline(code: int, after_s: float = STOP_DEADLINE_S) -> None:
    """Make the process exit with ``code`` after ``after_s``, even if teardown hangs.

    The timer thread exits without flushing: flushing takes the stdio locks that the main
    thread may hold at that instant (rcutils printing a log line), and a deadline that can
    deadlock is none (1 stop in 100 hung so in test_ros_stop).
    """
    timer = threading.Timer(after_s, exit_now, (code,))
    timer.daemon = True
    timer.start()


# -- shared halves of the prosody, decoder and pipeline nodes --------------------------------

#: Audio subscription: best effort matches every publisher (reliable ones and sensor-data
#: ones alike). Deep enough that a busy subscriber loses nothing in the queue: 2000 chunks =
#: 20 s of 10 ms, more than the backlog LagGuard skips at, with a warning (SKIP_LAGS x the
#: largest lag_s = 15 s). At depth 100 (2 s), a subscriber held 4 s lost 2 s of chunks,
#: best effort or reliable alike; at 1000, none (under two CPU hogs too, and best effort
#: lost none while it kept up: on one host it loses nothing reliable would resend).
AUDIO_SUB_QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT,
                           history=HistoryPolicy.KEEP_LAST)
#: Labels and envelope: every frame matters; reliable, 10 s of 20 ms chunks in flight.
PROSODY_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
#: Period of the audio_info repetition [s]: bounds how long a new subscriber lacks it.
INFO_PERIOD_S = 0.5


def latched_audio_info(node, sample_rate: int, channels: int):
    """Publish the S16LE format on ``audio_info`` (latched) now and every INFO_PERIOD_S.

    Fast DDS often hands a latched sample to a subscriber that matched after it was written
    only at the writer's next heartbeat: it came 3 s after the first audio chunk in 7 of 12
    audio_source starts measured here, and until it comes prosody_node decodes the chunks
    with the previous source's format. Repeated, it comes within about INFO_PERIOD_S
    (at most 0.48 s in the same 12 starts). Returns ``send()``, which publishes it once more
    (a source calls it when the chain has matched: a new sample goes out at once).
    """
    from audio_common_msgs.msg import AudioInfo
    pub = node.create_publisher(AudioInfo, 'audio_info', LATCHED_QOS)
    msg = AudioInfo(channels=int(channels), sample_rate=int(sample_rate),
                    sample_format='S16LE', bitrate=0, coding_format='wave')

    def send() -> None:
        pub.publish(msg)
    send()
    node.create_timer(INFO_PERIOD_S, send)
    return send


#: Shortest time between two diagnostics of one node part [s].
DIAGNOSTICS_PERIOD_S = 1.0


class Diagnostics:
    """One DiagnosticStatus of a node part on ``diagnostics``, at most every period.

    ``report(warn, message, values)``: level WARN or OK, the values as key/value strings.
    """

    def __init__(self, node, part: str):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.name = node, f'{node.get_name()}: {part}'
        self._pub = node.create_publisher(DiagnosticArray, 'diagnostics', TRAJECTORY_QOS)
        self._last = -math.inf

    def due(self) -> bool:
        """Return True if the last status went out a period ago or more."""
        return time.monotonic() - self._last >= DIAGNOSTICS_PERIOD_S

    def report(self, warn: bool, message: str, values: dict) -> None:
        """Publish the status now unless one went out less than a period ago."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        if not self.due():
            return
        self._last = time.monotonic()
        status = DiagnosticStatus(level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
                                  name=self.name, message=message, values=[
                                      KeyValue(key=k, value=str(v)) for k, v in values.items()])
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(out)


class ChainGate:
    """A speech source's wait for the chain downstream (``wait_for_subscribers``).

    Declares ``wait_for_subscribers`` (topics, ``'topic>=N'`` for N subscribers) and
    ``wait_timeout_s`` on ``node``; :meth:`ready` counts the subscribers and asks
    :class:`gesture_synth.synthesis.start_gate.StartGate`, logging once when it opens. A
    topic the node publishes on counts the subscriptions matched to its publisher (QoS
    compatible), any other the subscriptions in the graph.
    """

    def __init__(self, node, default_topics: list, publishers: dict):
        from gesture_synth.synthesis.start_gate import parse_wanted, StartGate
        node.declare_parameter('wait_for_subscribers', list(default_topics), describe(
            "Start only when each topic has a subscriber ('topic>=N': N); read-only.",
            read_only=True, kind=ParameterType.PARAMETER_STRING_ARRAY))
        node.declare_parameter('wait_timeout_s', 60.0, describe(
            'Start anyway after this long without them [s] (0: no wait); read-only.',
            lo=0.0, hi=3600.0, read_only=True))
        self.node, self.publishers = node, dict(publishers)
        self.gate = StartGate(parse_wanted(node.get_parameter('wait_for_subscribers').value),
                              float(node.get_parameter('wait_timeout_s').value),
                              time.monotonic())

    def ready(self) -> bool:
        """Return True once the source may start (logs the first time)."""
        if self.gate.opened_s is not None:
            return True
        counts = {t: (self.publishers[t].get_subscription_count() if t in self.publishers
                      else self.node.count_subscribers(t)) for t in self.gate.wanted}
        state = self.gate.check(counts, time.monotonic())
        if state.open:
            waited = self.gate.opened_s - self.gate.start_s
            if state.reason:
                self.node.get_logger().warning(state.reason)
            else:
                self.node.get_logger().info(f'chain ready after {waited:.2f} s '
                                            f'({", ".join(self.gate.wanted) or "no wait"})')
        return state.open


#: coding_format values of AudioInfo that mean raw PCM.
RAW_CODINGS = ('', 'wave', 'wav', 'raw', 'pcm')
#: audio_info for a subscriber that takes every publisher: volatile matches volatile and
#: transient-local publishers alike (audio_common's capture node offers volatile); the
#: publishers repeat the format, so a late subscriber still gets it.
AUDIO_INFO_SUB_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE,
                                history=HistoryPolicy.KEEP_LAST)


def audio_info_format(msg) -> tuple:
    """Return (sample_rate, channels, sample_format) of an AudioInfo; ParameterError if bad.

    The header's limits are the PCM ones of :func:`gesture_synth.audio.io.check_pcm_format`
    (the one home of them); only raw PCM codings are taken.
    """
    from gesture_synth.audio.io import check_pcm_format
    from gesture_synth.errors import AudioError
    try:
        fmt = check_pcm_format(int(msg.sample_rate), int(msg.channels), msg.sample_format)
    except AudioError as exc:
        raise ParameterError(f'ignored audio_info: {exc}') from None
    if str(msg.coding_format).lower() not in RAW_CODINGS:
        raise ParameterError(f'ignored audio_info: coding_format={msg.coding_format!r} (need '
                             "raw PCM: set the capture node's format to 'wave')")
    return fmt


LAG_RANGE = (0.2, 10.0)


def throttled_warn(node):
    """Return ``warn(text)``: a warning at most once per ``warn_period_s`` per call site."""
    if not node.has_parameter('warn_period_s'):
        node.declare_parameter('warn_period_s', 2.0, describe(
            'Shortest time between two warnings of a kind [s].', lo=0.0, hi=60.0))

    def warn(text: str) -> None:
        node.get_logger().warning(text, throttle_duration_sec=float(
            node.get_parameter('warn_period_s').value))
    return warn


@contextlib.contextmanager
def guarded(warn, what: str, on_error=None):
    """Run a callback body: package errors and core warnings become throttled ROS warnings.

    A node never dies on one bad message: the message is dropped, ``warn`` says why. Any
    other exception (one that no check foresaw) is warned about too, and ``on_error()``
    then resets the stream state it may have left half-changed.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        try:
            yield
        except GestureSynthError as exc:
            warn(f'{what}: {exc}')
        except Exception as exc:  # no exception type may kill a callback
            warn(f'{what}: unexpected {type(exc).__name__}: {exc}; the stream is reset')
            if on_error is not None:
                on_error()
    for w in caught:
        warn(f'{what}: {w.message}')


def declare_rule_parameters(node) -> dict:
    """Declare the rule switches (read-only) on node; return their Synthesizer keywords.

    ``paper`` (the system as printed: w = 1, one unit per phrase, no rules),
    ``rest_in_pauses``, ``align_beats`` (stroke retiming) and ``split_phrases`` (unit
    splitting): a rule's parameter left at '' keeps the default (on, or off with
    ``paper``), true / false (a bool or its string) sets it
    (:func:`~gesture_synth.synthesis.synthesizer.rule_switches`).
    """
    from gesture_synth.synthesis.synthesizer import rule_switches
    node.declare_parameter('paper', False, describe(
        'Run the system as printed in the paper (w = 1, one unit per phrase, no rules); '
        'read-only.', read_only=True))
    rules = {}
    for name, what in RULE_PARAMETERS.items():
        d = describe(f"{what}: true, false or '' (the default: on, off with paper); "
                     'read-only.', read_only=True)
        d.dynamic_typing = True            # -p rest_in_pauses:=false arrives as a bool
        node.declare_parameter(name, '', d)
        rules[name] = _tristate(name, node.get_parameter(name).value)
    return rule_switches(paper=bool(node.get_parameter('paper').value), **rules)


#: The rule switches of :func:`declare_rule_parameters`: parameter -> what it switches.
RULE_PARAMETERS = {'rest_in_pauses': 'Hold the arms still in the pauses of the speech',
                   'align_beats': 'Move the strokes onto the prosodic peaks',
                   'split_phrases': 'Realise a long phrase by several units of its class'}


def _tristate(name: str, value):
    """Return True, False or None (default) for a rule parameter's value (bool or string)."""
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ('', 'default'):
        return None
    if text in ('true', 'false'):
        return text == 'true'
    raise ParameterError(f"{name}={value!r}: give 'true', 'false' or '' (the default).")


def declare_model_parameters(node) -> tuple:
    """Declare ``model``, ``lag_s``, ``latency_reserve_s`` and the rules (read-only).

    Returns (Synthesizer, lag_s, budget_s): the core gets the budget ``lag_s -
    latency_reserve_s`` (:func:`gesture_synth.synthesis.live.split_lag`), the rest covers chunking,
    transport and processing, so that a trajectory stamped speech time + lag_s arrives
    before it is due.
    """
    from gesture_synth.synthesis.synthesizer import Synthesizer
    node.declare_parameter('model', '', describe(
        "Model file ('' = the shipped model); read-only.", read_only=True))
    node.declare_parameter('lag_s', 1.0, describe(
        'Live lag [s]: motion plays this long after its speech (prosody_node and '
        'decoder_node must agree: the labels carry it); read-only.', lo=LAG_RANGE[0],
        hi=LAG_RANGE[1], read_only=True))
    node.declare_parameter('latency_reserve_s', 0.15, describe(
        'Part of lag_s kept for chunking, transport and processing [s]; read-only.',
        lo=0.0, hi=5.0, read_only=True))
    lag_s = float(node.get_parameter('lag_s').value)
    reserve = float(node.get_parameter('latency_reserve_s').value)
    if lag_s - reserve < 0.1:
        raise ParameterError(f'latency_reserve_s={reserve:g} leaves less than 0.1 s of '
                             f'lag_s={lag_s:g} to the decoder; lower it or raise lag_s.')
    synth = Synthesizer.load(node.get_parameter('model').value or None, lag_s=lag_s,
                             **declare_rule_parameters(node))
    return synth, lag_s, lag_s - reserve


def declare_end_idle(node, default_s: float, lag_s: float, what: str) -> float:
    """Declare ``end_idle_s`` (read-only): silence of the input that ends the stream [s].

    It must stay under ``lag_s``: the held-back tail is flushed when it elapses and its
    motion is due ``lag_s`` after its speech.
    """
    node.declare_parameter('end_idle_s', default_s, describe(
        f'No {what} for this long [s] of wall time ends the stream (its held-back tail is '
        'published); under lag_s; read-only.', lo=0.02, hi=LAG_RANGE[1], read_only=True))
    idle = float(node.get_parameter('end_idle_s').value)
    if idle >= lag_s:
        raise ParameterError(f'end_idle_s={idle:g} must be under lag_s={lag_s:g}: the tail of '
                             'an utterance would be flushed after its motion was due.')
    return idle


class AudioInput:
    """The audio half of prosody_node and gesture_pipeline: parameters, subscriptions, format.

    Declares the audio parameters on ``node``, subscribes ``audio`` and ``audio_info``,
    decodes each chunk, places it by
    :class:`gesture_synth.synthesis.stream_policy.AudioStreamPolicy`
    and calls ``on_samples(start_s, samples at 16 kHz)`` per chunk and ``on_end(start_s)``
    at the end of each stream; ``on_abandon()`` when an unexpected error drops the stream.
    """

    def __init__(self, node, lag_s: float, on_samples, on_end, on_abandon=None):
        from audio_common_msgs.msg import AudioData, AudioDataStamped, AudioInfo
        from gesture_synth.audio.io import MAX_CHANNELS, MAX_RATE_HZ, MIN_RATE_HZ, PCM_FORMATS
        from gesture_synth.synthesis.arrival import LagGuard, Restamper
        from gesture_synth.synthesis.stream_policy import (AudioStreamPolicy, FormatWait,
                                                           warm_up_resampling)
        self.node, self.on_samples, self.on_end = node, on_samples, on_end
        self.on_abandon = on_abandon
        self.warn = throttled_warn(node)
        d = node.declare_parameter
        d('stamped', True, describe('audio is AudioDataStamped (true) or AudioData (false); '
                                    'read-only.', read_only=True))
        d('sample_rate', 16000, describe('Audio rate [Hz] until audio_info arrives.',
                                         lo=MIN_RATE_HZ, hi=MAX_RATE_HZ))
        d('channels', 1, describe('Interleaved channels until audio_info arrives.',
                                  lo=1, hi=MAX_CHANNELS))
        d('sample_format', 'S16LE', describe(
            f'PCM format until audio_info arrives: one of {", ".join(PCM_FORMATS)}.'))
        d('gap_tolerance_s', 0.1, describe(
            'A chunk this much later than the previous one ends is a gap [s].',
            lo=0.001, hi=10.0))
        d('new_stream_gap_s', 2.0, describe(
            'A stamp gap longer than this starts a new stream [s].', lo=0.01, hi=60.0))
        d('stamp_source', 'header', describe(
            "Audio stamps: 'header' (a stamp far from ROS time is warned about once, then "
            "re-stamped on arrival) or 'arrival' (always re-stamped); read-only.",
            read_only=True))
        idle = declare_end_idle(node, 0.25, lag_s, 'audio')
        self.policy = AudioStreamPolicy(self._param('gap_tolerance_s'),
                                        self._param('new_stream_gap_s'), idle)
        self.restamper = Restamper(self._param('stamp_source'), 'audio header.stamp')
        self.lag = LagGuard(lag_s)
        self.stats = {'chunks': 0, 'bad_messages': 0, 'gaps': 0, 'streams': 0, 'ended': 0,
                      'dropouts': 0, 'skipped': 0}
        self.diagnostics = Diagnostics(node, 'audio input')
        self.format = None                  # (rate, channels, sample_format) from audio_info
        self.resampler = None
        self.format_wait, self._held = FormatWait(), []     # chunks before the format
        warm_up_resampling(self._param('sample_rate'))     # before the chain can match it
        self._info_type, self._info_sub, self._info_qos = AudioInfo, None, None
        self._last_info = None               # the fields of the last audio_info taken
        self._info_topic = node.resolve_topic_name('audio_info')
        self._adapt_info()
        node.create_timer(INFO_PERIOD_S, self._adapt_info)
        self._timer = node.create_timer(0.05, self._on_timer)
        node.add_on_set_parameters_callback(self._on_parameters)
        # the audio last: a source that waits for this subscriber finds it ready
        stamped = node.get_parameter('stamped').value
        node.create_subscription(AudioDataStamped if stamped else AudioData, 'audio',
                                 self._on_audio, AUDIO_SUB_QOS)

    @property
    def start_s(self) -> float:
        """Start stamp of the open stream [s]; None between streams."""
        return self.policy.start_s

    def _on_parameters(self, params) -> SetParametersResult:
        from gesture_synth.audio.io import PCM_FORMATS
        for p in params:
            if p.name == 'sample_format' and str(p.value).upper() not in PCM_FORMATS:
                return SetParametersResult(successful=False, reason=(
                    f'sample_format={p.value!r} must be one of {", ".join(PCM_FORMATS)}.'))
        for p in params:
            if p.name in ('gap_tolerance_s', 'new_stream_gap_s'):
                setattr(self.policy, p.name, float(p.value))
        return SetParametersResult(successful=True)

    def _param(self, name):
        return self.node.get_parameter(name).value

    def current_format(self) -> tuple:
        """Return (rate, channels, sample_format) from audio_info, else the parameters."""
        if self.format is not None:
            return self.format
        return (int(self._param('sample_rate')), int(self._param('channels')),
                str(self._param('sample_format')))

    def _adapt_info(self) -> None:
        """Subscribe audio_info with the QoS its publishers offer (volatile or latched).

        :func:`gesture_synth.synthesis.stream_policy.info_subscription` decides; checked
        every INFO_PERIOD_S, so a publisher of another kind that comes later is matched too.
        Before any publisher is seen it subscribes best effort and volatile, which matches
        every publisher: a source that starts at once (its first chunk before the next
        check) still gives its format (test_ros_ready lost its first chunk to that).
        """
        from gesture_synth.synthesis.stream_policy import info_subscription
        want = info_subscription(
            (i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
             i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)
            for i in self.node.get_publishers_info_by_topic(self._info_topic))
        if want is None:          # no publisher seen yet: a subscription that matches any
            want = self._info_qos or (False, False)
        if want == self._info_qos:
            return
        if self._info_sub is not None:
            self.node.destroy_subscription(self._info_sub)
        reliable, latched = want
        qos = QoSProfile(depth=1 if latched else 10, history=HistoryPolicy.KEEP_LAST,
                         reliability=(ReliabilityPolicy.RELIABLE if reliable
                                      else ReliabilityPolicy.BEST_EFFORT),
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                     else DurabilityPolicy.VOLATILE))
        self._info_sub = self.node.create_subscription(self._info_type, 'audio_info',
                                                       self._on_info, qos)
        self._info_qos = want
        self.node.get_logger().info(
            f'audio_info: subscribed {"reliable" if reliable else "best effort"}, '
            f'{"transient-local" if latched else "volatile"}, as its publishers offer')

    def _on_info(self, msg) -> None:
        # the same message again (a publisher's repeat, or the latched sample that a new
        # subscription of _adapt_info is given once more) has been taken already
        key = (msg.sample_rate, msg.channels, msg.sample_format, msg.coding_format)
        if key == self._last_info:
            return
        self._last_info = key
        try:
            self.format = audio_info_format(msg)
            self.format_wait.end()
        except ParameterError as exc:
            self.stats['bad_messages'] += 1
            self.warn(f'{exc}; keeping {self.current_format()}')
        self._release()

    def _on_audio(self, msg) -> None:
        """Take a chunk, or hold it while its format may still come (:class:`FormatWait`)."""
        if (self.format is None and not self.format_wait.over      # (no graph query after)
                and self.format_wait.hold(time.monotonic(), False,
                                          self.node.count_publishers(self._info_topic) > 0)):
            if not self._held:
                self._adapt_info()          # the QoS its publishers offer, at once
            self._held.append(msg)
            return
        self._release()
        self._take_one(msg)

    def _release(self) -> None:
        """Take the chunks held for the format, in order."""
        held, self._held = self._held, []
        for msg in held:
            self._take_one(msg)

    def _take_one(self, msg) -> None:
        bad = self.stats['bad_messages']
        self.stats['bad_messages'] += 1        # undone below unless the chunk failed
        with guarded(self.warn, 'dropped an audio chunk', self.abandon_stream):
            self._take(msg)
            self.stats['bad_messages'] = bad

    def _stamp(self, msg) -> float:
        from gesture_synth.errors import AudioError
        if not hasattr(msg, 'header'):
            return 0.0
        if not 0 <= msg.header.stamp.nanosec < 1_000_000_000:
            raise AudioError(f'header.stamp.nanosec = {msg.header.stamp.nanosec} is not '
                             'in 0..999999999')
        return check_stamp(from_time_msg(msg.header.stamp), 'header.stamp')

    def _take(self, msg) -> None:
        from gesture_synth.audio.io import pcm_to_float
        from gesture_synth.errors import AudioError
        from gesture_synth.synthesis.stream_policy import clean_samples
        data = msg.audio.data if hasattr(msg, 'audio') else msg.data
        if len(data) == 0:
            raise AudioError('the chunk is empty')
        fmt = self.current_format()
        x, n_bad, clipped = clean_samples(pcm_to_float(bytes(data), fmt[2], fmt[1]))
        stamp = self._on_time(self._stamp(msg), len(x) / fmt[0])
        if stamp is None:
            return
        if n_bad:
            self.stats['dropouts'] += 1
            self.warn(f'audio chunk with {n_bad} non-finite samples: treated as a dropout '
                      '(zeroed)')
        if clipped:
            self.warn('audio chunk with samples beyond full scale (+-1): clipped')
        place = self.policy.place(stamp, fmt)
        if place.gap_s:
            self.stats['gaps'] += 1
        if place.new_stream:
            self.warn(f'{place.reason}: starting a new stream')
            self.end_stream()
        elif place.fill:
            self.warn(f'gap of {place.gap_s:.3f} s in the audio stamps (lost chunks?): filled '
                      'with silence')
            x = np.concatenate([np.zeros(place.fill, np.float32), x])
            stamp -= place.gap_s
        if not self.policy.open:
            self._start(stamp, fmt)
        self.policy.advance(stamp, len(x), time.monotonic())
        self.stats['chunks'] += 1
        self.on_samples(self.start_s, self.resampler.push(x))

    def _on_time(self, stamp: float, duration: float):
        """Return the chunk's stamp on ROS time, or None to skip it (the chain is behind).

        :class:`gesture_synth.synthesis.arrival.Restamper` and ``LagGuard`` decide; here
        their warnings are logged and the skips counted.
        """
        now = self.node.get_clock().now().nanoseconds * 1e-9
        stamp, warning = self.restamper.restamp(stamp, now)
        if warning:
            self.node.get_logger().warning(warning)
        if stamp <= 0.0:
            return stamp                            # unstamped: its lateness is unknown
        step = self.lag.observe(stamp + duration, duration, now)
        if step.warning:
            self.node.get_logger().warning(step.warning)
        if step.skip:
            self.stats['skipped'] += 1
            return None
        if step.resume:
            self.node.get_logger().warning(
                f'caught up to now ({step.late_s:.2f} s behind the audio): '
                f'{self.lag.skipped_s:.2f} s of audio skipped in {self.lag.episodes} '
                'episode(s); a new stream starts')
            self.end_stream()
        return stamp

    def _start(self, stamp: float, fmt: tuple) -> None:
        from gesture_synth.audio.io import StreamResampler
        from gesture_synth.timing import WORKING_SR
        if stamp <= 0.0:
            stamp = self.node.get_clock().now().nanoseconds * 1e-9
        self.policy.begin(stamp, fmt)
        self.resampler = StreamResampler(fmt[0], WORKING_SR)
        self.stats['streams'] += 1

    def end_stream(self) -> None:
        """Finish the current stream (if any): last samples out, then ``on_end()``."""
        if not self.policy.open:
            return
        start_s = self.policy.end()
        tail = self.resampler.flush()
        try:
            if len(tail):
                self.on_samples(start_s, tail)
            self.on_end(start_s)
        finally:
            self.stats['ended'] += 1

    def abandon_stream(self) -> None:
        """Drop the current stream after an unexpected error (a new one starts afresh)."""
        self.policy.end()
        self.resampler = None
        if self.on_abandon is not None:
            self.on_abandon()

    def _on_timer(self) -> None:
        if self.format_wait.expired(time.monotonic()):
            self.warn(f'no audio_info came within {self.format_wait.wait_s:g} s of the first '
                      f'chunk though it has a publisher: decoding as {self.current_format()}')
            self._release()
        if self.policy.idle(time.monotonic()):
            with guarded(self.warn, 'could not finish the stream'):
                self.end_stream()
        lag = self.lag
        self.diagnostics.report(
            lag.skipping or lag.late_s > lag.lag_s,
            f'{lag.late_s:.2f} s behind the audio' + (', catching up' if lag.skipping else ''),
            dict(self.stats, late_s=round(lag.late_s, 3), worst_late_s=round(lag.worst_s, 3),
                 skipped_s=round(lag.skipped_s, 3), catch_ups=lag.episodes,
                 late_episodes=lag.late_episodes,
                 longest_catch_up_s=round(lag.longest_catch_up_s, 3),
                 restamped=self.restamper.restamped))


#: A trajectory chunk starting within this of the previous one's end is joined to it [s].
JOIN_S = 0.2


class GestureOutput:
    """The output half of decoder_node and gesture_pipeline.

    Declares alpha, beta, amplitude (live), urdf, retarget_config, frame_id (read-only) and
    warn_period_s on ``node``; retargets trajectories and publishes them with their phrases.
    """

    def __init__(self, node, synth):
        from std_msgs.msg import String
        from gesture_synth.robot.retarget import Retargeter
        self.node, self.synth = node, synth
        self.warn = throttled_warn(node)
        d = node.declare_parameter
        d('alpha', float(synth.alpha), describe(
            'Unit-selection weight of eq. 21 (rhythm vs. duration).', lo=0.0, hi=1.0))
        d('beta', float(synth.beta), describe(
            'Unit-selection weight of eq. 21 (join cost).', lo=0.0, hi=1.0))
        d('amplitude', float(synth.amplitude), describe(
            'Gain on the motion around the pool mean pose.', lo=0.0, hi=MAX_AMPLITUDE))
        d('urdf', '', describe("URDF to retarget to ('' = urdf/avatar.urdf); read-only.",
                               read_only=True))
        d('retarget_config', '', describe(
            "Retargeting YAML ('' = config/retarget.yaml); read-only.", read_only=True))
        d('frame_id', '', describe('header.frame_id of gesture_trajectory.'))
        self._set_weights(float(node.get_parameter('alpha').value),
                          float(node.get_parameter('beta').value),
                          float(node.get_parameter('amplitude').value))
        urdf = node.get_parameter('urdf').value or share_path('urdf/avatar.urdf')
        config = node.get_parameter('retarget_config').value or share_path(
            'config/retarget.yaml')
        self.retarget = Retargeter.from_yaml(config, urdf)
        self._traj_pub = node.create_publisher(JointTrajectory, 'gesture_trajectory',
                                               TRAJECTORY_QOS)
        self._phrase_pub = node.create_publisher(String, 'gesture_phrases', TRAJECTORY_QOS)
        self._last = None                   # (absolute time [s], URDF pose) last published
        self.next_phrase = 0                # frames before this are published
        self.n_phrases = 0
        self.n_published = 0
        node.add_on_set_parameters_callback(self._on_parameters)

    def _set_weights(self, alpha: float, beta: float, amplitude: float) -> None:
        """Check alpha, beta, amplitude and give them to the synthesizer (their one home)."""
        from gesture_synth.synthesis.unit_selection import check_weights
        check_weights(alpha, beta)
        amplitude = check_amplitude(amplitude)
        self.synth.alpha, self.synth.beta, self.synth.amplitude = alpha, beta, amplitude

    def _on_parameters(self, params) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        if 'lag_s' in values and values['lag_s'] != self.synth.lag_s:
            return SetParametersResult(successful=False, reason='lag_s is fixed at start '
                                       '(restart the node with the new lag_s).')
        try:
            self._set_weights(float(values.get('alpha', self.synth.alpha)),
                              float(values.get('beta', self.synth.beta)),
                              float(values.get('amplitude', self.synth.amplitude)))
        except GestureSynthError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def publish(self, traj: Trajectory, stamp_s: float) -> None:
        """Retarget traj (BVH channels, times from the stream start) and publish it.

        ``stamp_s`` [s] is the wall time at which ``traj`` time 0 plays.
        """
        if not len(traj):
            return
        out = self.retarget.apply(traj)
        times, pos = out.times + stamp_s, out.positions
        if self._last is not None and 0.0 < times[0] - self._last[0] <= JOIN_S:
            times = np.concatenate([[self._last[0]], times])      # seamless with the last
            pos = np.concatenate([self._last[1][None, :], pos])
        self._last = (float(times[-1]), pos[-1].copy())
        joined = Trajectory(out.joint_names, times - times[0], pos)
        self._traj_pub.publish(trajectory_to_msg(
            joined, float(times[0]), self.node.get_parameter('frame_id').value))
        self.n_published += 1

    def publish_phrases(self, segments, offset_frames: int = 0) -> None:
        """Publish committed phrases ``(state, start_frame, n_frames)`` as JSON strings.

        ``segments`` may repeat phrases already published (a window of the recent ones):
        only those starting after the last published one go out.
        """
        import json
        from std_msgs.msg import String
        from gesture_synth.timing import frames_to_seconds
        names = list(self.synth.model.class_names)
        for state, start, n in segments:
            start = offset_frames + int(start)
            if start < self.next_phrase:
                continue
            self.next_phrase = start + 1
            self.n_phrases += 1
            state = int(state)
            name = names[state] if state < len(names) else str(state)
            self._phrase_pub.publish(String(data=json.dumps({
                'class': name, 'state': state, 'start_s': frames_to_seconds(start),
                'duration_s': frames_to_seconds(n)})))
