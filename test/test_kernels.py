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

"""The compiled-ahead kernels against their JIT forms, and what a fresh process imports.

Each kernel's compiled forms are fed the arguments of its real calls (recorded while the
shipped model plans and streams ``examples/hello.wav``, and while a small branch HMM is
fitted and labels online) and must give what the JIT form gives, bit for bit, in the
return value and in every array it writes. Structural checks only; times are measured in
``benchmarks/bench_cold_start.py``, never asserted here. The extension is built by
``scripts/setup.sh`` (``gesture-synth build-kernels``, about a minute).
"""

import copy
import importlib
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from gesture_synth import kernels

REPO = pathlib.Path(__file__).resolve().parents[1]
HELLO = REPO / 'examples' / 'hello.wav'
#: Recorded calls replayed per kernel.
CALLS = 4


def _env(**extra) -> dict:
    path = [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]
    env = {k: v for k, v in os.environ.items() if k not in (kernels.ENV_JIT, 'NUMBA_DISABLE_JIT')}
    return dict(env, PYTHONPATH=os.pathsep.join(path), **extra)


@pytest.fixture(scope='module')
def built():
    """Return the compiled kernels manifest; fail clearly if the extension is not built."""
    if kernels.jit_forced():
        pytest.skip(f'{kernels.ENV_JIT} or NUMBA_DISABLE_JIT is set: the extension is ignored')
    module, entries = kernels.extension()
    assert module is not None, ('the compiled kernels are not built (or are stale): run '
                                '`gesture-synth build-kernels` (scripts/setup.sh does)')
    return entries


def test_every_module_with_kernels_is_listed():
    found = {'gesture_synth.' + '.'.join(p.relative_to(REPO / 'gesture_synth')
                                         .with_suffix('').parts)
             for p in (REPO / 'gesture_synth').rglob('*.py') if '\n@kernel(' in p.read_text()}
    assert found == set(kernels.KERNEL_MODULES)


def test_no_module_imports_numba_as_it_loads():
    code = ('import sys\n' + ''.join(f'import {m}\n' for m in kernels.KERNEL_MODULES)
            + 'print("numba" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], env=_env(), capture_output=True,
                         text=True, check=True, timeout=120).stdout
    assert out.split() == ['False']


def _record(calls: dict):
    """Wrap every compiled kernel so that its first CALLS argument tuples are kept (copies)."""
    def recorder(k, target):
        def call(*args):
            if len(calls.setdefault(k.qualname, [])) < CALLS:
                calls[k.qualname].append(copy.deepcopy(args))
            return target(*args)
        return call
    saved = {}
    for k in kernels.REGISTRY.values():
        if k.signatures:
            saved[k] = k.resolve()
            k._target = recorder(k, saved[k])
    return saved


def _workloads() -> None:
    """Plan and stream hello.wav with the shipped model; fit and run a small branch HMM."""
    from gesture_synth.audio.iir import butter_sos, sosfilt
    from gesture_synth.audio.speech_level import FrameLevels
    from gesture_synth.audio.io import load_audio
    from gesture_synth.model import _hsmm_kernels
    from gesture_synth.model._branch_kernels import _log_forward, _log_forward_backward
    from gesture_synth.model.clustering import ParallelBranchHMM
    from gesture_synth.model.clustering_online import OnlineLabeller
    from gesture_synth.model.hsmm_incremental import IncrementalDecoder
    from gesture_synth.synthesis.live import stream_utterance
    from test_hsmm import random_model
    from gesture_synth.synthesis.synthesizer import Synthesizer
    synth = Synthesizer.load()
    y, sr = load_audio(HELLO)
    synth.plan(y, sr)
    stream_utterance(synth, y)
    from gesture_synth.audio.pitch import SPLIT_FRAMES, yin
    long = np.resize(y, (SPLIT_FRAMES + 1) * 400 + 400)      # split over two threads
    yin(long, sr=sr)
    yin(long.astype(np.float32), sr=sr)
    h = random_model(np.random.default_rng(3), 3, 3, 4)
    for lag in (0, 2, 6):                           # forced commits, right-censored ends
        decoder = IncrementalDecoder(h, lag, right_censored=True)
        for label in np.random.default_rng(lag).integers(0, 3, size=80):
            decoder.push(int(label))
        decoder.flush()
    # the forced commit's close of the open segments (rare in a stream): on a decoder's state
    decoder = IncrementalDecoder(h, 50)
    for label in (0, 1, 2, 2, 1, 0, 0, 1):
        decoder.push(label)
    _hsmm_kernels.closures(decoder._t, decoder._c, decoder._C, decoder._lz, decoder._G,
                           decoder._R, h.ldr)
    rng = np.random.default_rng(7)
    x = np.concatenate([p + rng.normal(scale=0.5, size=(int(rng.integers(6, 15)), 3))
                        for p in rng.normal(scale=2.0, size=(30, 3))])
    for cov in ('diag', 'full'):
        hmm = ParallelBranchHMM(3, 3, covariance_type=cov, random_state=0, n_iter=3).fit(x)
        labeller = OnlineLabeller(hmm, 8)
        for row in x[:60]:
            labeller.push(row)
        labeller.flush()
    from gesture_synth.motion.bvh import format_frames
    frames = rng.normal(scale=40, size=(30, 6)) * [1, 1, 1e-5, 1e17, 1, 1]
    frames[:, 4], frames[::3, 1] = 95.0, -0.0           # a held channel; -0.0 among values
    format_frames(frames)
    from gesture_synth.outputs.files import format_csv_rows
    format_csv_rows(np.column_stack([np.arange(30) / 30, rng.integers(0, 5, 30), frames]))
    sos = butter_sos(4, [700.0, 1300.0], fs=16000.0, btype='bandpass')
    sosfilt(sos, y[:4000], np.zeros((len(sos), 2)))
    meter = FrameLevels(80.0)               # the reference asked between pushes, a last part
    meter.push(np.abs(y[:801]))
    meter.reference_db()
    meter.finish()
    s = 6                                   # 2 branches of 3 states
    branch = (np.full(s, 1 / s), np.full(s, 0.8), np.full(s, 0.2), np.full((2, 2), 0.5), 3)
    loglik = rng.normal(size=(40, s))
    _log_forward_backward(*branch, loglik)
    _log_forward(*[np.log(p) for p in branch[:4]], branch[4], loglik)


