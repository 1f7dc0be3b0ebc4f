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

"""Benchmark: does the learned model carry the following inside speech? Issue 20, part 2.

3-fold contiguous cross-validation on the ZEGGS take, every fold trained with the CLI's
defaults for training seeds 0..TRAINING_SEEDS-1. Scored inside *interior speech* (speech
frames at least :data:`INTERIOR_S` from any pause of
:func:`gesture_synth.evaluation.follow.pause_mask`): Pearson's r between the intensity
envelope and log kinetic energy (:mod:`gesture_synth.evaluation.follow`), per fold (mean
over seeds) and pooled (each fold's interior intensity and log KE z-scored, the three folds
joined, r per seed, mean over seeds).

Each synthesis configuration is scored beside ablations that keep every post-decoding stage
(unit selection, rest in pauses, stroke retiming, unit splitting) and destroy the HSMM's
mapping: random classes on the decoded boundaries; the decoded (class, duration) segments
permuted; decoding from the prosody labels shifted by half the clip; the §6.1 baseline
through the same stages. "levels shuffled" destroys only the level match of unit selection
(the pool's recorded speech levels permuted), its own control; it is not one of the
ablations. ``--live`` streams the system (and the levels-shuffled control) through the live
timing at lag 1 s (``--lag``); the ablations stay utterance-timed.

These ablations are this benchmark's own, for judging the level match; the evaluation's
official ones live in :mod:`gesture_synth.evaluation.crossval`.

``--level-emission`` adds the HSMM's level stream (:mod:`gesture_synth.model.level_stream`):
each fold and seed trained with ``level_emission=True`` (with ``--models``, the kept plain
model of the same fold and seed plus :func:`~gesture_synth.model.training.add_level_stream`,
which gives what training with the setting gives), λ = 0. Its ablations are built on its own
decoding (the shifted labels shift the joint labels); ``--live`` streams it too.

Usage: ``python benchmarks/bench_within_speech.py [--live [--lag S]] [--seeds N] [--models DIR]
[--shares λ ...] [--level-emission] [--no-share]``.
The real take is read at run time (``GESTURE_SYNTH_ZEGGS``); ``--models`` keeps the trained
models in DIR (``f{fold}_s{seed}.npz``, fold from 0; ``f{fold}_s{seed}_level.npz`` with the
level stream) and reuses them on the next run, so
that ``--live`` scores the same models; nothing else is written but temporary files.
"""

import argparse
import pathlib
import tempfile

import numpy as np

from gesture_synth.evaluation import crossval as cv
from gesture_synth.evaluation import follow
from gesture_synth.evaluation.paper import load_held_out
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.model.training import add_level_stream, default_settings, train
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.synthesis.live import stream_utterance
from gesture_synth.synthesis.synthesizer import Decoded, Synthesizer
from gesture_synth.timing import WORKING_SR
from zeggs_take import K, TAKE

REPO = pathlib.Path(__file__).resolve().parents[1]
TRAINING_SEEDS = 5
#: Interior speech: at least this far from any pause [s].
INTERIOR_S = 0.5
#: name -> Synthesizer keyword arguments.
CONFIGURATIONS = {'level share fitted': {'level_share': None},
                  'level share 0 (the default)': {}}
#: Name of the configuration with the HSMM's level stream.
LEVEL_STREAM = 'level stream (level_emission=True), λ = 0'
#: Names of the configurations with energy sub-classes, without and with the level stream.
ENERGY = 'energy classes (energy_classes=True), λ = 0'
ENERGY_LEVEL = 'energy classes and level stream, λ = 0'
#: Training variant -> (model file suffix, training keywords).
VARIANTS = {'plain': ('', {}), 'level': ('_level', {'level_emission': True}),
            'energy': ('_energy', {'energy_classes': True}),
            'energy_level': ('_energy_level', {'energy_classes': True,
                                               'level_emission': True})}
ABLATIONS = ('random classes', 'permuted segments', 'shifted labels', 'baseline + stages')


def interior(audio: np.ndarray, n: int, fps: float) -> np.ndarray:
    """Return the interior-speech frames of the module docstring [shape=(n,), bool]."""
    pause = follow.pause_mask(follow.intensity_db(audio, WORKING_SR, n, fps=fps), fps=fps)
    idx = np.flatnonzero(pause)
    if not idx.size:
        return ~pause
    k = np.arange(n)
    pos = np.searchsorted(idx, k)
    near = np.minimum(np.abs(k - idx[np.clip(pos - 1, 0, len(idx) - 1)]),
                      np.abs(idx[np.clip(pos, 0, len(idx) - 1)] - k))
    return ~pause & (near >= INTERIOR_S * fps)


