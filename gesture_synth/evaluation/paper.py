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


"""Judge synthesized gestures as the paper does (§6.3–6.6): HSMM vs baseline vs real motion.

For every held-out recording: synthesize its speech with the HSMM (and with the baseline of
§6.1), segment its real motion with the model's gesture clusterer into reference phrases,
and score each method with :func:`gesture_synth.evaluation.metrics.evaluate`. ``tune`` sweeps the
unit-selection weights (α, β) and draws the two maps of Fig. 6 (S_WCLC and jerkiness).
"""

from dataclasses import dataclass
import pathlib

import numpy as np
from tqdm.auto import tqdm

from gesture_synth.evaluation import metrics
from gesture_synth.atomic import write_text
from gesture_synth.audio import prosody
from gesture_synth.audio.io import load_speech
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.motion.bvh import read_bvh
from gesture_synth.errors import ParameterError
from gesture_synth.motion.arm import arm_motion, DEFAULT_ARM_JOINTS, gesture_features
from gesture_synth.evaluation.plots import bar_table, score_map
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import HOP_S, WORKING_SR
from gesture_synth.model.training import (motion_to_prosody_segments, Recording,
                                          train, TrainingSettings)

#: The paper's speaker-dependent figures (Table 6 and §6.3) to print beside ours.
PAPER = {'duration_kl': {'hsmm': 1.0498, 'baseline': 1.8376},
         'kinetic_energy_rmse': {'hsmm': 0.25, 'baseline': 0.27}}
#: Scores shown in the comparison table, in order.
TABLE_SCORES = ('duration_kl', 'duration_kl_class_mean', 'kinetic_energy_rmse',
                'kinetic_energy_rmse_shape', 'mean_kinetic_energy',
                'jerkiness_estimated', 'rho_star_motion', 'rho_star_motion_chance_mean',
                'rho_star_prosody', 'rho_star_prosody_chance_mean', 'gamma_ps_mean',
                'beat_align_estimated', 'beat_align_estimated_chance_mean')


@dataclass
class HeldOut:
    """One held-out recording, loaded: speech, real arm angles, reference phrases."""

    name: str
    audio: np.ndarray
    real: np.ndarray             # (T, 4, 3) rad at the motion rate
    ref_segments: list           # on the 25 ms grid
    fps: float


def load_held_out(rec: Recording, synth: Synthesizer) -> HeldOut:
    """Read one pair and segment its real motion with the model's gesture clusterer."""
    y, _ = load_speech(rec.wav, sr=WORKING_SR)
    joints = tuple(synth.model.settings.get('joints', DEFAULT_ARM_JOINTS))
    motion = arm_motion(read_bvh(rec.bvh), joints=joints)
    if synth.model.gesture_hmm is None:
        raise ParameterError('The model has no gesture clusterer to segment the real motion '
                             'with; retrain it with this version of gesture-synth.')
    n_frames = prosody.expected_frames(len(y))
    segs = synth.model.gesture_hmm.predict_segments(gesture_features(motion))[0]
    ref = motion_to_prosody_segments(segs, motion.fps, n_frames)
    return HeldOut(rec.wav.stem, y, motion.angles, ref, motion.fps)


def prosody_on_motion_grid(frames, n: int, fps: float) -> np.ndarray:
    """Eq. 4 features resampled from the 25 ms grid to the motion frames [shape=(n, 6)]."""
    feats = prosody.prosody_features(frames)
    t = np.arange(n) / fps
    return np.stack([np.interp(t, frames.time_s, feats[:, k])
                     for k in range(feats.shape[1])], axis=1)


def score_methods(synth: Synthesizer, take: HeldOut, *, rng: np.random.Generator,
                  n_shifts: int = 10) -> dict:
    """Score the HSMM synthesis, the baseline and the real motion of one take."""
    decoded = synth.decode(take.audio, WORKING_SR)
    hsmm_traj, _ = synth.realise(decoded)
    base_traj, phrases = baseline_trajectory(synth.model.pool, len(take.audio) / WORKING_SR,
                                             fps=synth.fps, rng=rng,
                                             builder=synth.new_builder())
    base_segments = [(c, int(round(a / HOP_S)), max(1, int(round(d / HOP_S))))
                     for c, a, d in phrases]
    n = min(len(take.real), len(hsmm_traj), len(base_traj))
    real = take.real[:n].reshape(n, -1)
    f_p = prosody_on_motion_grid(decoded.frames, n, take.fps)
    common = dict(fps=take.fps, prosody=f_p, rng=rng, n_shifts=n_shifts)
    scores = {
        'hsmm': metrics.evaluate(real, hsmm_traj.positions[:n], ref_segments=take.ref_segments,
                                 est_segments=synth.model.clusterer_classes(decoded.segments),
                                 **common),
        'baseline': metrics.evaluate(real, base_traj.positions[:n],
                                     ref_segments=take.ref_segments,
                                     est_segments=base_segments, **common),
        'real': metrics.evaluate(real, real, **common),
    }
    for method, traj in (('hsmm', hsmm_traj.positions[:n]), ('baseline', base_traj.positions[:n]),
                         ('real', real)):
        scores[method]['mean_kinetic_energy'] = float(metrics.kinetic_energy(traj).mean())
    return scores


