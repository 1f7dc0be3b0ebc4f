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

Each node runs as its own process (its ``main``), is stopped once it is spinning, and is
started again, several times in a row, SIGINT and SIGTERM in turn. A hang fails the test
after a generous wait; how fast it stops is for benchmarks/, not asserted here.
"""

import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from rosutil import DOMAIN_ID  # skips without rclpy

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NS = f'/stop_{os.getpid()}'
REPO = pathlib.Path(__file__).resolve().parents[1]
ROUNDS = 4
#: What each node logs once its constructor is done: it is spinning then.
NODES = {
    'player_node': ('publishing', {}),
    'decoder_node': ('decoder: lag', {}),
    'prosody_node': ('prosody: label lag', {}),
    'pipeline_node': ('gesture_pipeline:', {}),
    'dynamixel_node': ('unconfigured', {'port': '/dev/null'}),
}


def _start(module, params, log):
    args = [sys.executable, '-m', f'gesture_synth.nodes.{module}', '--ros-args', '-r',
            f'__ns:={NS}']
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
    with open(log, 'w') as out:
        return subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT,
                                cwd=str(REPO))


@pytest.mark.parametrize('module', sorted(NODES))
def test_every_node_stops_on_sigint_and_sigterm(module, tmp_path, sentence_wav):
    marker, params = NODES[module]
    for k in range(ROUNDS):
        log = tmp_path / f'{module}_{k}.log'
        proc = _start(module, params, log)
        try:
            deadline = time.monotonic() + 60.0
            while marker not in log.read_text():
                assert proc.poll() is None, log.read_text()
                assert time.monotonic() < deadline, f'{module} did not start:\n{log.read_text()}'
                time.sleep(0.05)
            time.sleep(0.05 * k)                      # stop it at different moments
            sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
            proc.send_signal(sig)
            code = proc.wait(timeout=30.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert code == 0, f'{module} after {sig.name}: exit {code}\n{log.read_text()}'
        text = log.read_text()
        assert 'Traceback' not in text, text


def test_audio_source_stops_while_playing(tmp_path, sentence_wav):
    for k in range(ROUNDS):
        log = tmp_path / f'audio_source_{k}.log'
        proc = _start('audio_source', {'file': sentence_wav, 'loop': 'true'}, log)
        try:
            deadline = time.monotonic() + 60.0
            while 'playing' not in log.read_text():
                assert proc.poll() is None, log.read_text()
                assert time.monotonic() < deadline, log.read_text()
                time.sleep(0.05)
            proc.send_signal(signal.SIGINT if k % 2 == 0 else signal.SIGTERM)
            code = proc.wait(timeout=30.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert code == 0, log.read_text()
