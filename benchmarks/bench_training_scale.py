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

"""Training that scales (issue 22): time, memory and model size against corpus length.

One corpus of the synthetic speaker (seed 3) as long as the longest size is made; each size
trains on its first utterances (utterance i of a corpus depends only on the seed and i, so
a prefix is that size's own corpus but for the length of its last utterance). Each
``gesture-synth train`` runs in a fresh process, whose peak RSS is read from ``wait4``
(by :mod:`child_usage`'s launcher, so that the benchmark's own memory is not counted;
with ``--jobs 2`` the workers' memory is not in it). Per size: training time with
``--jobs 1``, peak RSS, model file size, gesture pool size (phrases), the cost of planning
(utterance timing) per hour of speech with that pool, and the ``--jobs 2`` time beside it
(the peer ratio t(jobs=2) / t(jobs=1), and whether the two model files hold the same
arrays).

Usage::

    .venv/bin/python benchmarks/bench_training_scale.py [--quick] [--minutes 1 10 60]
        [--corpus DIR]

``--quick`` (CI smoke run): 1 minute only. Full: 1, 10, 60 and 300 minutes (the 300 takes
hours on two cores). ``--corpus DIR`` keeps the corpus there (made if missing) for reruns.
"""

import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np
import soundfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from child_usage import run_measured  # noqa: E402

#: Corpus lengths of the full run [min].
SIZES = (1, 10, 60, 300)
#: Corpus lengths of ``--quick`` [min].
QUICK_SIZES = (1,)
#: Seed of the synthetic speaker.
SEED = 3
#: Speech planned for the synthesis cost: this many seconds of the corpus's first takes.
SYNTH_SPEECH_S = 60.0
#: Pool sizes of the planning-cost table [phrases, about]: the smallest model's pool tiled.
POOL_SIZES = (300, 1500, 6000, 15000)
#: ... of ``--quick``.
QUICK_POOL_SIZES = (40, 400)
#: Sizes also planned with unit selection searching every candidate (the peer).
WHOLE_SIZES = (400, 1500, 6000)


def corpus(folder: pathlib.Path, minutes: float) -> pathlib.Path:
    """Return a synthetic corpus of at least ``minutes`` in folder (made unless there)."""
    from gesture_synth.corpus.synthetic import load_truth, make_corpus
    if (folder / 'truth.json').exists():
        truth = load_truth(folder)
        if truth.get('seed') == SEED and truth.get('minutes', 0) >= minutes:
            return folder
    make_corpus(folder, minutes=minutes, seed=SEED, progress=False)
    return folder


def prefix(source: pathlib.Path, minutes: float, folder: pathlib.Path) -> tuple:
    """Link the first utterances of ``source`` that last ``minutes`` into folder.

    Returns (folder, seconds of speech linked).
    """
    folder.mkdir(parents=True, exist_ok=True)
    total = 0.0
    for wav in sorted(source.glob('utt_*.wav')):
        if total >= minutes * 60.0:
            break
        stem = wav.name[:-len('.wav')]
        for ext in ('wav', 'bvh', 'seeds.csv'):
            link = folder / f'{stem}.{ext}'
            if not link.exists():
                link.symlink_to(source / f'{stem}.{ext}')
        total += soundfile.info(str(wav)).duration
    return folder, total


def train(folder: pathlib.Path, out: pathlib.Path, jobs: int) -> tuple:
    """Run ``gesture-synth train`` in a fresh process.

    Returns (peak RSS [MB], wall time [s], CPU time of the process [s]); on shared cores the
    CPU time is the steadier measure of the work (it leaves out the workers of ``jobs`` > 1).
    """
    exe = pathlib.Path(sys.executable).with_name('gesture-synth')
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'gesture_synth.cli']
    args = ['train', str(folder), '-o', str(out), '--quiet', '--jobs', str(jobs)]
    rss, elapsed, cpu, code, err = run_measured(cmd + args)     # (child_usage: its own peak)
    if code:
        raise RuntimeError(f'train --jobs {jobs} on {folder.name} failed: {err[-500:]}')
    return rss, elapsed, cpu


