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

"""K-fold cross-validation: does the synthesized motion follow its speech above chance.

The recordings are laid end to end and cut into K contiguous blocks of equal duration (one
69 s take with K = 3 gives three 23 s blocks). For each fold the model is trained on the
other blocks (written as temporary WAV + BVH pieces, never joined across a cut) with the
command line's training defaults (:func:`gesture_synth.model.training.default_settings`) plus any
overrides, and the held-out block's speech is synthesized. Every score is computed for the
synthesis *and its controls*, all against the held-out speech (DESIGN.md, "What the motion
follows the speech means"):

- ``real``: the real motion of the held-out block;
- ``baseline``: the random-phrase baseline of §6.1;
- ``shifted``: the real motion circularly shifted by 25–75 % of its length;
- ``reversed``: motion synthesized from the held-out speech played backwards;
- ``other_fold``: motion synthesized from the other folds' speech (as long as the held-out
  block), averaged over those folds;
- the ablations of :mod:`gesture_synth.evaluation.ablations` (every post-decoding rule of
  the synthesizer kept, the learned mapping destroyed), with the rules of the synthesis's
  timing: for the live one its stroke retiming
  (:func:`~gesture_synth.evaluation.ablations.live_rules`), and the phrases of the live
  chain's own decoding, destroyed, then realised by the live chain.

The first line of the table asks whether the synthesis beats every ablation *within
speech*: its intensity–log KE r on interior speech
(:func:`~gesture_synth.evaluation.follow.interior_correlation`), fold by fold (each fold's
mean over its training seeds) and pooled over the folds (each fold's interior series
z-scored, then joined: :func:`~gesture_synth.evaluation.follow.pooled_correlation`). A rule
such as rest in pauses lifts the whole-clip r of any motion it is applied to, and reaches
into interior speech where its own pauses differ from the evaluation's; the ablations pass
through the same rules, so a margin over them speaks for the model.

Scores: :func:`gesture_synth.evaluation.follow.evaluate_follow`, the median decoded phrase
against the median training phrase, and the paper's own (:func:`gesture_synth.evaluation.metrics.
evaluate`). The rank of the matched synthesis's intensity–log KE correlation among the
mismatched-audio syntheses (reversed and every other fold) says how often the speech itself
is what the motion follows.

Training is not deterministic in its outcome: the clusterings start from seeded random
initialisations, and on one minute of motion the seed alone moves a fold's scores by as much
as a model change does (ZEGGS, 5 seeds: fold 1's r 0.25–0.62, its mean KE 1.6–4.4 × the
real motion's). ``training_seeds`` trains every fold that many times (TrainingSettings.seed
0, 1, …) and reports each fold's scores as mean ± sd over them, so that a change is judged
against the spread of training itself.
"""

import copy
import dataclasses
from dataclasses import dataclass, field
import inspect
import json
import logging
import pathlib
import tempfile

import numpy as np
import soundfile
from tqdm.auto import tqdm

from gesture_synth.motion import labels_io
from gesture_synth.evaluation import metrics
from gesture_synth.atomic import write_text
from gesture_synth.audio import prosody
from gesture_synth.audio.io import load_speech
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.motion.bvh import read_bvh, write_bvh
from gesture_synth.errors import MotionError, ParameterError
from gesture_synth.evaluation.ablations import (ABLATION_DRAWS, ABLATION_NAMES, ABLATIONS,
                                                ablation_motion, draw_count,
                                                live_rules)
from gesture_synth.evaluation.paper import load_held_out, prosody_on_motion_grid
from gesture_synth.evaluation.follow import evaluate_follow, interior_series, pooled_correlation
from gesture_synth.evaluation.plots import bar_table
from gesture_synth.synthesis.live import stream_utterance
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import HOP_S, WORKING_SR
from gesture_synth.model.training import default_settings, MAX_LENGTH_MISMATCH_S, Recording, train

log = logging.getLogger(__name__)

#: Shortest held-out block [s]: a few of the paper's 6 s correlation windows.
MIN_BLOCK_S = 10.0
#: Held-out pieces shorter than this (a block's overhang into the next recording) are skipped.
MIN_HELD_OUT_S = 4.0
#: Training pieces shorter than this are skipped [s].
MIN_TRAIN_S = 2.0
#: Methods of the table, in order: the synthesis and its controls.
METHODS = ('synthesis', 'real', 'baseline', 'shifted', 'reversed', 'other_fold')
#: Column headings of the methods.
METHOD_NAMES = {'synthesis': 'synthesis', 'real': 'real motion', 'baseline': 'baseline',
                'shifted': 'real, shifted', 'reversed': 'reversed audio',
                'other_fold': 'other-fold audio'}
#: Everything scored: the synthesis, its controls and its ablations.
ALL_METHODS = METHODS + ABLATIONS
#: Rows of the ablation table: the synthesis, the ablations, then the controls.
ABLATION_ROWS = ('synthesis',) + ABLATIONS + ('real', 'reversed', 'other_fold', 'baseline',
                                              'shifted')
