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

"""Benchmark: the first call in a fresh process (issue 22, cold start), each beside a peer.

Rows (median of several fresh processes; wall and CPU = user + system seconds of the child,
from ``getrusage``, which a loaded host inflates less than the wall time):

- ``gesture-synth -h`` (target <= 0.3 s) beside ``python -c pass``: the interpreter's own
  start (site and the venv's path hooks), the floor of any Python command line;
- ``gesture-synth synthesize`` of a 3 s clip (the first 3 s of ``examples/hello.wav``, the
  shipped model; target <= 1.0 s) with the kernels *compiled ahead of time*
  (``gesture-synth build-kernels``: numba is never imported; the default where the
  extension is built, see the line above the table) beside a process that imports numpy;
  then with the kernels *JIT* (``GESTURE_SYNTH_JIT=1``, as without the extension): *cold*
  with an empty numba cache (``NUMBA_CACHE_DIR`` a new folder: the first run after an
  install, every ``cache=True`` kernel compiled) and *warm* (that cache filled), beside a
  process that imports numpy and numba and sets up numba's CPU target
  (``cpu_target.target_context.refresh()``, which the first kernel call does, importing
  scipy.linalg for BLAS): what any tool built on numba kernels pays before its first
  kernel runs; and *interpreted* (``NUMBA_DISABLE_JIT=1``: every kernel runs as plain
  Python, numba is imported but its CPU target never set up) beside a process that
  imports numpy and numba;
- ``UtterancePlanner.load()`` + the first ``plan`` of that clip (target <= 0.5 s; timed
  inside the process, so the interpreter start is excluded and the imports that load and
  plan make are included), in a fresh process with the kernels compiled ahead of time and
  with them JIT (warm cache), and in one where numba is imported and its CPU target set up
  (JIT, as in a process that has run a kernel: what numba itself costs, ~0.9 s CPU here,
  is then outside the row), beside ``espeak-ng`` writing a sentence of about 3 s to a WAV
  (a fresh process): the say command runs the TTS before every plan, so planning should
  cost no more than making the speech.

The ratio is row / peer. The load average is printed: this is a shared 2-core machine.
``--against DIR`` times another checkout (the code before a change) in the same run, each
of its processes right after the matching one of this checkout, so that a load that comes
and goes falls on both alike; its medians get a column of their own.

Usage: ``python benchmarks/bench_cold_start.py [--quick] [--against DIR]`` (quick, the CI
smoke run: 2 processes a row, 1 cold; full: 7 a row, 3 cold).
"""

import argparse
import importlib.util
import json
import os
import pathlib
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
CLIP_S = 3.0
#: A sentence that espeak-ng 1.51 says in 3.4 s, for the TTS peer.
PEER_TEXT = 'Hello. I am a robot, and I move my arms as I speak.'
NUMPY_IMPORTED = 'import numpy'
NUMBA_IMPORTED = 'import numpy, numba'
#: The environment of the rows with JIT kernels (the compiled extension ignored).
JIT = {'GESTURE_SYNTH_JIT': '1'}
#: Prints whether the checkout's compiled kernels are built and usable.
BUILT = ('from gesture_synth import kernels\n'
         'print(kernels.extension()[0] is not None)')
NUMBA_READY = ('import numpy, numba\n'
               'from numba.core.registry import cpu_target\n'
               'cpu_target.target_context.refresh()')
PLAN = '''
import json, sys, time
import soundfile
from gesture_synth.audio.tts import Speech
if sys.argv[2] == "numba-ready":     # a process that has run numba kernels before
    import numba  # noqa: F401
    from numba.core.registry import cpu_target
    cpu_target.target_context.refresh()
t0 = time.perf_counter()
from gesture_synth.synthesis.utterances import UtterancePlanner
y, sr = soundfile.read(sys.argv[1], dtype="float32")
t1, c1 = time.perf_counter(), time.process_time()
planner = UtterancePlanner.load()
t2 = time.perf_counter()
planner.plan(Speech(y, sr))
t3, c3 = time.perf_counter(), time.process_time()
print(json.dumps({"import": t1 - t0, "load": t2 - t1, "plan": t3 - t2, "cpu": c3 - c1}))
'''


def _env(cache: pathlib.Path, repo: pathlib.Path, extra: dict = None) -> dict:
    """Environment of a child: the checkout ``repo`` first on the path, its own numba cache."""
    path = [str(repo)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(path), NUMBA_CACHE_DIR=str(cache),
                **(extra or {}))