def same_arrays(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Return True if two model files hold the same arrays, bit for bit."""
    with np.load(a) as x, np.load(b) as y:
        return sorted(x.files) == sorted(y.files) and all(
            np.array_equal(x[k], y[k]) for k in x.files)


def speech(source: pathlib.Path, seconds: float) -> np.ndarray:
    """Return the first ``seconds`` of the corpus's speech, take after take, at 16 kHz."""
    from gesture_synth.audio.io import load_audio
    from gesture_synth.timing import WORKING_SR
    parts, n = [], int(seconds * WORKING_SR)
    for wav in sorted(source.glob('utt_*.wav')):
        y, _ = load_audio(wav, sr=WORKING_SR)
        parts.append(y)
        if sum(len(p) for p in parts) >= n:
            break
    return np.concatenate(parts)[:n]


def synthesis_cost(model: pathlib.Path, audio: np.ndarray) -> tuple:
    """Return (pool phrases, seconds to plan an hour of speech) with the model file."""
    from gesture_synth.synthesizer import Synthesizer
    from gesture_synth.timing import WORKING_SR
    synth = Synthesizer.load(model)
    synth.plan(audio[:5 * WORKING_SR], WORKING_SR)             # compile and warm up
    start = time.perf_counter()
    synth.plan(audio, WORKING_SR)
    elapsed = time.perf_counter() - start
    return len(synth.model.pool), elapsed / (len(audio) / WORKING_SR) * 3600.0


def tiled(model, k: int, rng: np.random.Generator):
    """Return ``model`` with each pool phrase k times (copies 1e-3 rad apart: distinct)."""
    import copy
    from gesture_synth.model.pool import GesturePool
    pool = model.pool
    phrases = [pool.phrase(i) + rng.normal(0.0, 1e-3, pool.phrase(i).shape)
               for _ in range(k) for i in range(len(pool))]
    level = None if pool.speech_level is None else np.tile(pool.speech_level, k)
    out = copy.copy(model)
    out.pool = GesturePool.from_phrases(pool.channel_names, pool.fps, np.tile(pool.labels, k),
                                        phrases, np.tile(pool.rhythm, (k, 1)), level)
    return out


def plan_cpu_per_hour(model, audio: np.ndarray, *, whole: bool = False) -> float:
    """Return the CPU seconds to plan an hour of speech (``whole``: no candidate pruning)."""
    from gesture_synth.synthesis import unit_selection
    from gesture_synth.synthesizer import Synthesizer
    from gesture_synth.timing import WORKING_SR
    kept = unit_selection.MAX_CANDIDATES
    unit_selection.MAX_CANDIDATES = len(model.pool) if whole else kept
    try:
        synth = Synthesizer(model)
        synth.plan(audio[:5 * WORKING_SR], WORKING_SR)
        start = time.process_time()
        synth.plan(audio, WORKING_SR)
        elapsed = time.process_time() - start
    finally:
        unit_selection.MAX_CANDIDATES = kept
    return elapsed / (len(audio) / WORKING_SR) * 3600.0


def pool_scaling(model_file: pathlib.Path, audio: np.ndarray, sizes) -> list:
    """Return Markdown rows: planning cost per hour of speech against the pool's size.

    The model's pool tiled to about each size stands in for that much more motion (the cost
    of unit selection depends on how many candidates a class has, not on what they hold).
    Beside each size in :data:`WHOLE_SIZES`, the same plan searching every candidate
    (``unit_selection.prune`` off): the peer, and its ratio.
    """
    from gesture_synth.model.gesture_model import GestureModel
    base = GestureModel.load(model_file)
    rows = ['| pool [phrases] | largest class | plan CPU [s per h of speech] | '
            'every candidate [s per h] | ratio pruned / every |', '|' + '---|' * 5]
    for size in sizes:
        k = max(1, int(round(size / len(base.pool))))
        model = tiled(base, k, np.random.default_rng(k))
        cost = plan_cpu_per_hour(model, audio)
        whole = plan_cpu_per_hour(model, audio, whole=True) if size in WHOLE_SIZES else None
        cells = ('—', '—') if whole is None else (f'{whole:.1f}', f'{cost / whole:.2f}')
        rows.append(f'| {len(model.pool)} | {int(np.bincount(model.pool.labels).max())} | '
                    f'{cost:.1f} | {cells[0]} | {cells[1]} |')
        print(rows[-1], file=sys.stderr, flush=True)
    return rows


def run(quick: bool, minutes=None, corpus_dir=None) -> str:
    """Return the Markdown table of training cost against corpus length."""
    sizes = tuple(minutes or (QUICK_SIZES if quick else SIZES))
    rows = ['| speech [min] | takes | train jobs=1 [s] | CPU [s] | CPU s per min of speech | '
            'peak RSS [MB] | model [MB] | pool [phrases] | synthesis [s per h of speech] | '
            'jobs=2 [s] | peer ratio t2/t1 | same model |', '|' + '---|' * 12]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        source = corpus(pathlib.Path(corpus_dir) if corpus_dir else tmp / 'corpus', max(sizes))
        audio = speech(source, SYNTH_SPEECH_S)
        for size in sizes:
            folder, seconds = prefix(source, size, tmp / f'prefix_{size}')
            one, two = tmp / f'one_{size}.npz', tmp / f'two_{size}.npz'
            rss, t1, cpu = train(folder, one, 1)
            _, t2, _ = train(folder, two, 2)
            pool, cost = synthesis_cost(one, audio)
            takes = len(list(folder.glob('*.wav')))
            same = 'yes' if same_arrays(one, two) else 'NO'
            rows.append(f'| {seconds / 60:.1f} | {takes} | {t1:.1f} | {cpu:.1f} | '
                        f'{cpu / (seconds / 60):.2f} | {rss:.0f} | '
                        f'{one.stat().st_size / 1e6:.2f} | {pool} | {cost:.1f} | {t2:.1f} | '
                        f'{t2 / t1:.2f} | {same} |')
            print(rows[-1], file=sys.stderr, flush=True)
        rows += ['', 'Planning cost against the pool (the smallest model\'s pool tiled):', '']
        rows += pool_scaling(tmp / f'one_{sizes[0]}.npz', audio,
                             QUICK_POOL_SIZES if quick else POOL_SIZES)
    rows.append(f'\n{os.cpu_count()} cores; the synthesis plans {SYNTH_SPEECH_S:.0f} s of the '
                'corpus\'s speech (utterance timing) after a warm-up.')
    return '\n'.join(rows)


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='1 minute only (CI smoke run)')
    parser.add_argument('--minutes', type=float, nargs='+', default=None,
                        help=f'corpus lengths [min] (default {" ".join(map(str, SIZES))})')
    parser.add_argument('--corpus', default=None, help='keep the corpus in this folder')
    args = parser.parse_args(argv)
    print(run(args.quick, args.minutes, args.corpus))
    return 0


if __name__ == '__main__':
    sys.exit(main())