#: Every method's name in the ablation table.
ROW_NAMES = dict(METHOD_NAMES, synthesis='full system', baseline='baseline (§6.1, no rules)',
                 **ABLATION_NAMES)
#: Joins an ablation's name and its draw in the interior series' keys (``random_classes@0``).
DRAW_MARK = '@'
#: The score the ablations are judged by: intensity–log KE r in interior speech.
INTERIOR_SCORE = 'interior_logke_r'
#: Scores of the table: (key, label).
TABLE_ROWS = (
    ('intensity_logke_r', 'intensity–log KE r'),
    ('pause_ke_ratio', 'KE in pauses ÷ KE in speech'),
    ('mean_ke', 'mean KE [rad²/s²]'),
    ('still_fraction', 'still frames (< 10°/s)'),
    ('still_fraction_speaking', 'still frames while speaking'),
    ('mean_joint_speed_deg_s', 'mean joint speed [°/s]'),
    ('joint_range_4s_deg', 'joint range in 4 s [°]'),
    ('median_phrase_s', 'median phrase [s]'),
    ('median_phrase_ratio', 'median phrase ÷ training median'),
    ('unit_log_warp', 'unit warp: mean abs log(span ÷ recorded)'),
    ('duration_kl', 'duration KL (§6.3)'),
    ('kinetic_energy_rmse', 'KE RMSE (eq. 29)'),
    ('kinetic_energy_rmse_shape', 'KE RMSE, shape only'),
    ('jerkiness_estimated', 'jerkiness (eq. 28)'),
    ('rho_star_motion', 'ρ*(E^s, E^o) (eq. 25)'),
    ('rho_star_prosody', 'ρ*(E^s, F^p)'),
    ('gamma_ps_mean', 'γ mean (eq. 30)'),
    ('beat_align_estimated', 'beat alignment'),
)
#: How the synthesis is timed: exact decoding of each utterance, or the live stream.
TIMINGS = ('utterance', 'live')
#: The score that decides whether the motion follows the speech.
KEY_SCORE = 'intensity_logke_r'
#: Scores shown fold by fold under the table.
PER_FOLD_SCORES = (KEY_SCORE, 'pause_ke_ratio', 'median_phrase_ratio', 'duration_kl')


@dataclass
class Piece:
    """A stretch [start_s, end_s) of one recording."""

    source: int
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        """Length [s]."""
        return self.end_s - self.start_s


@dataclass
class FoldResult:
    """The scores of one fold: ``scores[method][score]``, plus the rank of the synthesis."""

    index: int
    span_s: tuple
    scores: dict
    rank: int
    n_mismatched: int
    training_median_phrase_s: float
    training_seed: int = 0
    interior: dict = field(default_factory=dict)     # method -> (envelope, log KE) inside