@pytest.fixture(scope='module')
def recorded(built):
    calls = {}
    saved = _record(calls)
    try:
        _workloads()
    finally:
        for k, target in saved.items():
            k._target = target
    return calls


def _bits(value):
    """Return a value's exact content: arrays as (dtype, shape, bytes), tuples element-wise."""
    if isinstance(value, np.ndarray):
        return value.dtype.str, value.shape, value.tobytes()
    if isinstance(value, tuple):
        return tuple(_bits(v) for v in value)
    return repr(value)


for _module in kernels.KERNEL_MODULES:
    importlib.import_module(_module)
COMPILED = [k for k, v in kernels.REGISTRY.items() if v.signatures]


@pytest.mark.slow
@pytest.mark.parametrize('qualname', COMPILED)
def test_compiled_kernel_equals_its_jit_form_on_real_calls(recorded, built, qualname):
    k = kernels.REGISTRY[qualname]
    assert k.route == 'aot', f'{qualname} is not compiled ahead of time (its source changed?)'
    assert recorded.get(qualname), f'no workload calls {qualname}: add one to _workloads'
    for args in recorded[qualname]:
        a, b = copy.deepcopy(args), copy.deepcopy(args)
        got, want = k(*a), k.jit()(*b)
        assert _bits(got) == _bits(want)
        assert [_bits(v) for v in a] == [_bits(v) for v in b], 'an array written differs'


def test_mismatched_arguments_run_the_jit_form_instead_of_crashing(built, rng, caplog):
    from gesture_synth.motion._slew_kernel import slew_kernel
    assert slew_kernel.resolve() is not slew_kernel.jit()
    slew_kernel.fell_back = False                   # the first fallback is logged, once
    with caplog.at_level('INFO', logger='gesture_synth.kernels'):
        slew_kernel(np.zeros((3, 2), np.float32), np.zeros(2), np.zeros(2))
    assert 'frames = a 2-d float32 array' in caplog.text
    frames, step, prev = rng.normal(size=(50, 4)), np.full(4, 0.1), np.zeros(4)
    want = slew_kernel.jit()(frames, step, prev)
    assert np.array_equal(slew_kernel(frames, step, prev), want)
    read_only = prev.copy()
    read_only.flags.writeable = False
    wide = np.zeros((50, 8))
    wide[:, ::2] = frames
    for args in ((frames.astype(np.float32), step, prev),        # pycc crashed on this one
                 (wide[:, ::2], step, prev),                      # not C-contiguous
                 (frames, step, read_only),                       # read-only where mutable
                 (frames.astype(np.int64), step, prev)):
        assert _bits(slew_kernel(*args)) == _bits(slew_kernel.jit()(*args))


def test_a_scalar_of_another_type_runs_the_jit_form(built, rng):
    from gesture_synth.synthesis._rest_kernel import window_levels
    log_env = rng.normal(size=400)
    for rate in (16000, np.float32(16000.0)):                     # int, float32 where f8
        assert _bits(window_levels(log_env, rate, 30.0, 20)) == \
            _bits(window_levels.jit()(log_env, rate, 30.0, 20))


