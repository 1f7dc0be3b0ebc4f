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

"""Benchmark: does the motion follow the speech? 3-fold cross-validation on the ZEGGS take.

Configurations, each trained per fold on the other two blocks
(``gesture_synth.evaluation.crossval``)
and scored on the held-out speech (mean ± sd over folds):

- paper-faithful: ``TrainingSettings(emission_weight=1.0)`` and
  ``Synthesizer(**PAPER_SYNTHESIS)`` (no rest, no stroke retiming, one unit per phrase):
  eq. 17 and §5 as written;
- new defaults: the training and synthesis defaults of this version;
- new defaults, live: the same models, the speech streamed in 25 ms chunks through the live
  timing at the default lag (1 s), mismatched-audio controls streamed too;
- shipped model: ``gesture_synth/data/default_model.npz`` as it is (trained on the synthetic
  speaker, not retrained), synthesizing each held-out block;
- baseline (§6.1) and real motion: the controls of the new-defaults run.

Each trained configuration is also judged against the ablations of
``gesture_synth.evaluation.ablations`` (every post-decoding rule of that configuration
kept, the learned mapping destroyed; utterance timing, seeded by the fold): the first line
of its block says whether its interior-speech r beats every ablation's in every fold, and
its table puts the whole-clip scores beside the within-speech ones (per fold and pooled),
with the real motion and the mismatched audio as controls.

Every trained configuration is trained :data:`TRAINING_SEEDS` times per fold (training seeds
0, 1, …): on a minute of motion the seed alone moves a fold's scores as much as a model
change does, so every cell is mean ± sd over the folds of each fold's mean over its seeds,
and per-fold tables of the new defaults and of their live timing (mean ± sd over the
seeds) follow, with the issue's targets.
A keyword that this version's Synthesizer does not take yet is skipped with a printed note.
``--quick`` (CI smoke run) synthesizes with the shipped model only: no training.
The real take is read at run time (``GESTURE_SYNTH_ZEGGS``, default ``../shared/data/zeggs``);
only temporary files are written.

Usage: ``python benchmarks/bench_quality.py [--quick]``.
"""

import argparse
import pathlib
import time

import numpy as np

from gesture_synth.evaluation.crossval import cross_validate, synthesizer_options
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.synthesis.synthesizer import PAPER_SYNTHESIS
from zeggs_take import K, TAKE, ZEGGS

REPO = pathlib.Path(__file__).resolve().parents[1]
#: Models trained per fold and configuration (training seeds 0..TRAINING_SEEDS-1).
TRAINING_SEEDS = 5
#: Per-fold scores of the new defaults: (score, heading, format, target in words, met?).
#: ``met(value, real still fraction)`` checks one fold training against the issue's target.
PER_FOLD = (('intensity_logke_r', 'r', '.2f', '≥ 0.25', lambda v, _: v >= 0.25),
            ('r_minus_mismatched', 'r − best mismatched', '.2f', '≥ 0.1',
             lambda v, _: v >= 0.1),
            ('pause_ke_ratio', 'KE pauses ÷ speech', '.2f', '≤ 0.35', lambda v, _: v <= 0.35),
            ('ke_ratio', 'mean KE ÷ real', '.2f', '0.6–1.6', lambda v, _: 0.6 <= v <= 1.6),
            ('still_fraction', 'still', '.2f', '≤ max(0.15, 2 × real)',
             lambda v, real: v <= max(0.15, 2 * real)),
            ('median_phrase_ratio', 'median phrase ÷ training', '.2f', '0.6–1.6',
             lambda v, _: 0.6 <= v <= 1.6))