def series(audio: np.ndarray, motion: np.ndarray, fps: float) -> dict:
    """Return interior intensity and log KE, and the whole KE, of one motion."""
    n = min(len(motion), int(len(audio) / WORKING_SR * fps))
    motion = np.asarray(motion)[:n].reshape(n, -1)
    env = follow.intensity_envelope(audio, WORKING_SR, n, fps=fps)
    ke = follow.kinetic_energy(motion, fps=fps)
    inside = interior(audio, n, fps)
    return {'env': env[inside], 'log_ke': np.log(ke + follow.LOG_KE_FLOOR)[inside],
            'ke': ke}


def redecoded(synth: Synthesizer, dec: Decoded, segments: list) -> Decoded:
    """Return ``dec`` with other gesture segments (and their requests)."""
    return Decoded(segments, dec.prosody_labels, dec.log_likelihood, dec.frames,
                   synth.phrase_requests(segments, dec.envelope, dec.audio_s), dec.envelope,
                   dec.audio_s)


def ablated(synth: Synthesizer, dec: Decoded, rng: np.random.Generator) -> dict:
    """Return the ablations' motions: the same stages, the HSMM's mapping destroyed."""
    segs = dec.segments
    rand = [(int(rng.choice(synth.model.hsmm.n_states)), a, n) for _, a, n in segs]
    order, t, perm = rng.permutation(len(segs)), 0, []
    for j in order:
        perm.append((segs[j][0], t, segs[j][2]))
        t += segs[j][2]
    model = synth.model          # what the decoder observes, shifted by half the clip
    seen = model.observations_of(dec.prosody_labels, dec.envelope)
    shifted = model.decoding_hsmm.decode(np.roll(seen, len(seen) // 2))[0]
    base, _ = baseline_trajectory(synth.model.pool, dec.audio_s, fps=synth.fps, rng=rng,
                                  builder=synth.new_builder())
    out = {name: synth.realise(redecoded(synth, dec, s))[0].positions for name, s in
           zip(ABLATIONS[:3], (rand, perm, shifted))}
    out[ABLATIONS[3]] = synth.follow_speech(base, dec.frames, dec.envelope).positions
    return out


def motions(synth: Synthesizer, audio: np.ndarray, rng: np.random.Generator,
            live: bool) -> dict:
    """Return the system's motion, the ablations' and the levels-shuffled control's."""
    dec = synth.decode(audio, WORKING_SR)

    def system():
        return (stream_utterance(synth, audio)[0].positions if live
                else synth.realise(dec)[0].positions)
    out = {'system': system()}
    out.update(ablated(synth, dec, rng))
    pool = synth.model.pool
    kept = pool.speech_level
    pool.speech_level = rng.permutation(kept)
    out['levels shuffled'] = system() if synth.level_share > 0 else out['system']
    pool.speech_level = kept
    return out


def pooled_r(per_fold: list) -> float:
    """Return r of the folds' z-scored interior intensity and log KE, joined."""
    def z(x):
        return (x - x.mean()) / x.std()
    return follow.pearson(np.concatenate([z(s['env']) for s in per_fold]),
                          np.concatenate([z(s['log_ke']) for s in per_fold]))


def fold_model(recs: list, seed: int, path: pathlib.Path = None, *,
               level_emission: bool = False, energy_classes: bool = False) -> GestureModel:
    """Train one fold's model with the CLI's defaults, or load it from ``path``.

    With ``level_emission``, a kept model of the same fold and seed trained without it gets
    its level stream from :func:`~gesture_synth.model.training.add_level_stream` (what
    training with the setting gives, without training the clusterers again).
    """
    if path is not None and path.exists():
        return GestureModel.load(path)
    plain = path.with_name(path.name.replace('_level', '')) if path is not None else None
    if level_emission and not energy_classes and plain is not None and plain.exists():
        model = add_level_stream(GestureModel.load(plain), recs)
    else:
        model, _ = train(recs, default_settings(recs, seed=seed,
                                                level_emission=level_emission,
                                                energy_classes=energy_classes),
                         progress=False)
    if path is not None:
        model.save(path)
    return model


def run(n_seeds: int = TRAINING_SEEDS, live: bool = False, models: pathlib.Path = None,
        level_emission: bool = False, shares=(), share: bool = True, lag_s: float = 1.0,
        quick: bool = False, energy_classes: bool = False) -> str:
    """Train every fold and seed once, score every configuration; return the tables.

    ``quick`` (``run_all.py --quick``, CI's smoke run) trains nothing: 15 fold models are
    an on-demand run, not a smoke test.
    """
    if quick:
        return ('bench_within_speech: no quick run (it trains 3 folds x 5 seeds on the ZEGGS '
                'take); run `python benchmarks/bench_within_speech.py`.')
    src = cv._load_source(TAKE)
    folds = cv.plan_folds([src.duration_s], K)
    configs = {k: (v, 'plain') for k, v in CONFIGURATIONS.items()
               if share or not v}
    configs.update({f'level share {v:g} for every model': ({'level_share': v}, 'plain')
                    for v in shares})
    if level_emission:
        configs[LEVEL_STREAM] = ({}, 'level')
    if energy_classes:
        configs[ENERGY] = ({}, 'energy')
        if level_emission:
            configs[ENERGY_LEVEL] = ({}, 'energy_level')
    scores = {c: {} for c in configs}       # config -> method -> (fold, seed) -> series
    with tempfile.TemporaryDirectory(prefix='bench_within_') as tmp:
        tmp = pathlib.Path(tmp)
        for i, (held, rest) in enumerate(folds):
            recs = [cv._write_piece(src, p, tmp / f'f{i}_train{j}') for j, p in enumerate(rest)]
            held_rec = cv._write_piece(src, held[0], tmp / f'f{i}_test')
            for s in range(n_seeds):
                for name, (kwargs, variant) in configs.items():
                    suffix, training = VARIANTS[variant]
                    tag = f'f{i}_s{s}' + suffix
                    model = fold_model(recs, s, models / f'{tag}.npz' if models else None,
                                       **training)
                    synth = Synthesizer(model, lag_s=lag_s, **kwargs)
                    take = load_held_out(held_rec, synth)
                    got = motions(synth, take.audio, np.random.default_rng([7, i, s]), live)
                    got['real'] = take.real
                    for method, pos in got.items():
                        scores[name].setdefault(method, {})[(i, s)] = series(
                            take.audio, pos, take.fps)
                    print(f'fold {i + 1} seed {s} {name}: done', flush=True)
    return '\n\n'.join(table(name, scores[name], n_seeds) for name in configs)


def table(name: str, rows: dict, n_seeds: int) -> str:
    """Return one configuration's Markdown table and the margins over the best ablation."""
    lines = [f'### {name}', '', '| method | r fold 1 | r fold 2 | r fold 3 | r pooled | '
             'mean KE ÷ real (all folds) | mean KE per fold [rad²/s²] |', '|---' * 7 + '|']
    real_ke = np.concatenate([rows['real'][(i, 0)]['ke'] for i in range(K)]).mean()
    summary, per_seed = {}, {}
    for method, d in rows.items():
        fold_r = [np.mean([follow.pearson(d[(i, s)]['env'], d[(i, s)]['log_ke'])
                           for s in range(n_seeds)]) for i in range(K)]
        pooled = [pooled_r([d[(i, s)] for i in range(K)]) for s in range(n_seeds)]
        ke = [np.concatenate([d[(i, s)]['ke'] for i in range(K)]).mean() / real_ke
              for s in range(n_seeds)]
        ke_fold = [np.mean([d[(i, s)]['ke'].mean() for s in range(n_seeds)]) for i in range(K)]
        summary[method] = fold_r + [float(np.mean(pooled))]
        per_seed[method] = pooled
        sd = f' ± {np.std(pooled, ddof=1):.3f}' if n_seeds > 1 else ''
        lines.append(f'| {method} | ' + ' | '.join(f'{v:.3f}' for v in fold_r)
                     + f' | {np.mean(pooled):.3f}{sd} | {np.mean(ke):.2f} | '
                     + ' / '.join(f'{v:.1f}' for v in ke_fold) + ' |')
    best = np.max([summary[a] for a in ABLATIONS], axis=0)
    margin = np.array(summary['system']) - best
    same = np.array(per_seed['system']) - np.max([per_seed[a] for a in ABLATIONS], axis=0)
    lines += ['', 'system − best ablation: folds ' + ' / '.join(f'{v:.3f}' for v in margin[:3])
              + f', pooled {margin[3]:.3f}; within each training (pooled, the best ablation '
              f'of the same seed), mean over seeds {same.mean():.3f}']
    return '\n'.join(lines)


def main() -> None:
    """Parse the command line and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--live', action='store_true', help='stream the system (lag --lag)')
    parser.add_argument('--lag', type=float, default=1.0, help='live lag budget [s]')
    parser.add_argument('--seeds', type=int, default=TRAINING_SEEDS, help='training seeds')
    parser.add_argument('--models', type=pathlib.Path, help='keep and reuse the models here')
    parser.add_argument('--shares', type=float, nargs='*', default=(),
                        help='add configurations with these fixed level shares λ')
    parser.add_argument('--level-emission', action='store_true',
                        help="add the HSMM's level stream (module docstring)")
    parser.add_argument('--energy-classes', action='store_true',
                        help='add energy sub-classes (gesture_synth.model.energy_classes)')
    parser.add_argument('--no-share', action='store_true',
                        help='leave out the fitted level share configuration')
    args = parser.parse_args()
    if args.models:
        args.models.mkdir(parents=True, exist_ok=True)
    print(run(args.seeds, args.live, args.models, args.level_emission, args.shares,
              not args.no_share, args.lag, energy_classes=args.energy_classes))


if __name__ == '__main__':
    main()