def evaluate_recordings(synth: Synthesizer, recordings: list, *, seed: int = 0,
                        n_shifts: int = 10, progress: bool = True) -> dict:
    """Average every score over the held-out recordings, per method."""
    rng = np.random.default_rng(seed)
    per_take = [score_methods(synth, load_held_out(r, synth), rng=rng, n_shifts=n_shifts)
                for r in tqdm(recordings, desc='evaluate', unit='take', disable=not progress)]
    out = {}
    for method in per_take[0]:
        keys = per_take[0][method]
        out[method] = {k: float(np.nanmean([p[method].get(k, np.nan) for p in per_take]))
                       for k in keys}
    return out


def format_table(scores: dict) -> str:
    """Return a Markdown table of the main scores per method, the paper's figures beside."""
    methods = list(scores)
    head = '| score | ' + ' | '.join(methods) + ' | paper (HSMM / baseline) |'
    lines = [head, '|' + '---|' * (len(methods) + 2)]
    for key in TABLE_SCORES:
        vals = [scores[m].get(key, np.nan) for m in methods]
        if all(np.isnan(v) for v in vals):
            continue
        paper = PAPER.get(key)
        ref = f'{paper["hsmm"]:.2f} / {paper["baseline"]:.2f}' if paper else ''
        cells = ' | '.join('—' if np.isnan(v) else f'{v:.3g}' for v in vals)
        lines.append(f'| {key} | {cells} | {ref} |')
    return '\n'.join(lines)


def evaluate_held_out(synth: Synthesizer, recordings: list, out: pathlib.Path, *,
                      seed: int = 0, n_shifts: int = 10) -> str:
    """Score HSMM vs baseline vs real motion; write OUT/evaluation.md and .png.

    Returns the comparison table (markdown), which the command prints.
    """
    scores = evaluate_recordings(synth, recordings, seed=seed, n_shifts=n_shifts)
    out.mkdir(parents=True, exist_ok=True)
    table = format_table(scores)
    write_text(out / 'evaluation.md', '# Objective evaluation\n\n' + table + '\n')
    chosen = ('duration_kl', 'kinetic_energy_rmse', 'rho_star_prosody', 'beat_align_estimated')
    bar_table({k: {m: scores[m].get(k, np.nan) for m in scores} for k in chosen},
              out / 'evaluation.png', title='HSMM vs baseline vs real motion')
    return table


def tune_grid(synth: Synthesizer, takes: list, alphas, betas, *, seed: int = 0,
              progress: bool = True) -> tuple:
    """S_WCLC (eq. 26) and jerkiness (eq. 28) over an (α, β) grid: arrays [n_β, n_α]."""
    decoded = [synth.decode(t.audio, WORKING_SR) for t in takes]
    wclc = np.zeros((len(betas), len(alphas)))
    jerk = np.zeros_like(wclc)
    cells = [(i, j) for i in range(len(betas)) for j in range(len(alphas))]
    for i, j in tqdm(cells, desc='tune', disable=not progress):
        w, k = [], []
        for take, dec in zip(takes, decoded):
            traj, _ = synth.realise(dec, alpha=alphas[j], beta=betas[i])
            n = min(len(take.real), len(traj))
            e_o = metrics.kinetic_energy(take.real[:n].reshape(n, -1))
            e_s = metrics.kinetic_energy(traj.positions[:n])
            f_p = prosody_on_motion_grid(dec.frames, n, take.fps)
            w.append(metrics.wclc_score(e_s, e_o, f_p, fps=take.fps, hop_s=0.5))
            k.append(metrics.jerkiness(traj.positions[:n], fps=take.fps))
        wclc[i, j], jerk[i, j] = np.nanmean(w), np.nanmean(k)
    return wclc, jerk


