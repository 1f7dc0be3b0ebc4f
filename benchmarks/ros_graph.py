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

"""Plumbing the ROS benchmarks share: node processes, a spinning probe, waiting.

Imported by ``bench_ros_chain.py``, ``bench_say.py`` and ``bench_fuzz.py`` (all run alone or from
``run_all.py``, with this folder on ``sys.path``); rclpy is imported only when used.
"""

import contextlib
import os
import subprocess
import sys
import threading
import time


def spawn(module: str, params: dict, namespace: str, domain: int, log) -> subprocess.Popen:
    """Start ``gesture_synth.nodes.<module>`` as its own process on a ROS domain."""
    args = [sys.executable, '-m', f'gesture_synth.nodes.{module}', '--ros-args', '-r',
            f'__ns:={namespace}']
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    return subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                            stdout=log, stderr=subprocess.STDOUT)


@contextlib.contextmanager
def spinning(ctx, node, threads: int = 1):
    """Spin ``node`` in a background thread (``threads`` > 1: a multi-threaded executor)."""
    from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                                 SingleThreadedExecutor)
    ex = (MultiThreadedExecutor(num_threads=threads, context=ctx) if threads > 1
          else SingleThreadedExecutor(context=ctx))
    ex.add_node(node)

    def spin():
        with contextlib.suppress(ExternalShutdownException):
            ex.spin()
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        yield
    finally:
        ex.shutdown(timeout_sec=2.0)
        thread.join(timeout=5.0)


def wait(predicate, timeout_s: float) -> bool:
    """Poll ``predicate`` every 10 ms until it holds or ``timeout_s`` passes; return it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not predicate():
        time.sleep(0.01)
    return bool(predicate())
