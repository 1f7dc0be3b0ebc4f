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

"""Helpers for the node tests with the real rclpy: one context per test, a spinning thread.

Every test run gets its own ROS_DOMAIN_ID (from the process id) so that parallel runs on
one machine, and a running ROS graph, do not hear each other.
"""

import contextlib
import gc
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

from conftest import require

rclpy = require('rclpy', 'the real rclpy: run scripts/setup_ros.sh')
from rclpy.context import Context  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402

#: Domain of this test run: 1..200 (valid DDS domains on Linux go to 232).
DOMAIN_ID = 1 + os.getpid() % 200
REPO = pathlib.Path(__file__).resolve().parents[1]
#: Liveness bound for a node process to stop [s]: a hang, not a timing window.
STOP_BOUND_S = 60.0
#: How long a hung node is given to write its stacks after SIGABRT before SIGKILL [s].
ABORT_WAIT_S = 10.0


def require_audio_msgs():
    """Skip the test unless the audio_common_msgs build of setup_ros.sh is importable."""
    return require('audio_common_msgs.msg', 'build it with scripts/setup_ros.sh')


@contextlib.contextmanager
def ros_context():
    """Yield an initialised rclpy Context on this run's domain; shut it down afterwards."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    try:
        yield ctx
    finally:
        gc.collect()        # entities nobody destroyed go while DDS still runs: collected
        if ctx.ok():        # after the shutdown, an action client blocked in Fast DDS for good
            rclpy.shutdown(context=ctx)


class Spinner:
    """Spin nodes in a background thread; stop and destroy them on exit.

    Use as ``with Spinner(ctx, node_a, node_b) as spin: spin.wait_for(lambda: ..., 5.0)``.
    The thread spins in short turns and is joined before the executor is shut down: shutting
    an executor down while another thread spins it leaves that thread a destroyed guard
    condition (rclpy: "'NoneType' object has no attribute 'handle'", seen under load).
    """

    def __init__(self, ctx, *nodes):
        self.ctx = ctx
        self.nodes = list(nodes)
        self.executor = SingleThreadedExecutor(context=ctx)
        for node in self.nodes:
            self.executor.add_node(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        with contextlib.suppress(ExternalShutdownException):
            while not self._stop.is_set() and self.ctx.ok():
                self.executor.spin_once(timeout_sec=0.05)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=STOP_BOUND_S)        # a liveness bound: a hung callback
        self.executor.shutdown(timeout_sec=2.0)
        for node in self.nodes:
            node.destroy_node()
        return False

    @staticmethod
    def wait_for(predicate, timeout_s: float = 10.0, poll_s: float = 0.01) -> bool:
        """Return True as soon as predicate() holds, False after timeout_s."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(poll_s)
        return bool(predicate())


def yaml_parameters(node_name: str, file: str = 'gesture_synth.yaml') -> tuple:
    """Return a node's ``ros__parameters`` from config/ as (dict, parameter overrides)."""
    import pathlib
    import yaml
    from rclpy.parameter import Parameter
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / file
    params = yaml.safe_load(path.read_text())[node_name]['ros__parameters']
    return params, [Parameter(k, value=v) for k, v in params.items()]


def spawn_node(module: str, params: dict, log: pathlib.Path, namespace: str
               ) -> subprocess.Popen:
    """Start ``gesture_synth.nodes.<module>`` as its own process (its ``main``).

    It runs on this run's ROS domain under ``namespace``, with ``params`` as ``-p k:=v``;
    stdout and stderr go to the file ``log``.
    """
    args = [sys.executable, '-m', f'gesture_synth.nodes.{module}', '--ros-args', '-r',
            f'__ns:={namespace}']
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
    with open(log, 'w') as out:
        return subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT,
                                cwd=str(REPO))


def stop_nodes(procs, sig: signal.Signals = signal.SIGINT) -> list:
    """Signal every node process still running, then return their exit codes.

    A process that has not exited STOP_BOUND_S after its signal is killed: its code is
    'killed' (a hang; how fast they stop is measured in benchmarks/bench_fuzz.py). It is
    sent SIGABRT first, on which a node (runner.init_with_python_signals) writes every
    thread's stack to its log: the failure then shows where it hung.
    """
    for p in procs:
        if p.poll() is None:
            p.send_signal(sig)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=STOP_BOUND_S))
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGABRT)
            try:
                p.wait(timeout=ABORT_WAIT_S)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            codes.append('killed')
    return codes
