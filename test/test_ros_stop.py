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

"""Every node's process stops on Ctrl-C and on SIGTERM, with exit code 0, every time.

Each node runs as its own process (its ``main``; audio_source playing a WAV in a loop), is
stopped once it is spinning, and is started again, 20 times in a row, SIGINT and SIGTERM in
turn. All nodes of a round start and are stopped at once (as a launch file's Ctrl-C does),
which keeps the test to a few minutes. A hang fails the test after a generous liveness
bound; how fast they stop is measured by benchmarks/bench_fuzz.py, not asserted here.
"""

import os
import pathlib
import signal
import time

import pytest

from rosutil import spawn_node, stop_nodes  # skips without rclpy

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NS = f'/stop_{os.getpid()}'
ROUNDS = 20
#: What each node logs once its constructor is done (it is spinning then), its parameters.
NODES = {
    'player_node': ('publishing', {}),
    'decoder_node': ('decoder: lag', {}),
    'prosody_node': ('prosody: label lag', {}),
    'pipeline_node': ('gesture_pipeline:', {}),
    'dynamixel_node': ('unconfigured', {'port': '/dev/null'}),
    'audio_source': ('playing', {'loop': 'true'}),
    'audio_player': ('playing', {}),         # audio on a device, or nothing (none here)
}


def _start_all(k: int, folder: pathlib.Path, wav: str) -> dict:
    """Start every node of round k; return {module: (process, log path)} once all spin."""
    started = {}
    for module, (_, params) in NODES.items():
        log = folder / f'{module}_{k}.log'
        params = dict(params, file=wav) if module == 'audio_source' else params
        started[module] = (spawn_node(module, params, log, NS), log)
    for module, (proc, log) in started.items():   # no clock: however slow the host, a node
        while NODES[module][0] not in log.read_text():    # either starts or dies
            assert proc.poll() is None, f'{module} died at start:\n{log.read_text()}'
            time.sleep(0.05)
    return started


def test_every_node_stops_on_sigint_and_sigterm_every_time(tmp_path, sentence_wav):
    for k in range(ROUNDS):
        started = _start_all(k, tmp_path, str(sentence_wav))
        time.sleep(0.05 * (k % 5))                     # stop them at different moments
        sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
        codes = stop_nodes([proc for proc, _ in started.values()], sig)
        for (module, (_, log)), code in zip(started.items(), codes):
            text = log.read_text()
            assert code == 0, f'{module}, round {k}, after {sig.name}: exit {code}\n{text}'
            assert 'Traceback' not in text, f'{module}, round {k}:\n{text}'


def test_an_aborted_node_writes_where_each_thread_was(tmp_path):
    # what stop_nodes does to a node that hangs: SIGABRT, on which the node's faulthandler
    # writes every thread's Python stack to its log (here the node is only spinning)
    log = tmp_path / 'player_node.log'
    proc = spawn_node('player_node', {}, log, NS)
    while NODES['player_node'][0] not in log.read_text():
        assert proc.poll() is None, log.read_text()
        time.sleep(0.05)
    proc.send_signal(signal.SIGABRT)
    assert proc.wait(timeout=60) == -signal.SIGABRT
    text = log.read_text()
    assert 'most recent call first' in text and 'spin_until_stopped' in text, text