#: name -> (training overrides, Synthesizer keyword arguments, use the shipped model, timing)
CONFIGURATIONS = {
    'paper-faithful': ({'emission_weight': 1.0}, PAPER_SYNTHESIS, False, 'utterance'),
    'new defaults': ({}, {}, False, 'utterance'),
    'new defaults, live (lag 1 s)': ({}, {}, False, 'live'),
    'shipped model': ({}, {}, True, 'utterance'),
}
#: Configurations that get a per-fold table with the targets (--quick: the shipped model).
PER_FOLD_CONFIGURATIONS = ('new defaults', 'new defaults, live (lag 1 s)')
#: (score, column heading, format)
COLUMNS = (('intensity_logke_r', 'intensity–log KE r', '.2f'),
           ('pause_ke_ratio', 'KE pauses ÷ speech', '.2f'),
           ('mean_ke', 'mean KE [rad²/s²]', '.3g'),
           ('still_fraction', 'still', '.2f'),
           ('still_fraction_speaking', 'still while speaking', '.2f'),
           ('mean_joint_speed_deg_s', 'speed [°/s]', '.3g'),
           ('joint_range_4s_deg', 'range in 4 s [°]', '.3g'),
           ('median_phrase_ratio', 'median phrase ÷ training', '.2f'),
           ('unit_log_warp', 'unit warp, mean abs log', '.2f'),
           ('duration_kl', 'duration KL', '.3f'),
           ('kinetic_energy_rmse', 'KE RMSE', '.2f'),
           ('beat_align_estimated', 'beat align', '.2f'))
#: Scores that also get a ratio column against the real motion.
RATIO_SCORES = ('intensity_logke_r', 'mean_ke')


def accepted(synth_kwargs: dict, name: str, notes: list) -> dict:
    """Drop the keywords this Synthesizer does not take yet, noting each one."""
    known = synthesizer_options()
    if known is None:
        return dict(synth_kwargs)
    for key in sorted(set(synth_kwargs) - set(known)):
        notes.append(f'{name}: skipped Synthesizer keyword `{key}` (this version does not '
                     'take it yet).')
    return {k: v for k, v in synth_kwargs.items() if known is None or k in known}


def cell(result, method: str, score: str, fmt: str) -> str:
    """Return 'mean ± sd' of one score over folds ('—' when undefined)."""
    m, s = result.mean_sd(method, score)
    return '—' if not np.isfinite(m) else f'{m:{fmt}} ± {s:{fmt}}'


