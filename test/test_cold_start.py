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

"""What a fresh process imports, so that the first call is fast (issue 22).

Structural checks only: each one runs a new interpreter and reads its ``sys.modules``; the
times are measured in ``benchmarks/bench_cold_start.py``, never asserted here.
"""

import json
import os
import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = REPO / 'examples'
#: Packages whose import costs tenths of a second each on a 2-core machine.
HEAVY = ('numpy', 'scipy', 'numba', 'sklearn', 'hmmlearn', 'soundfile', 'matplotlib', 'yaml')


def _imported_after(code: str) -> set:
    """Run ``code`` in a new interpreter; return the top-level packages it imported."""
    probe = (code + '\nimport json, sys\n'
             'print(json.dumps(sorted({m.split(".")[0] for m in sys.modules})))')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         env=env, timeout=120, check=True).stdout
    return set(json.loads(out.splitlines()[-1]))


def test_the_command_line_parser_imports_no_numeric_stack():
    """``gesture-synth -h`` builds every subcommand's options: none may import numpy."""
    got = _imported_after('from gesture_synth.cli import build_parser\nbuild_parser()')
    assert not got & set(HEAVY), sorted(got & set(HEAVY))


def test_the_features_help_states_the_pitch_trackers_range():
    """The parser does not import audio.pitch, so its help repeats the range: keep them equal."""
    from gesture_synth.audio.pitch import FMAX_HZ, FMIN_HZ
    from gesture_synth.cli import build_parser
    sub = next(a for a in build_parser()._actions if a.dest == 'command')
    helps = {a.dest: a.help for a in sub.choices['features']._actions}
    assert f'(default {FMIN_HZ:g})' in helps['fmin']
    assert f'(default {FMAX_HZ:g})' in helps['fmax']


def test_synthesis_imports_neither_training_nor_scipy_subpackages():
    """A read model decodes and retargets without hmmlearn, scikit-learn, scipy subpackages.

    scipy.signal, scipy.fft and scipy.spatial are checked; numba itself imports scipy.linalg.
    """
    got = _imported_after('import gesture_synth.outputs.files, gesture_synth.performance\n'
                          'from gesture_synth.synthesis.utterances import UtterancePlanner\n'
                          'UtterancePlanner.load()\n'
                          'import sys\n'
                          'late = {"scipy.signal", "scipy.fft", "scipy.spatial"}\n'
                          'assert not late & set(sys.modules), late & set(sys.modules)')
    assert not got & {'sklearn', 'hmmlearn', 'matplotlib'}, sorted(got)


def test_an_audio_subscribers_warm_up_loads_the_resampling_of_other_rates():
    """warm_up_resampling loads what a first chunk at another rate needs (scipy.signal).

    Loaded on that chunk instead (1.2-1.5 s idle, seconds under load), the chunks arriving
    meanwhile queued up behind it, and test_ros_ready lost the start of its speech.
    """
    _imported_after('import sys\n'
                    'from gesture_synth.synthesis.stream_policy import warm_up_resampling\n'
                    'assert "scipy.signal" not in sys.modules\n'
                    'warm_up_resampling(16000)\n'
                    'assert "scipy.signal" in sys.modules\n'
                    'from gesture_synth.audio.io import StreamResampler\n'
                    'StreamResampler(22050).push([0.0] * 441)\n')


def test_short_subcommands_get_one_blas_thread_unless_the_user_set_one(monkeypatch):
    """cli.one_blas_thread: synthesize, say, features; not train; a user's count is kept."""
    from gesture_synth.cli import one_blas_thread
    monkeypatch.delenv('OPENBLAS_NUM_THREADS', raising=False)
    one_blas_thread(['train', 'corpus', '-o', 'm.npz'])
    assert 'OPENBLAS_NUM_THREADS' not in os.environ
    one_blas_thread(['-v', 'synthesize', 'a.wav', '-o', 'a.bvh'])
    assert os.environ['OPENBLAS_NUM_THREADS'] == '1'
    monkeypatch.setenv('OPENBLAS_NUM_THREADS', '2')
    one_blas_thread(['say', 'Hello.', '--bvh', 'a.bvh'])
    assert os.environ['OPENBLAS_NUM_THREADS'] == '2'


@pytest.mark.slow
def test_warm_up_compiles_every_kernel_a_synthesis_then_only_loads(tmp_path):
    # real numba, a cache of its own: what warm-up leaves is all that synthesize needs (the
    # kernels JIT: those compiled ahead of time need no cache)
    cache = tmp_path / 'numba_cache'
    path = [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), GESTURE_SYNTH_JIT='1',
               PYTHONPATH=os.pathsep.join(path))

    def run(*args):
        done = subprocess.run([sys.executable, '-m', 'gesture_synth.cli', *args], env=env,
                              capture_output=True, text=True, timeout=900, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        return done.stdout

    assert 'compiled' in run('warm-up')
    compiled = sorted(p.name for p in cache.rglob('*.nbc'))
    assert len(compiled) >= 10                       # the synthesis's and live chain's kernels
    run('synthesize', str(EXAMPLES / 'hello.wav'), '-o', str(tmp_path / 'hello.bvh'))
    assert sorted(p.name for p in cache.rglob('*.nbc')) == compiled     # nothing new compiled
