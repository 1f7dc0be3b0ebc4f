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

"""Benchmark: how long each node takes from its process start to ready, cold and warm.

*Ready* is the stamp of the line each node logs at the end of its constructor (its
publishers and subscriptions exist, its warm-up has run) minus the wall time just before
the process was started; *CPU* is the process's user + system time at that moment
(``/proc/<pid>/stat``), which a loaded host does not inflate as it does the wall time.
*Cold* (the first start) is with an empty numba cache (``NUMBA_CACHE_DIR`` set to a new
folder: the first run after a build, when every ``cache=True`` kernel is compiled); *warm*
are the starts after it, with that cache, the second start the first of them (the target
of issue 21: ready within 3 s on an idle 2-core machine). Every node of setup.py is
started: audio_player and mic_source on a private PulseAudio server with a null sink
(test/soundserver.py; its monitor is the input), dynamixel_arms unconfigured (no servos
needed). The load average is printed: on this shared machine wall times under load are
several times the CPU times.

Usage: ``python benchmarks/bench_node_start.py [--quick]`` (needs the rclpy wheels,
audio_common_msgs and gesture_synth_interfaces of ROS_ON_PIP.md, and pulseaudio,
pulseaudio-utils and libasound2-plugins for the two audio nodes; quick: the first and the
second start of every node; full: the first and three warm starts).
"""

import argparse
import contextlib
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))          # the tests' sound server
from soundserver import missing_tools, PulseServer  # noqa: E402

#: Each node's module and the start of the line it logs when its constructor ends (setup.py's
#: executables, all of them; audio_player's when its output is open, before it subscribes).
NODES = {'audio_source': ('audio_source', 'playing '),
         'mic_source': ('mic_source', 'mic_source: '),
         'prosody_node': ('prosody_node', 'prosody: '),
         'decoder_node': ('decoder_node', 'decoder: '),
         'player_node': ('player_node', 'publishing '),
         'gesture_pipeline': ('pipeline_node', 'gesture_pipeline: '),
         'dynamixel_arms': ('dynamixel_node', 'dynamixel_arms: '),
         'speech_gestures': ('say_node', 'speech_gestures: '),
         'audio_player': ('audio_player', 'playing audio on ')}
#: The nodes that need a sound server.
SOUND = ('mic_source', 'audio_player')
#: A start that logs nothing for this long is reported as failed [s] (a hang, not timing).
START_BOUND_S = 300.0
STAMP = re.compile(r'\[INFO\] \[(\d+\.\d+)\] \[[^\]]*\]: (.*)')


def _cpu_s(pid: int) -> float:
    """Return user + system CPU time [s] of a running process."""
    fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def start_once(node: str, cache: pathlib.Path, wav: pathlib.Path) -> tuple:
    """Start one node process; return (wall s to ready, CPU s to ready); NaN on failure."""
    module, ready = NODES[node]
    args = [sys.executable, '-m', f'gesture_synth.nodes.{module}', '--ros-args',
            '-r', f'__ns:=/bench_start_{os.getpid()}']
    if node == 'audio_source':
        args += ['-p', f'file:={wav}']
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache),
               ROS_DOMAIN_ID=str(201 + os.getpid() % 30))
    t0 = time.time()
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    out = (float('nan'), float('nan'))
    try:
        deadline = time.monotonic() + START_BOUND_S
        for line in proc.stdout:
            m = STAMP.search(line)
            if m and m.group(2).startswith(ready):
                out = (float(m.group(1)) - t0, _cpu_s(proc.pid))
                break
            if time.monotonic() > deadline:
                break
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return out


def measure(nodes, warm_starts: int, wav: pathlib.Path) -> dict:
    """Return {node: {'cold': (wall, cpu), 'warm': [(wall, cpu), ...]}} in start order."""
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for node in nodes:
            cache = pathlib.Path(tmp) / node
            cache.mkdir()
            first = start_once(node, cache, wav)     # compiles every kernel into cache
            results[node] = {'cold': first, 'warm': [start_once(node, cache, wav)
                                                     for _ in range(warm_starts)]}
    return results


def _speech(folder: pathlib.Path) -> pathlib.Path:
    """Write a short espeak-ng WAV for audio_source to open."""
    out = folder / 'start.wav'
    subprocess.run([shutil.which('espeak-ng') or 'espeak-ng', '-w', str(out), 'Hello.'],
                   check=True, capture_output=True)
    return out


def _cell(pair) -> str:
    return '—' if pair is None else f'{pair[0]:.1f} / {pair[1]:.1f}'


def run(quick: bool) -> str:
    """Return the Markdown table of start times per node."""
    load0 = os.getloadavg()[0]
    missing = missing_tools()
    nodes = [n for n in NODES if not (missing and n in SOUND)]
    with tempfile.TemporaryDirectory() as tmp, \
            (contextlib.nullcontext() if missing else PulseServer()):
        wav = _speech(pathlib.Path(tmp))
        results = measure(nodes, 1 if quick else 3, wav)
    load1 = os.getloadavg()[0]
    lines = [f'Load average {load0:.1f} before, {load1:.1f} after, on {os.cpu_count()} '
             'cores. Wall / CPU seconds from the process start to ready (nan: it never '
             'logged its ready line).', '',
             '| node | first start (empty numba cache) | second start | warm, median | '
             'warm, max | warm starts |',
             '| --- | --- | --- | --- | --- | --- |']
    for node, r in results.items():
        warm = sorted(r['warm'])
        median = warm[len(warm) // 2] if warm else None
        lines.append(f'| {node} | {_cell(r["cold"])} | '
                     f'{_cell(r["warm"][0] if warm else None)} | {_cell(median)} | '
                     f'{_cell(warm[-1] if warm else None)} | {len(warm)} |')
    if missing:
        lines += ['', f'Not started: {", ".join(SOUND)} (no sound server: '
                  f'{", ".join(missing)} missing).']
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='the first and the second start of every node (CI smoke run)')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