def test_a_read_only_argument_is_taken_where_the_kernel_only_reads_it(built):
    """hann_window's arrays are read-only, and YIN's compiled forms take them as such."""
    entry = built['gesture_synth.audio.pitch._yin_decide']
    assert len(entry['exports']) == 2                              # y float64 and float32
    for export in entry['exports']:
        assert export['args'][9][3] is False and export['args'][10][3] is False


def test_the_kernels_that_release_the_gil_are_built_so(built, monkeypatch):
    """nogil=True is the one option a compiled kernel takes; the manifest says who has it."""
    from gesture_synth.audio import pitch
    nogil = {name for name, entry in built.items() if entry.get('nogil')}
    assert {'gesture_synth.audio.pitch._yin_decide', 'gesture_synth.audio.pitch._energy_terms',
            'gesture_synth.audio.rhythm._envelope_kernel'} <= nogil
    assert all(kernels.REGISTRY[name].options.get('nogil') for name in nogil)
    assert kernels._compiled_call(pitch._yin_decide) is not None
    monkeypatch.setitem(built['gesture_synth.audio.pitch._yin_decide'], 'nogil', False)
    assert kernels._compiled_call(pitch._yin_decide) is None    # built without: JIT
    fast = kernels.Kernel(lambda x: x, ('f8',), (), {'fastmath': True, 'nogil': True})
    with pytest.raises(TypeError, match="options {'fastmath': True}"):
        kernels._export(None, fast, set())


def test_an_edited_kernel_source_is_not_run_compiled(built, monkeypatch):
    from gesture_synth.motion._slew_kernel import slew_kernel
    assert kernels._compiled_call(slew_kernel) is not None
    monkeypatch.setattr(kernels, 'source_hash', lambda k: 'the hash of an edited source')
    assert kernels._compiled_call(slew_kernel) is None


def test_the_source_hash_follows_the_file_and_the_callees_modules(tmp_path, monkeypatch):
    module = tmp_path / 'edited_kernels.py'
    module.write_text('from gesture_synth.kernels import kernel\n\n\n@kernel("f8")\n'
                      'def twice(x):\n    return 2 * x\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    edited = importlib.import_module('edited_kernels')   # a module of this test's own
    before = kernels.source_hash(edited.twice)
    module.write_text(module.read_text().replace('2 * x', '3 * x'))
    kernels._file_hash.cache_clear()
    assert kernels.source_hash(edited.twice) != before
    from gesture_synth.model import clustering_online
    from gesture_synth.model import _branch_kernels
    assert kernels._kernel_modules(clustering_online.__name__, set()) == {
        clustering_online.__name__, _branch_kernels.__name__}


def test_a_manifest_for_another_numpy_is_not_used(built, tmp_path, monkeypatch):
    manifest = json.loads(kernels.MANIFEST.read_text())
    manifest['numpy'] = '0.0'
    stale = tmp_path / 'manifest.json'
    stale.write_text(json.dumps(manifest))
    monkeypatch.setattr(kernels, 'MANIFEST', stale)
    kernels.extension.cache_clear()
    try:
        assert kernels.extension() == (None, {})
    finally:
        monkeypatch.undo()
        kernels.extension.cache_clear()
    assert kernels.extension()[0] is not None


PLAN_3S = '''
import sys
import numpy as np
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.audio.io import load_audio
from gesture_synth.synthesis.live import stream_utterance
synth = Synthesizer.load()
y, sr = load_audio(sys.argv[1])
y = y[:3 * sr]
plan = synth.plan(y, sr)
traj, _ = stream_utterance(synth, y)
np.savez(sys.argv[2], plan=plan.trajectory.positions, live=traj.positions)
print("numba" in sys.modules)
'''


def _plan_3s(tmp_path, name: str, **env) -> tuple:
    out = tmp_path / f'{name}.npz'
    done = subprocess.run([sys.executable, '-c', PLAN_3S, str(HELLO), str(out)],
                          env=_env(**env), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()[-1], np.load(out)


@pytest.mark.slow
def test_a_fresh_plan_and_live_stream_never_import_numba_and_match_the_jit(built, tmp_path):
    numba_used, aot = _plan_3s(tmp_path, 'aot')
    assert numba_used == 'False'
    numba_used, jit = _plan_3s(tmp_path, 'jit', **{kernels.ENV_JIT: '1'})
    assert numba_used == 'True'
    for part in ('plan', 'live'):
        assert np.array_equal(aot[part], jit[part]), part