@dataclass
class CrossValResult:
    """Every fold's scores, with means, spreads and the verdict."""

    k: int
    folds: list
    notes: list = field(default_factory=list)
    n_seeds: int = 1
    ablation_draws: int = 1

    def values(self, method: str, score: str) -> np.ndarray:
        """Return one score of one method for every trained fold [shape=(k × n_seeds,)]."""
        return np.array([f.scores[method].get(score, np.nan) for f in self.folds])

    def fold_values(self, method: str, score: str) -> np.ndarray:
        """Return one score of one method by fold and training seed [shape=(k, n_seeds)]."""
        out = np.full((self.k, self.n_seeds), np.nan)
        for f in self.folds:
            out[f.index, f.training_seed] = f.scores[method].get(score, np.nan)
        return out

    def fold_mean_sd(self, method: str, score: str) -> list:
        """Return (mean, sd) over the training seeds of one score, fold by fold."""
        return [_mean_sd(v) for v in self.fold_values(method, score)]

    def mean_sd(self, method: str, score: str) -> tuple:
        """Return the mean and the sample standard deviation over folds.

        Each fold counts once, by its mean over the training seeds (their spread is in
        :meth:`fold_mean_sd`), so that a score that does not depend on training (the real
        motion's) has the same spread whatever the number of seeds.
        """
        return _mean_sd([m for m, _ in self.fold_mean_sd(method, score)])

    def beats_mismatched(self) -> np.ndarray:
        """Return, per trained fold, whether the synthesis's key score beats both controls."""
        ours = self.values('synthesis', KEY_SCORE)
        others = np.maximum(self.values('reversed', KEY_SCORE),
                            self.values('other_fold', KEY_SCORE))
        return np.isfinite(ours) & (ours > np.where(np.isfinite(others), others, np.inf))

    def follows(self) -> bool:
        """Return True when the synthesis beats both mismatched controls in every training."""
        return bool(np.all(self.beats_mismatched()))

    def pooled_interior(self, method: str) -> np.ndarray:
        """Return the pooled interior-speech r of one method per training seed [shape=(n_seeds,)].

        For each seed, every fold's interior series z-scored and joined
        (:func:`~gesture_synth.evaluation.follow.pooled_correlation`); NaN for a method
        without series (``other_fold``, an average of several syntheses). A random ablation
        realised several times (:func:`score_piece`'s ``ablation_draws``) gets the mean of
        its draws' pooled r.
        """
        draws = sorted({k for f in self.folds for k in f.interior
                        if k.startswith(method + DRAW_MARK)}) or [method]
        out = np.full(self.n_seeds, np.nan)
        for s in range(self.n_seeds):
            per_draw = [pooled_correlation(pairs) for pairs in
                        ([f.interior[d] for f in self.folds
                          if f.training_seed == s and d in f.interior] for d in draws) if pairs]
            if per_draw:
                out[s] = float(np.mean(per_draw))
        return out

    def pooled_mean_sd(self, method: str) -> tuple:
        """Return the pooled interior r's mean and sd over seeds (sd None for one seed)."""
        mean, sd = _mean_sd(self.pooled_interior(method))
        return mean, (sd if self.n_seeds > 1 else None)

    def ablation_means(self) -> np.ndarray:
        """Return each fold's mean interior r over its seeds, per ablation [shape=(n_abl, k)]."""
        return np.array([[m for m, _ in self.fold_mean_sd(a, INTERIOR_SCORE)]
                         for a in ABLATIONS])

    def beats_ablations(self) -> np.ndarray:
        """Return, per fold, whether the synthesis's mean interior r beats every ablation's."""
        ours = np.array([m for m, _ in self.fold_mean_sd('synthesis', INTERIOR_SCORE)])
        best = np.max(np.where(np.isfinite(self.ablation_means()), self.ablation_means(),
                               np.inf), axis=0)
        return np.isfinite(ours) & (ours > best)

    def trainings_beating_ablations(self) -> int:
        """Return in how many fold trainings the interior r beats every ablation's."""
        ours = self.values('synthesis', INTERIOR_SCORE)
        abl = np.array([self.values(a, INTERIOR_SCORE) for a in ABLATIONS])
        best = np.max(np.where(np.isfinite(abl), abl, np.inf), axis=0)
        return int(np.sum(np.isfinite(ours) & (ours > best)))

    def ablation_verdict(self) -> str:
        """Return the first line: whether the synthesis beats every ablation within speech."""
        ours = [m for m, _ in self.fold_mean_sd('synthesis', INTERIOR_SCORE)]
        means = self.ablation_means()
        best = [f'{np.nanmax(means[:, i]):.2f} ({ABLATIONS[int(np.nanargmax(means[:, i]))]})'
                if np.any(np.isfinite(means[:, i])) else '—' for i in range(self.k)]
        pooled = {m: self.pooled_mean_sd(m)[0] for m in ('synthesis',) + ABLATIONS}
        top = max(ABLATIONS, key=lambda a: pooled[a] if np.isfinite(pooled[a]) else -np.inf)
        yes = bool(np.all(self.beats_ablations()))
        per_seed = self.pooled_interior('synthesis') > np.max(
            [self.pooled_interior(a) for a in ABLATIONS], axis=0)
        return (f'beats every ablation within speech, in every fold: {"yes" if yes else "no"}'
                f' — interior-speech r per fold, full system '
                f'{" / ".join(f"{v:.2f}" for v in ours)} vs best ablation {" / ".join(best)}; '
                f'pooled {pooled["synthesis"]:.2f} vs {pooled[top]:.2f} ({top}), above every '
                f'ablation pooled in {int(per_seed.sum())}/{self.n_seeds} training seeds; '
                f'above every ablation in {self.trainings_beating_ablations()}/'
                f'{len(self.folds)} {self.trained_folds()}')

    def ablation_table(self) -> list:
        """Return Markdown lines: whole-clip and within-speech scores of every row method."""
        spread = self.n_seeds > 1
        head = (['method', 'whole-clip r', 'KE pauses ÷ speech']
                + [f'interior r, fold {i + 1}' for i in range(self.k)]
                + ['interior r, pooled', 'strokes on a peak (chance)',
                   'stroke offset, median [s]', 'stroke offset, IQR [s]'])
        lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
        for m in ABLATION_ROWS:
            folds = [_cell(mean, sd if spread else None)
                     for mean, sd in self.fold_mean_sd(m, INTERIOR_SCORE)]
            on, chance = (self.mean_sd(m, 'strokes_on_peak')[0],
                          self.mean_sd(m, 'strokes_on_peak_chance')[0])
            cells = ([_cell(*self.mean_sd(m, KEY_SCORE)),
                      _cell(*self.mean_sd(m, 'pause_ke_ratio'))] + folds
                     + [_cell(*self.pooled_mean_sd(m)),
                        f'{_cell(on)} ({_cell(chance)})',
                        _cell(*self.mean_sd(m, 'stroke_offset_median_s')),
                        _cell(*self.mean_sd(m, 'stroke_offset_iqr_s'))])
            lines.append(f'| {ROW_NAMES[m]} | ' + ' | '.join(cells) + ' |')
        return lines

    def verdict(self) -> str:
        """Return the one-line answer in words, with the numbers that decide it."""
        def fmt(method):
            m, s = self.mean_sd(method, KEY_SCORE)
            return f'{m:.2f} ± {s:.2f}'
        n = int(np.sum(self.beats_mismatched()))
        return (f'follows the speech: {"yes" if self.follows() else "no"} — intensity–log KE '
                f'r {fmt("synthesis")} vs reversed-audio {fmt("reversed")} and other-fold '
                f'audio {fmt("other_fold")}, above both in {n}/{len(self.folds)} '
                f'{self.trained_folds()} (real motion {fmt("real")}, baseline '
                f'{fmt("baseline")})')

    def trained_folds(self) -> str:
        """Return what the trained folds are, in words ('folds' or 'fold trainings (…)')."""
        if self.n_seeds == 1:
            return 'folds'
        return f'fold trainings ({self.k} folds × {self.n_seeds} training seeds)'

    def table(self) -> str:
        """Return the verdict line, then a Markdown table of mean ± sd per method."""
        head = '| score | ' + ' | '.join(METHOD_NAMES[m] for m in METHODS) + ' |'
        seeds = ('' if self.n_seeds == 1 else
                 f'; per fold and pooled: mean ± sd over {self.n_seeds} training seeds')
        lines = [self.ablation_verdict(), self.verdict(), '',
                 'Within speech (interior: ≥ 0.5 s from any pause), beside the whole clip; '
                 'every ablation keeps the synthesis\'s post-decoding rules (a random one: '
                 f'the mean of {self.ablation_draws} draws per fold training). Whole-clip and '
                 f'stroke columns: mean ± sd over folds{seeds}:', '']
        lines += self.ablation_table() + ['', head, '|' + '---|' * (len(METHODS) + 1)]
        for key, label in TABLE_ROWS:
            cells = [_cell(*self.mean_sd(m, key)) for m in METHODS]
            if all(c == '—' for c in cells):
                continue
            lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
        ranks = ', '.join(f'{f.rank}/{f.n_mismatched + 1}' for f in self.folds)
        each = 'fold' if self.n_seeds == 1 else 'training (fold by fold, seed by seed)'
        lines += ['', f'Rank of the synthesis\'s intensity–log KE r among the mismatched-audio '
                  f'syntheses (1 = best), per {each}: {ranks}.']
        labels = dict(TABLE_ROWS)
        spread = '' if self.n_seeds == 1 else f' (mean ± sd over {self.n_seeds} training seeds)'
        lines += ['', f'Fold by fold{spread}:', '', '| fold | held out [s] | score | '
                  + ' | '.join(METHOD_NAMES[m] for m in METHODS) + ' |',
                  '|' + '---|' * (len(METHODS) + 3)]
        spans = {f.index: f.span_s for f in self.folds}
        for i in range(self.k):
            for key in PER_FOLD_SCORES:
                stats = [self.fold_mean_sd(m, key)[i] for m in METHODS]
                cells = ' | '.join(_cell(m, s if self.n_seeds > 1 else None) for m, s in stats)
                lines.append(f'| {i + 1} | {spans[i][0]:.1f}–{spans[i][1]:.1f} | '
                             f'{labels[key]} | {cells} |')
        lines += [f'\nNote: {n}' for n in self.notes]
        return '\n'.join(lines)

    def to_dict(self) -> dict:
        """Return every fold's scores, JSON-ready (NaN as None)."""
        def clean(d):
            return {k: (float(v) if np.isfinite(v) else None) for k, v in d.items()}
        return {'k': self.k, 'training_seeds': self.n_seeds,
                'ablation_draws': self.ablation_draws,
                'follows_the_speech': self.follows(), 'verdict': self.verdict(),
                'beats_every_ablation': bool(np.all(self.beats_ablations())),
                'ablation_verdict': self.ablation_verdict(),
                'pooled_interior_r': {m: [None if not np.isfinite(v) else float(v)
                                          for v in self.pooled_interior(m)]
                                      for m in ALL_METHODS},
                'notes': list(self.notes),
                'folds': [{'fold': f.index + 1, 'training_seed': f.training_seed,
                           'held_out_s': list(map(float, f.span_s)),
                           'rank': f.rank, 'n_mismatched': f.n_mismatched,
                           'training_median_phrase_s': f.training_median_phrase_s,
                           'scores': {m: clean(f.scores[m]) for m in ALL_METHODS}}
                          for f in self.folds]}