def _children_cpu_s() -> float:
    """Return the user + system CPU seconds of this process's reaped children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(args: list, cache: pathlib.Path, repo: pathlib.Path = REPO,
          extra_env: dict = None) -> tuple:
    """Run one fresh process of the checkout ``repo``; return (wall s, CPU s, standard output).

    It runs in ``repo`` (``python -m`` and ``-c`` import from the working folder first).
    Children run one at a time, so the increase of RUSAGE_CHILDREN is this child's CPU.
    """
    cpu0, t0 = _children_cpu_s(), time.perf_counter()
    proc = subprocess.run(args, env=_env(cache, repo, extra_env), cwd=repo, capture_output=True,
                          text=True, timeout=600)
    wall, cpu = time.perf_counter() - t0, _children_cpu_s() - cpu0
    if proc.returncode != 0:
        raise RuntimeError(f'{" ".join(map(str, args))} failed: {proc.stderr.strip()[-500:]}')
    return wall, cpu, proc.stdout


def interleaved(n: int, trees: list, sample) -> list:
    """Return, per checkout in ``trees``, n samples ``sample(i, tree)`` taken in turns."""
    runs = [[] for _ in trees]
    for i in range(n):
        for k, tree in enumerate(trees):
            runs[k].append(sample(i, tree))
    return runs


def _median(samples: list, k: int) -> float:
    return statistics.median(s[k] for s in samples)


def _clip(folder: pathlib.Path) -> pathlib.Path:
    """Write the first CLIP_S seconds of examples/hello.wav."""
    import soundfile
    y, sr = soundfile.read(REPO / 'examples' / 'hello.wav', dtype='int16')
    out = folder / 'clip3s.wav'
    soundfile.write(out, y[:int(CLIP_S * sr)], sr, subtype='PCM_16')
    return out


def _plan_sample(clip: pathlib.Path, mode: str, cache: pathlib.Path, tree: pathlib.Path,
                 extra_env: dict = None):
    """Return (load + plan wall s, CPU s, the child's timings) of one planner process."""
    _, _, out = timed([sys.executable, '-c', PLAN, str(clip), mode], cache, tree, extra_env)
    t = json.loads(out.splitlines()[-1])
    return t['load'] + t['plan'], t['cpu'], t


def measure(n: int, n_cold: int, folder: pathlib.Path, trees: list) -> list:
    """Return the table's rows: (name, target s, samples per tree, peer name, peer samples)."""
    py = sys.executable
    clip = _clip(folder)
    warm = {tree: folder / f'numba-warm-{k}' for k, tree in enumerate(trees)}
    cli = [py, '-m', 'gesture_synth.cli']
    synth = cli + ['synthesize', str(clip), '-o', str(folder / 'out.bvh')]
    for tree in trees:
        timed(synth, warm[tree], tree, JIT)             # fills the warm cache
        timed(synth, warm[tree], tree)                  # and loads the compiled kernels
    rows = []
    peer = [timed([py, '-c', 'pass'], warm[REPO]) for _ in range(n)]
    rows.append(('gesture-synth -h', 0.3,
                 interleaved(n, trees, lambda i, t: timed(cli + ['-h'], warm[t], t)),
                 'python -c pass', peer))
    peer = [timed([py, '-c', NUMPY_IMPORTED], warm[REPO]) for _ in range(n)]
    rows.append((f'synthesize {CLIP_S:g} s clip, kernels compiled ahead of time', 1.0,
                 interleaved(n, trees, lambda i, t: timed(synth, warm[t], t)),
                 'numpy imported', peer))
    peer = [timed([py, '-c', NUMBA_READY], warm[REPO]) for _ in range(n)]
    cold = interleaved(n_cold, trees, lambda i, t: timed(
        synth, folder / f'numba-cold-{trees.index(t)}-{i}', t, JIT))
    rows.append((f'synthesize {CLIP_S:g} s clip, JIT, cold (empty numba cache)', 1.0, cold,
                 'numpy + numba + CPU target', peer))
    rows.append((f'synthesize {CLIP_S:g} s clip, JIT, warm', 1.0,
                 interleaved(n, trees, lambda i, t: timed(synth, warm[t], t, JIT)),
                 'numpy + numba + CPU target', peer))
    peer = [timed([py, '-c', NUMBA_IMPORTED], warm[REPO]) for _ in range(n)]
    rows.append((f'synthesize {CLIP_S:g} s clip, kernels interpreted (NUMBA_DISABLE_JIT=1)',
                 1.0, interleaved(n, trees, lambda i, t: timed(
                     synth, warm[t], t, {'NUMBA_DISABLE_JIT': '1'})),
                 'numpy + numba imported', peer))
    espeak = shutil.which('espeak-ng')
    peer = ([timed([espeak, '-w', str(folder / 'peer.wav'), PEER_TEXT], warm[REPO])
             for _ in range(n)] if espeak else None)
    for mode, env, name in (
            ('fresh', None, 'fresh process, kernels compiled ahead of time'),
            ('fresh', JIT, 'fresh process, JIT, warm cache'),
            ('numba-ready', JIT, 'numba imported, its CPU target set up, JIT, warm cache')):
        plans = interleaved(n, trees, lambda i, t: _plan_sample(clip, mode, warm[t], t, env))
        rows.append((f'UtterancePlanner.load() + first plan ({name})', 0.5, plans,
                     'espeak-ng, 3.4 s sentence to WAV', peer))
    return rows


def _built(tree: pathlib.Path, cache: pathlib.Path) -> str:
    """Say whether the checkout ``tree`` has its kernels compiled ahead of time, usable."""
    try:
        built = timed([sys.executable, '-c', BUILT], cache, tree)[2].split()[-1] == 'True'
    except RuntimeError:                # a checkout before gesture_synth.kernels
        built = False
    return f'{"built" if built else "NOT built (JIT)"} in {tree}'


def _bytecode(tree: pathlib.Path) -> str:
    """Say how many of the package's modules in ``tree`` have current cached bytecode.

    A module without it is compiled from source by every process that imports it where
    ``PYTHONDONTWRITEBYTECODE`` is set (these machines): scripts/setup.sh writes it.
    """
    sources = sorted((tree / 'gesture_synth').rglob('*.py'))
    current = sum(1 for src in sources
                  if (pyc := pathlib.Path(importlib.util.cache_from_source(str(src)))).exists()
                  and pyc.stat().st_mtime >= src.stat().st_mtime)
    return f'{current} of {len(sources)} modules in {tree}'


def _cell(samples: list) -> str:
    """Return 'wall / CPU' medians of samples."""
    return f'{_median(samples, 0):.2f} / {_median(samples, 1):.2f}'


def _row(name, target, runs, peer_name, peer) -> str:
    samples = runs[0]
    wall, cpu = _median(samples, 0), _median(samples, 1)
    if peer:
        p_wall, p_cpu = _median(peer, 0), _median(peer, 1)
        peer_cell = f'{peer_name}: {p_wall:.2f} / {p_cpu:.2f}'
        ratio = f'{wall / p_wall:.1f}'
    else:
        peer_cell, ratio = f'{peer_name}: not installed', '—'
    before = ''.join(f' {_cell(other)} |' for other in runs[1:])
    return (f'| {name} | {wall:.2f} | {cpu:.2f} |{before} {target:g} | {len(samples)} | '
            f'{peer_cell} | {ratio} |')


def _inside(name: str, plan: list, tree: str) -> str:
    """Return the line of a planner row's timings inside the process."""
    return (f'{name}{tree}, inside the process (median wall s): import of the module '
            f'{statistics.median(s[2]["import"] for s in plan):.2f}, load '
            f'{statistics.median(s[2]["load"] for s in plan):.2f}, first plan '
            f'{statistics.median(s[2]["plan"] for s in plan):.2f}.')


def run(quick: bool, against=None) -> str:
    """Return the Markdown table of fresh-process times (and of ``against``'s, interleaved)."""
    trees = [REPO] + ([pathlib.Path(against).resolve()] if against else [])
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        built = ', '.join(_built(t, pathlib.Path(tmp)) for t in trees)
        rows = measure(2 if quick else 7, 1 if quick else 3, pathlib.Path(tmp), trees)
    load1 = os.getloadavg()[0]
    before = f' {trees[1]}: wall / CPU s |' if against else ''
    lines = [f'Load average {load0:.1f} before, {load1:.1f} after, on {os.cpu_count()} cores. '
             'Medians of fresh processes; wall / CPU seconds. Kernels compiled ahead of time '
             f'(gesture-synth build-kernels): {built}. Bytecode cached (scripts/setup.sh; '
             f'PYTHONDONTWRITEBYTECODE={os.environ.get("PYTHONDONTWRITEBYTECODE", "")!r}): '
             + ', '.join(_bytecode(t) for t in trees) + '.', '',
             f'| call | wall s | CPU s |{before} target s | runs | peer: wall / CPU s | '
             'ratio (wall) |',
             '| --- | --- | --- |' + ' --- |' * len(trees[1:]) + ' --- | --- | --- | --- |']
    lines += [_row(*r) for r in rows]
    lines.append('')
    for name, _, runs, _, _ in rows[-3:]:
        for plan, tree in zip(runs, trees):
            lines.append(_inside(name, plan, '' if tree == REPO else f' ({tree})'))
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='2 processes a row, 1 cold (CI smoke run)')
    parser.add_argument('--against', metavar='DIR',
                        help='another checkout to time in the same run, interleaved')
    args = parser.parse_args(argv)
    print(run(args.quick, args.against))
    return 0


if __name__ == '__main__':
    sys.exit(main())