def run(quick: bool) -> str:
    """Cross-validate every configuration on the ZEGGS take; return the Markdown table."""
    if not (TAKE.wav.exists() and TAKE.bvh.exists()):
        return f'The ZEGGS take is not at {ZEGGS} (set GESTURE_SYNTH_ZEGGS): nothing measured.'
    notes, rows, timings, per_fold, ablations, beaten = [], [], {}, [], [], {}
    configs = {'shipped model': CONFIGURATIONS['shipped model']} if quick else CONFIGURATIONS
    controls = None
    for name, (overrides, synth_kwargs, shipped, timing) in configs.items():
        start = time.perf_counter()
        result = cross_validate([TAKE], K, training_overrides=overrides,
                                synth_kwargs=accepted(synth_kwargs, name, notes),
                                model=GestureModel.load(None) if shipped else None,
                                n_shifts=1 if quick else 3, progress=False,
                                training_seeds=1 if quick or shipped else TRAINING_SEEDS,
                                timing=timing)
        timings[name] = time.perf_counter() - start
        rows.append((name, result, 'synthesis'))
        if name in PER_FOLD_CONFIGURATIONS or quick:
            per_fold += [''] + per_fold_table(result, name)
        beaten[name] = 'yes' if np.all(result.beats_ablations()) else 'no'
        ablations += ['', f'Ablations, {name}: {result.ablation_verdict()}', '']
        ablations += result.ablation_table()
        if controls is None or name == 'new defaults':
            controls = (name, result)
    rows += [('baseline', controls[1], 'baseline'), ('real motion', controls[1], 'real')]
    real = {s: controls[1].mean_sd('real', s)[0] for s in RATIO_SCORES}
    labels = {key: label for key, label, _ in COLUMNS}
    head = (['configuration'] + list(labels.values())
            + ['r reversed audio', 'r other-fold audio']
            + [f'{labels[s]} ÷ real' for s in RATIO_SCORES] + ['follows the speech'])
    out = ['beats every ablation within speech (interior r), in every fold: '
           + '; '.join(f'{n}: {v}' for n, v in beaten.items()), '',
           '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for name, result, method in rows:
        cells = [cell(result, method, key, fmt) for key, _, fmt in COLUMNS]
        if method == 'synthesis':
            cells += [cell(result, 'reversed', 'intensity_logke_r', '.2f'),
                      cell(result, 'other_fold', 'intensity_logke_r', '.2f')]
            n = int(np.sum(result.beats_mismatched()))
            verdict = (f'{"yes" if result.follows() else "no"} ({n}/{len(result.folds)} '
                       f'{"folds" if result.n_seeds == 1 else "fold trainings"})')
        else:
            cells += ['', '']
            verdict = ''
        cells += [f'{result.mean_sd(method, s)[0] / real[s]:.2f}' if real[s] else '—'
                  for s in RATIO_SCORES]
        out.append(f'| {name} | ' + ' | '.join(cells + [verdict]) + ' |')
    out += per_fold
    out += ablations
    out.append('')
    out.append(f'ZEGGS take {TAKE.wav.name}, {K}-fold contiguous cross-validation, '
               f'{controls[1].n_seeds} training seed(s) per fold; baseline '
               f'and real motion from the {controls[0]} run. Seconds per configuration: '
               + ', '.join(f'{n} {t:.0f}' for n, t in timings.items()) + '.')
    if quick:
        out.append('--quick: the shipped model only (no training).')
    out += [f'Note: {n}' for n in notes]
    for name, result, method in rows:
        if method == 'synthesis':
            out += [f'Note ({name}): {n}' for n in result.notes]
    return '\n'.join(out)


def per_fold_values(result, score: str) -> np.ndarray:
    """Return one per-fold score of the synthesis by fold and seed [shape=(k, seeds)]."""
    if score == 'ke_ratio':
        return result.fold_values('synthesis', 'mean_ke') / result.fold_values('real', 'mean_ke')
    if score == 'r_minus_mismatched':
        return result.fold_values('synthesis', 'intensity_logke_r') - np.fmax(
            result.fold_values('reversed', 'intensity_logke_r'),
            result.fold_values('other_fold', 'intensity_logke_r'))
    return result.fold_values('synthesis', score)


def per_fold_table(result, name: str = 'new defaults') -> list:
    """Markdown lines: the synthesis's per-fold scores (mean ± sd over seeds) and targets.

    The last row counts, per fold, the fold trainings (seeds) that meet each target.
    """
    head = ['fold'] + [label for _, label, *_ in PER_FOLD]
    lines = [f'Per fold, {name} (mean ± sd over {result.n_seeds} training seeds; '
             'real motion in brackets):', '',
             '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    values = {key: per_fold_values(result, key) for key, *_ in PER_FOLD}
    real_still = result.fold_values('real', 'still_fraction')
    for i in range(result.k):
        cells = []
        for key, _, fmt, *_ in PER_FOLD:
            v = values[key][i][np.isfinite(values[key][i])]
            cell = (f'{v.mean():{fmt}} ± {v.std(ddof=1) if v.size > 1 else 0.0:{fmt}}'
                    if v.size else '—')
            if key in ('intensity_logke_r', 'pause_ke_ratio', 'still_fraction'):
                cell += f' ({np.nanmean(result.fold_values("real", key)[i]):{fmt}})'
            cells.append(cell)
        lines.append(f'| {i + 1} | ' + ' | '.join(cells) + ' |')
    lines.append('| target | ' + ' | '.join(t for _, _, _, t, _ in PER_FOLD) + ' |')
    counts = []
    for key, _, _, _, met in PER_FOLD:
        per = [sum(bool(met(v, r)) for v, r in zip(values[key][i], real_still[i]))
               for i in range(result.k)]
        counts.append(' / '.join(f'{n}/{values[key].shape[1]}' for n in per))
    lines.append('| trainings meeting it, per fold | ' + ' | '.join(counts) + ' |')
    return lines


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='CI smoke run (shipped model)')
    print(run(parser.parse_args().quick))
