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


"""process_exit.finish: a command's process ends as after a normal exit, only sooner."""

import os
import pathlib
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]
PROBE = '''
import atexit, sys, threading, time
from gesture_synth.process_exit import finish
atexit.register(lambda: print("atexit ran", end=""))
threading.Thread(target=lambda: (time.sleep(0.2), print("thread done ", end=""))).start()
from concurrent.futures import ThreadPoolExecutor
ThreadPoolExecutor(max_workers=1).submit(int)   # left open: its idle worker must not block
sys.stdout.write("unflushed ")
finish(3)
'''


def _env() -> dict:
    """Environment of a child: this checkout first on the path."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))


def test_finish_joins_threads_runs_atexit_flushes_and_keeps_the_code():
    """Threads joined, atexit handlers run, buffered output written, exit status kept.

    A thread pool left open does not keep the process alive (as at a normal exit).
    """
    proc = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                          env=_env(), timeout=60)
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout == 'unflushed thread done atexit ran'


def test_the_command_line_writes_the_same_file_and_keeps_its_exit_status(tmp_path):
    """``python -m gesture_synth.cli`` (cli.run): the BVH of cli.main byte for byte; status 2."""
    import soundfile
    from gesture_synth import cli
    y, sr = soundfile.read(REPO / 'examples' / 'hello.wav', dtype='int16')
    clip = tmp_path / 'clip.wav'
    soundfile.write(clip, y[:3 * sr], sr, subtype='PCM_16')
    assert cli.main(['synthesize', str(clip), '-o', str(tmp_path / 'in.bvh')]) == 0
    run = [sys.executable, '-m', 'gesture_synth.cli', 'synthesize']
    proc = subprocess.run(run + [str(clip), '-o', str(tmp_path / 'out.bvh')], cwd=REPO,
                          capture_output=True, text=True, env=_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert 'frames' in proc.stdout
    assert (tmp_path / 'out.bvh').read_bytes() == (tmp_path / 'in.bvh').read_bytes()
    missing = [str(tmp_path / 'missing.wav'), '-o', str(tmp_path / 'm.bvh')]
    proc = subprocess.run(run + missing, cwd=REPO, capture_output=True, text=True, env=_env(),
                          timeout=60)
    assert proc.returncode == 2
    assert 'no such audio file' in proc.stderr