def _mean_sd(v: np.ndarray) -> tuple:
    """Return the mean and the sample standard deviation of the finite values."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return float('nan'), float('nan')
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _cell(mean: float, sd: float = None) -> str:
    if not np.isfinite(mean):
        return '—'
    return f'{mean:.3g}' if sd is None else f'{mean:.3g} ± {sd:.2g}'


# ----------------------------------------------------------------- folds

def plan_folds(durations_s, k: int) -> list:
    """Cut recordings laid end to end into k contiguous blocks of equal duration.

    Parameters
    ----------
    durations_s : sequence of float
        Length of each recording [s].
    k : int
        Number of folds (≥ 2).

    Returns
    -------
    list of (held_out, training) pairs, each a list of :class:`Piece`.
    """
    durations = np.asarray(durations_s, dtype=float)
    k = check_folds(k)
    total = float(durations.sum())
    if total / k < MIN_BLOCK_S:
        k_max = int(total // MIN_BLOCK_S)
        raise ParameterError(f'--folds {k}: {total:.1f} s of recordings give {total / k:.1f} s '
                             f'blocks, but each held-out block needs at least '
                             f'{MIN_BLOCK_S:g} s; use K ≤ {k_max}' +
                             (' (or more recordings).' if k_max < 2 else '.'))
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    bounds = np.linspace(0.0, total, k + 1)
    folds = []
    for i in range(k):
        held = _pieces(starts, bounds[i], bounds[i + 1])
        rest = _pieces(starts, 0.0, bounds[i]) + _pieces(starts, bounds[i + 1], total)
        folds.append(([p for p in held if p.duration_s >= MIN_HELD_OUT_S],
                      [p for p in rest if p.duration_s >= MIN_TRAIN_S]))
        if not folds[-1][0]:
            raise ParameterError(f'fold {i + 1} has no held-out piece of at least '
                                 f'{MIN_HELD_OUT_S:g} s (its block spans short recordings); '
                                 'use fewer folds.')
    return folds


def _pieces(starts: np.ndarray, a: float, b: float) -> list:
    out = []
    for i in range(len(starts) - 1):
        lo, hi = max(a, starts[i]), min(b, starts[i + 1])
        if hi - lo > 1e-9:
            out.append(Piece(i, lo - starts[i], hi - starts[i]))
    return out


@dataclass
class _Source:
    """One recording in memory: speech at the working rate, its BVH, its seed spans."""

    audio: np.ndarray
    bvh: object
    seeds: list
    duration_s: float


def _load_source(rec: Recording) -> _Source:
    y, _ = load_speech(rec.wav, sr=WORKING_SR)
    bvh = read_bvh(rec.bvh)
    fps = 1.0 / bvh.frame_time
    audio_s, motion_s = len(y) / WORKING_SR, bvh.n_frames / fps
    if abs(audio_s - motion_s) > MAX_LENGTH_MISMATCH_S:
        raise MotionError(f'{rec.wav.name} lasts {audio_s:.2f} s but {rec.bvh.name} '
                          f'{motion_s:.2f} s: speech and motion must be the same take.')
    seeds = [tuple(s) for s in labels_io.read_labels(rec.seeds)] if rec.seeds else []
    return _Source(y, bvh, seeds, min(audio_s, motion_s))


def _piece_audio(src: _Source, piece: Piece) -> np.ndarray:
    fps = 1.0 / src.bvh.frame_time
    a, b = int(round(piece.start_s * fps)), int(round(piece.end_s * fps))
    return src.audio[int(round(a / fps * WORKING_SR)):int(round(b / fps * WORKING_SR))]


def _write_piece(src: _Source, piece: Piece, stem: pathlib.Path) -> Recording:
    """Write one piece as stem.wav + stem.bvh (+ stem.seeds.csv) and return it."""
    fps = 1.0 / src.bvh.frame_time
    a, b = int(round(piece.start_s * fps)), int(round(piece.end_s * fps))
    wav, bvh_path = stem.with_suffix('.wav'), stem.with_suffix('.bvh')
    soundfile.write(str(wav), _piece_audio(src, piece), WORKING_SR, subtype='FLOAT')
    bvh = copy.copy(src.bvh)
    bvh.frames = src.bvh.frames[a:b]
    write_bvh(bvh, bvh_path)
    t0, t1 = a / fps, b / fps
    seeds = [(lab, s - t0, e - t0) for lab, s, e in src.seeds if s >= t0 and e <= t1]
    seed_path = None
    if seeds:
        seed_path = stem.with_name(stem.name + '.seeds.csv')
        labels_io.write_labels_csv(seed_path, seeds)
    return Recording(wav, bvh_path, seed_path)


# ----------------------------------------------------------------- scoring

def _median_phrase_s(segments) -> float:
    if not segments:
        return float('nan')
    return float(np.median([n for _, _, n in segments]) * HOP_S)


def _score(take, motion: np.ndarray, segments, f_p: np.ndarray, train_median: float,
           rng: np.random.Generator, n_shifts: int) -> dict:
    """Every score of one motion against the held-out speech and real motion."""
    n = min(len(motion), len(take.real), len(f_p))
    real = take.real[:n].reshape(n, -1)
    motion = np.asarray(motion)[:n].reshape(n, -1)
    out = evaluate_follow(take.audio, WORKING_SR, motion, take.fps)
    try:
        out.update(metrics.evaluate(real, motion, fps=take.fps, prosody=f_p[:n],
                                    ref_segments=take.ref_segments if segments else None,
                                    est_segments=segments or None, rng=rng,
                                    n_shifts=n_shifts))
    except np.linalg.LinAlgError as exc:    # e.g. long stretches of a motion that never moves
        log.warning('the paper\'s metrics failed on %s: %s', take.name, exc)
        out['paper_metrics_failed'] = 1.0
    out['median_phrase_s'] = _median_phrase_s(segments)
    out['median_phrase_ratio'] = out['median_phrase_s'] / train_median
    return out


def _mean_dicts(dicts: list, weights=None) -> dict:
    keys = list(dict.fromkeys(k for d in dicts for k in d))
    w = np.ones(len(dicts)) if weights is None else np.asarray(weights, dtype=float)
    out = {}
    for k in keys:
        v = np.array([d.get(k, np.nan) for d in dicts], dtype=float)
        ok = np.isfinite(v)
        out[k] = float(np.sum(v[ok] * w[ok]) / np.sum(w[ok])) if ok.any() else float('nan')
    return out


def _tile(y: np.ndarray, n: int) -> np.ndarray:
    return np.resize(y, n) if len(y) < n else y[:n]


def synthesize(synth: Synthesizer, audio: np.ndarray, timing: str) -> tuple:
    """Return (positions, gesture phrases, prosody frames, unit warp) of ``audio``.

    The frames are those the timing computed (the utterance plan's), else None; the unit
    warp is :meth:`Plan.unit_log_warp` (NaN for the live timing, which keeps no plan).
    """
    if timing == 'live':
        traj, segments = stream_utterance(synth, audio)
        return traj.positions, segments, None, float('nan')
    plan = synth.plan(audio, WORKING_SR)
    return plan.trajectory.positions, plan.segments, plan.frames, plan.unit_log_warp()


def score_piece(synth: Synthesizer, take, other_audio: list, train_median: float, *,
                rng: np.random.Generator, n_shifts: int = 3, timing: str = 'utterance',
                ablation_draws: int = ABLATION_DRAWS) -> dict:
    """Score the synthesis of one held-out piece and all its controls: {method: scores}.

    ``timing`` is how the synthesis and the mismatched-audio controls are made:
    ``'utterance'`` (:meth:`Synthesizer.plan`) or ``'live'`` (streamed in 25 ms chunks with
    the synthesizer's lag, :func:`~gesture_synth.synthesis.live.stream_utterance`). Each
    random ablation is realised ``ablation_draws`` times (its scores are their mean, its
    interior series kept per draw as ``name@d``); the deterministic ones once.
    """
    ours = synthesize(synth, take.audio, timing)
    frames = ours[2]
    if frames is None:
        frames = prosody.extract_frames(take.audio, sr=WORKING_SR)
    n = min(len(take.real), len(ours[0]))
    f_p = prosody_on_motion_grid(frames, n, take.fps)
    interior = {}

    def score(motion, segs, method: str = None) -> dict:
        """Score one motion; keep its interior-speech series under ``method``."""
        if method is not None:
            head = np.asarray(motion)[:n]
            interior[method] = interior_series(take.audio, WORKING_SR,
                                               head.reshape(len(head), -1), take.fps)
        return _score(take, motion, segs, f_p, train_median, rng, n_shifts)

    def score_synthesis(result: tuple, method: str = None) -> dict:
        """Score a :func:`synthesize` result, with its unit warp."""
        segments = synth.model.clusterer_classes(result[1]) if result[1] else result[1]
        return dict(score(result[0], segments, method), unit_log_warp=result[3])

    duration = len(take.audio) / WORKING_SR
    base, phrases = baseline_trajectory(synth.model.pool, duration, fps=synth.fps, rng=rng,
                                        builder=synth.new_builder())
    base_segs = synth.model.clusterer_classes(
        [(c, int(round(a / HOP_S)), max(1, int(round(d / HOP_S)))) for c, a, d in phrases])
    shift = int(rng.integers(n // 4, max(n // 4 + 1, 3 * n // 4)))
    rev = synthesize(synth, take.audio[::-1].copy(), timing)
    others = [synthesize(synth, _tile(y, len(take.audio)), timing) for y in other_audio]
    scores = {
        'synthesis': score_synthesis(ours, 'synthesis'),
        'real': score(take.real, take.ref_segments, 'real'),
        'baseline': score(base.positions, base_segs, 'baseline'),
        'shifted': score(np.roll(take.real[:n], shift, axis=0), None, 'shifted'),
        'reversed': score_synthesis(rev, 'reversed'),
    }
    other_scores = [score_synthesis(p) for p in others]
    scores['other_fold'] = _mean_dicts(other_scores)
    mismatched = [scores['reversed'][KEY_SCORE]] + [s[KEY_SCORE] for s in other_scores]
    scores['_mismatched'] = mismatched
    decoded = synth.decode(take.audio, WORKING_SR)
    ablation_rng = np.random.default_rng(rng.integers(2 ** 63))    # after every other draw
    live = timing == 'live'
    rules = live_rules(synth) if live else synth
    if live:                                   # the live chain's own phrases (its boundaries)
        decoded = dataclasses.replace(decoded, segments=list(ours[1]))
    for name in ABLATIONS:
        scores[name] = _mean_dicts([
            score(ablation_motion(rules, name, take.audio, decoded, ablation_rng, live=live),
                  None, f'{name}{DRAW_MARK}{d}')
            for d in range(draw_count(name, ablation_draws))])
    scores['_interior'] = interior
    return scores


# ----------------------------------------------------------------- the run

def cross_validate(recordings: list, k: int, *, training_overrides: dict = None,
                   synth_kwargs: dict = None, model=None, seed: int = 0, n_shifts: int = 3,
                   training_seeds: int = 1, timing: str = 'utterance', workdir=None,
                   ablation_draws: int = ABLATION_DRAWS,
                   progress: bool = True) -> CrossValResult:
    """Run K-fold cross-validation of the synthesis with its controls.

    Parameters
    ----------
    recordings : list of Recording
        Speech + motion pairs, laid end to end in this order.
    k : int
        Number of contiguous folds (≥ 2).
    training_overrides : dict, optional
        TrainingSettings fields that replace the command line's defaults, e.g.
        ``{'emission_weight': 1.0}``.
    synth_kwargs : dict, optional
        Keyword arguments of :class:`Synthesizer` (e.g. ``alpha``), passed through as given.
    model : GestureModel, optional
        Synthesize every fold with this model instead of training one per fold (the
        held-out blocks are then not held out from it unless it was trained elsewhere).
    seed : int
        Seed of the baseline, the shifts and the paper's chance controls.
    n_shifts : int
        Random shifts per chance control inside the paper's metrics.
    training_seeds : int
        Models trained per fold, with TrainingSettings.seed = s₀, s₀ + 1, … (s₀: the
        overrides' ``seed``, else 0); 1 without training (``model`` given).
    timing : str
        ``'utterance'`` (exact decoding of each whole piece) or ``'live'`` (streamed with
        the Synthesizer's bounded lag, ``synth_kwargs`` ``lag_s``): see :func:`score_piece`.
    workdir : path, optional
        Where the temporary WAV + BVH pieces go (default: the system's temporary folder).
    ablation_draws : int
        Realisations of each random ablation per fold training, averaged (≥ 1; see
        :data:`~gesture_synth.evaluation.ablations.ABLATION_DRAWS`).
    progress : bool
        Show a progress bar over the folds.
    """
    if not recordings:
        raise ParameterError('No recordings to cross-validate on.')
    k = check_folds(k)
    n_seeds = check_training_seeds(training_seeds, model)
    if timing not in TIMINGS:
        raise ParameterError(f'timing {timing!r}: use one of {", ".join(TIMINGS)}.')
    if not (isinstance(ablation_draws, int) and ablation_draws >= 1):
        raise ParameterError(f'ablation_draws {ablation_draws!r}: give a whole number ≥ 1 '
                             '(--ablation-draws 3).')
    synth_kwargs = check_synth_kwargs(synth_kwargs or {})
    overrides = dict(training_overrides or {})
    default_settings(recordings, **overrides).validate()      # fail before any work
    sources = [_load_source(r) for r in recordings]
    folds = plan_folds([s.duration_s for s in sources], k)
    notes = []
    if model is None and 'mode' not in overrides and any(s.seeds for s in sources):
        blind = [i + 1 for i, (_, rest) in enumerate(folds)
                 if not any(_seeds_in(sources[p.source], p) for p in rest)]
        if blind:
            overrides['mode'] = 'unsupervised'
            notes.append(f'unsupervised gesture clustering: fold(s) {blind} hold out every '
                         'labelled seed span.')
    offsets = np.concatenate([[0.0], np.cumsum([s.duration_s for s in sources])])
    held_audio = [np.concatenate([_piece_audio(sources[p.source], p) for p in held])
                  for held, _ in folds]
    first_seed = int(overrides.get('seed', 0))
    results = []
    with tempfile.TemporaryDirectory(prefix='gesture_synth_cv_', dir=workdir) as tmp:
        tmp = pathlib.Path(tmp)
        runs = [(i, s) for i in range(len(folds)) for s in range(n_seeds)]
        for i, s in tqdm(runs, desc='cross-validation', unit='fold', disable=not progress):
            held, rest = folds[i]
            rng = np.random.default_rng([seed, i] if s == 0 else [seed, i, s])
            fold_dir = tmp / f'fold{i + 1}_{s}'
            fold_dir.mkdir()
            train_recs = [_write_piece(sources[p.source], p, fold_dir / f'train{j}')
                          for j, p in enumerate(rest)]
            held_recs = [_write_piece(sources[p.source], p, fold_dir / f'test{j}')
                         for j, p in enumerate(held)]
            if model is None:
                settings = default_settings(train_recs, **dict(overrides, seed=first_seed + s))
                fold_model, report = train(train_recs, settings, progress=False)
                train_median = float(np.median(report.gesture_durations_s))
            else:
                fold_model = model
                train_median = float(np.median(model.pool.durations_s))
            synth = make_synthesizer(fold_model, synth_kwargs)
            other_audio = [a for j, a in enumerate(held_audio) if j != i]
            per_piece = [score_piece(synth, load_held_out(rec, synth), other_audio,
                                     train_median, rng=rng, n_shifts=n_shifts, timing=timing,
                                     ablation_draws=ablation_draws)
                         for rec in held_recs]
            weights = [p.duration_s for p in held]
            scores = {m: _mean_dicts([pp[m] for pp in per_piece], weights)
                      for m in ALL_METHODS}
            interior = {m: tuple(np.concatenate([pp['_interior'][m][j] for pp in per_piece])
                                 for j in (0, 1))
                        for m in per_piece[0]['_interior']}
            mismatched = list(_mean_dicts([dict(enumerate(pp['_mismatched']))
                                           for pp in per_piece], weights).values())
            ours = scores['synthesis'][KEY_SCORE]
            rank = 1 + int(sum(1 for v in mismatched if np.isfinite(v) and not v < ours))
            span = (offsets[held[0].source] + held[0].start_s,
                    offsets[held[-1].source] + held[-1].end_s)
            results.append(FoldResult(i, span, scores, rank, len(mismatched), train_median, s,
                                      interior))
            failed = [ROW_NAMES[m] for m in ALL_METHODS if 'paper_metrics_failed' in scores[m]]
            if failed:
                notes.append(f'fold {i + 1}: the paper\'s metrics failed (LinAlgError in '
                             f'metrics_correlation) for {", ".join(failed)}; left blank.')
    return CrossValResult(int(k), results, notes, n_seeds, ablation_draws)


def _seeds_in(src: _Source, piece: Piece) -> bool:
    return any(s >= piece.start_s and e <= piece.end_s for _, s, e in src.seeds)


def synthesizer_options() -> tuple:
    """Return the keyword arguments that this version's Synthesizer accepts (None: any)."""
    params = inspect.signature(Synthesizer).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return None
    return tuple(n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY)


def check_synth_kwargs(synth_kwargs: dict) -> dict:
    """Return the Synthesizer keyword arguments, or refuse names it does not take."""
    known = synthesizer_options()
    unknown = sorted(set(synth_kwargs) - set(known)) if known is not None else []
    if unknown:
        raise ParameterError(f'the Synthesizer refuses {", ".join(unknown)}; it takes '
                             f'{", ".join(known)}.')
    return dict(synth_kwargs)


def make_synthesizer(model, synth_kwargs: dict) -> Synthesizer:
    """Wrap a model in a Synthesizer with these keyword arguments, refusing unknown ones."""
    try:
        return Synthesizer(model, **synth_kwargs)
    except TypeError as exc:
        raise ParameterError(f'the Synthesizer refuses these options: {exc}') from None


# ----------------------------------------------------------------- outputs

#: Scores drawn in the PNG.
PLOT_SCORES = ('intensity_logke_r', 'pause_ke_ratio', 'still_fraction', 'median_phrase_ratio')


def check_training_seeds(n, model=None) -> int:
    """Return the number of training seeds per fold, or raise a one-line ParameterError."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f'--training-seeds {n!r}: give a whole number of models to train '
                             'per fold, 1 or more (e.g. --training-seeds 5).')
    if model is not None and n > 1:
        raise ParameterError(f'--training-seeds {n} trains each fold {n} times, but -m gives '
                             'a model to synthesize with instead of training; drop one.')
    return int(n)


def check_folds(k) -> int:
    """Return K as an int, or raise a one-line error when no cross-validation has K folds."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 2:
        raise ParameterError(f'--folds {k!r}: cross-validation needs an integer K of at '
                             'least 2.')
    return int(k)


def write_outputs(result: CrossValResult, out) -> tuple:
    """Write OUT/crossval.md, .png and .json (every fold's scores); return their paths."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = out / 'crossval.md'
    seeds = '' if result.n_seeds == 1 else f', {result.n_seeds} training seeds per fold'
    write_text(md, f'# Cross-validation ({result.k} folds{seeds})\n\n' + result.table() + '\n')
    write_text(out / 'crossval.json', json.dumps(result.to_dict(), indent=1) + '\n')
    labels = dict(TABLE_ROWS)
    rows = {labels[key]: {METHOD_NAMES[m]: result.mean_sd(m, key)[0] for m in METHODS}
            for key in PLOT_SCORES}
    png = bar_table(rows, out / 'crossval.png',
                    title=f'{result.k}-fold cross-validation, mean over {result.trained_folds()}')
    return md, png
