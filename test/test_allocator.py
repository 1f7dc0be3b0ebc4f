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

"""The short subcommands' allocator keeps freed memory: the next block's arrays reuse it."""

import pathlib
import resource
import subprocess
import sys

import numpy as np
import pytest
import soundfile

from gesture_synth.cli import one_blas_thread

HELLO = pathlib.Path(__file__).resolve().parents[1] / 'examples' / 'hello.wav'

#: ``gesture-synth`` as its console script runs it (the policy on), and the same without the
#: allocator's policy (the BLAS thread rule and the exit kept, so that only it differs).
WITH_POLICY = 'import sys; from gesture_synth.cli import run; run()'
WITHOUT_POLICY = ('import sys; from gesture_synth.cli import finish, main, one_blas_thread; '
                  'one_blas_thread(sys.argv[1:]); finish(main())')


def page_faults(code: str, argv: list) -> int:
    """Minor page faults of a fresh process that runs ``code`` with ``argv``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_minflt
    subprocess.run([sys.executable, '-c', code] + argv, check=True, capture_output=True)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_minflt - before


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc mallopt')
def test_a_long_synthesis_faults_fewer_pages_in(tmp_path):
    # 200 s of speech in 65 s blocks: each block's arrays of megabytes took fresh pages,
    # faulted in one by one (issue 22: most of the offline hour's kernel time); with the
    # policy they come from the memory the last block freed. Counts, not times: measured
    # 25,100-25,500 against 14,900-15,900
    y, sr = soundfile.read(HELLO, dtype='float32')
    wav = tmp_path / 'long.wav'
    soundfile.write(wav, np.tile(y, int(np.ceil(200 * sr / len(y)))), sr)
    argv = ['synthesize', str(wav), '-o', str(tmp_path / 'out.bvh')]
    assert page_faults(WITH_POLICY, argv) < 0.8 * page_faults(WITHOUT_POLICY, argv)


def test_only_the_short_subcommands_change_the_process():
    # the same commands that get one BLAS thread (a node or train keeps its allocator)
    assert one_blas_thread(['-v', 'synthesize', 'a.wav', '-o', 'a.bvh'])
    assert one_blas_thread(['say', 'Hello.', '--bvh', 'a.bvh'])
    assert not one_blas_thread(['train', 'corpus', '-o', 'm.npz'])