def tune_weights(synth: Synthesizer, recordings: list, out: pathlib.Path, *, steps: int = 6,
                 seed: int = 0) -> str:
    """Sweep (α, β) on a grid of ``steps`` per weight: Fig. 6's maps and the best cell.

    Writes OUT/tune_wclc.png, tune_jerk.png and tune.md; returns the table (markdown).
    """
    takes = [load_held_out(r, synth) for r in recordings]
    grid = np.linspace(0.0, 1.0, max(2, steps))
    wclc, jerk = tune_grid(synth, takes, grid, grid, seed=seed)
    out.mkdir(parents=True, exist_ok=True)
    score_map(wclc, grid, grid, out / 'tune_wclc.png', title='S_WCLC (higher is better)')
    score_map(jerk, grid, grid, out / 'tune_jerk.png', title='jerkiness (lower is better)',
              cmap='magma')
    rank = np.argsort(np.argsort(-wclc, axis=None)) + np.argsort(np.argsort(jerk, axis=None))
    i, j = np.unravel_index(np.argmin(rank), wclc.shape)
    lines = ['| β \\ α | ' + ' | '.join(f'{a:.1f}' for a in grid) + ' |',
             '|' + '---|' * (len(grid) + 1)]
    lines += [f'| {b:.1f} | ' + ' | '.join(f'{wclc[r, c]:.3f} / {jerk[r, c]:.2g}'
                                           for c in range(len(grid))) + ' |'
              for r, b in enumerate(grid)]
    text = ('# Unit-selection weights (S_WCLC / jerkiness)\n\n' + '\n'.join(lines)
            + f'\n\nBest compromise: α = {grid[j]:.1f}, β = {grid[i]:.1f}\n')
    write_text(out / 'tune.md', text)
    return text


def prosody_sweep(train_recs: list, held: list, out: pathlib.Path, *, branches,
                  states, n_iter: int = 15, seed: int = 0) -> str:
    """Table 3 of §6.3: duration KL of held-out synthesis over (M_p, N_p), table + map.

    Trains one model per (M_p in ``branches``, N_p in ``states``) on ``train_recs``; writes
    OUT/prosody_sweep.png and .md and returns the table (markdown).
    """
    mps, nps = list(branches), list(states)
    kl = np.full((len(nps), len(mps)), np.nan)
    cells = [(i, j) for i in range(len(nps)) for j in range(len(mps))]
    for i, j in tqdm(cells, desc='prosody sweep'):
        mode = 'semi' if any(r.seeds for r in train_recs) else 'unsupervised'
        settings = TrainingSettings(mode=mode, prosody_branches=mps[j], prosody_states=nps[i],
                                    n_iter=n_iter, seed=seed)
        model, _ = train(train_recs, settings, progress=False)
        synth = Synthesizer(model)
        ref, est = [], []
        for rec in held:
            take = load_held_out(rec, synth)
            ref += [n for _, _, n in take.ref_segments]
            est += [n for _, _, n in synth.decode(take.audio, WORKING_SR).segments]
        kl[i, j] = metrics.duration_kl(ref, est)
    score_map(kl, mps, nps, out / 'prosody_sweep.png', title='duration KL (lower is better)',
              cmap='magma')
    i, j = np.unravel_index(np.nanargmin(kl), kl.shape)
    lines = ['| N_p \\ M_p | ' + ' | '.join(str(m) for m in mps) + ' |',
             '|' + '---|' * (len(mps) + 1)]
    lines += [f'| {n} | ' + ' | '.join(f'{kl[r, c]:.4f}' for c in range(len(mps))) + ' |'
              for r, n in enumerate(nps)]
    text = ('# Prosody clustering settings (symmetric KL of durations, Table 3)\n\n'
            + '\n'.join(lines) + f'\n\nBest: M_p = {mps[j]}, N_p = {nps[i]} '
            f'(paper: M_p = 16, N_p = 3, KL 1.0498)\n')
    write_text(out / 'prosody_sweep.md', text)
    return text


def write_report(out: pathlib.Path) -> pathlib.Path:
    """Gather the tables and pictures of evaluate (with --folds too) and tune in one report."""
    parts = ['# gesture_synth evaluation report\n']
    for table, pictures in (('crossval.md', ['crossval.png']),
                            ('evaluation.md', ['evaluation.png']),
                            ('tune.md', ['tune_wclc.png', 'tune_jerk.png']),
                            ('prosody_sweep.md', ['prosody_sweep.png'])):
        if (out / table).exists():
            parts.append((out / table).read_text().replace('# ', '## ', 1))
            parts += [f'![{p}]({p})\n' for p in pictures if (out / p).exists()]
    for png in sorted(out.glob('*.durations.png')):
        parts.append(f'## Duration histograms (Fig. 5)\n\n![{png.name}]({png.name})\n')
    path = out / 'report.md'
    write_text(path, '\n'.join(parts))
    return path
