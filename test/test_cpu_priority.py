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

"""The live chain's niceness: every thread lowered, never raised, a refusal one line.

Each case runs in a fresh Python process (a lowered niceness would stay with pytest's own
threads). The kernel is the reference: each thread's niceness is read from
``/proc/<pid>/task/<tid>/stat`` (field 19), not from the code under test.
"""

import json
import os
import pathlib
import subprocess
import sys
import textwrap
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
#: An unprivileged user that a case run as root becomes (after its imports).
NOBODY = 65534


def _run(body: str) -> dict:
    """Run ``body`` in a fresh interpreter (two threads alive); return its JSON output."""
    code = textwrap.dedent('''
        import json, os, pathlib, threading
        from gesture_synth.nodes.bridge.cpu_priority import lower_niceness
        stop = threading.Event()
        worker = threading.Thread(target=stop.wait, daemon=True)
        worker.start()
        def kernel():
            out = {}
            for tid in os.listdir('/proc/self/task'):
                stat = pathlib.Path(f'/proc/self/task/{tid}/stat').read_text()
                out[tid] = int(stat.rsplit(')', 1)[1].split()[16])
            return out
    ''') + textwrap.dedent(body)
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          cwd=str(REPO), env=dict(os.environ, PYTHONPATH=str(REPO)),
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _privileged() -> bool:
    return os.geteuid() == 0


def test_every_thread_is_lowered_or_the_refusal_is_one_line():
    out = _run('''
        why = lower_niceness(-10)
        print(json.dumps({'why': why, 'nice': kernel()}))
    ''')
    assert len(out['nice']) >= 2
    if _privileged():
        assert out['why'] == ''
        assert set(out['nice'].values()) == {-10}, out
        out = _run(f'''                                # and as a user without the right
            os.setgid({NOBODY})
            os.setuid({NOBODY})
            print(json.dumps({{'why': lower_niceness(-10), 'nice': kernel()}}))
        ''')
    assert out['why'].startswith('could not lower the niceness to -10 (Permission denied)')
    assert 'CAP_SYS_NICE' in out['why'] and 'niceness:=0' in out['why']
    assert '\n' not in out['why']
    assert set(out['nice'].values()) == {os.getpriority(os.PRIO_PROCESS, 0)}


@pytest.mark.ros
def test_a_node_built_in_another_program_leaves_its_niceness_alone():
    import rosutil  # noqa: F401  (skips without rclpy)
    out = _run('''
        import rclpy
        from gesture_synth.nodes.prosody_node import ProsodyNode
        rclpy.init()
        node = ProsodyNode()
        print(json.dumps({'niceness': node.get_parameter('niceness').value,
                          'nice': kernel(), 'before': os.getpriority(os.PRIO_PROCESS, 0)}))
    ''')
    assert out['niceness'] == -10
    assert set(out['nice'].values()) == {out['before']}


def test_a_lower_niceness_is_never_raised():
    out = _run('''
        before = kernel()
        os.setpriority(os.PRIO_PROCESS, 0, 7)       # the main thread only, as launched
        print(json.dumps({'why': lower_niceness(12), 'before': before, 'nice': kernel(),
                          'main': str(os.getpid())}))
    ''')
    assert out['why'] == ''
    assert out['nice'].pop(out['main']) == 7           # not raised to 12
    out['before'].pop(out['main'])
    assert out['nice'] == out['before']                # nor the other thread


def test_a_niceness_outside_the_range_is_named():
    out = _run('''
        print(json.dumps({'why': lower_niceness(-30), 'nice': kernel()}))
    ''')
    assert out['why'] == 'niceness -30 is outside -20..19: set the parameter in that range'
    assert len(set(out['nice'].values())) == 1


@pytest.mark.ros
def test_the_live_chain_nodes_run_lowered(tmp_path):
    from rosutil import spawn_node, stop_nodes   # skips without rclpy
    logs = {name: tmp_path / f'{name}.log' for name in ('prosody_node', 'decoder_node')}
    procs = [spawn_node(name, {}, log, f'/test_priority_{os.getpid()}')
             for name, log in logs.items()]
    try:
        for proc, log in zip(procs, logs.values()):
            _wait_for(lambda: _started(log) or proc.poll() is not None)
            assert proc.poll() is None, log.read_text()
            nice = _kernel_niceness(proc.pid)
            if _privileged():
                assert set(nice.values()) == {-10}, (nice, log.read_text())
                assert len(nice) > 3                       # DDS's threads too
            else:
                assert 'could not lower the niceness to -10' in log.read_text()
    finally:
        stop_nodes(procs)


def _started(log: pathlib.Path) -> bool:
    """Whether the node's runner has logged the niceness it set, or its refusal."""
    text = log.read_text()
    return 'threads at niceness' in text or 'could not lower the niceness' in text


def _wait_for(ready, bound_s: float = 300.0) -> None:
    """Poll ``ready`` until true; a liveness bound, not a timing assertion."""
    deadline = time.monotonic() + bound_s
    while not ready():
        assert time.monotonic() < deadline, 'the node never logged its start'
        time.sleep(0.1)


def _kernel_niceness(pid: str = 'self') -> dict:
    """Return {tid: niceness} of every thread of ``pid``, as the kernel reports them."""
    out = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            stat = pathlib.Path(f'/proc/{pid}/task/{tid}/stat').read_text()
        except OSError:
            continue
        out[int(tid)] = int(stat.rsplit(')', 1)[1].split()[16])   # field 19: nice
    return out
