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

"""A node's process: spin until a signal, release the endpoints, exit within a deadline.

:func:`run` is the body of each node's ``main``; :func:`init_with_python_signals`,
:func:`spin_until_stopped`, :func:`release_endpoints` and :func:`flush_and_exit` are its
steps, for a node (dynamixel_arms) whose stop runs a sequence of its own.
"""

import faulthandler
import logging
import os
import signal
import sys
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from rclpy.signals import SignalHandlerOptions

from gesture_synth.audio.process_group import kill_all_groups
from gesture_synth.nodes.bridge.cpu_priority import lower_niceness, niceness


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
        lower_to_parameter(node)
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


def lower_to_parameter(node) -> None:
    """Lower the process's threads to the node's ``niceness`` parameter, if it has one.

    Here, in the process's own runner, not in the node: a node built inside another program
    (a test, a composition) leaves that program's priority alone. Logged either way; a
    refusal is a warning and the node runs on as launched.
    """
    if not node.has_parameter('niceness'):
        return
    target = int(node.get_parameter('niceness').value)
    refused = lower_niceness(target)
    if refused:
        node.get_logger().warning(refused)
    else:
        node.get_logger().info(f'threads at niceness {niceness()} '
                               f'(parameter niceness {target})')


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

    A fatal signal (SIGABRT, SIGSEGV, …) first writes every thread's Python stack to
    stderr (:mod:`faulthandler`: a C handler, it needs no GIL). A stop can still hang for
    good when a C call holds the GIL, so that no thread of the exit deadline runs (1 stop of
    140 in a CI run, pipeline_node after SIGTERM, not reproduced in 40 more). A supervisor
    that aborts the hung process then learns where it hung (test/rosutil.stop_nodes does).
    """
    global _DEADLINE_ON_SIGNAL
    _DEADLINE_ON_SIGNAL = bool(deadline)
    STOP_REQUESTED.clear()
    faulthandler.enable(all_threads=True)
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


def exit_within(after_s: float) -> None:
    """Make the process exit (code 0) at the latest ``after_s`` from now, even if it hangs."""
    _exit_by_deadline(0, after_s)


def _exit_by_deadline(code: int, after_s: float = STOP_DEADLINE_S) -> None:
    """Make the process exit with ``code`` after ``after_s``, even if teardown hangs.

    The timer thread exits without flushing: flushing takes the stdio locks that the main
    thread may hold at that instant (rcutils printing a log line), and a deadline that can
    deadlock is none (1 stop in 100 hung so in test_ros_stop).
    """
    timer = threading.Timer(after_s, exit_now, (code,))
    timer.daemon = True
    timer.start()
