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

"""Benchmark: utterance by utterance, as a robot says them: alone, or after the speech before.

3-fold contiguous cross-validation on the ZEGGS take, every fold trained with the CLI's
defaults for training seeds 0..4. Each held-out third is cut at its pauses
(:func:`gesture_synth.evaluation.follow.pause_mask`) into utterances of at least
:data:`MIN_UTTERANCE_S`, each keeping :data:`PAD_S` of its pauses; they are planned one
after another by :class:`~gesture_synth.synthesis.utterances.UtterancePlanner`, as the say
action plans them: each on its own (``context_s = 0``, the paper's per-utterance
normalisation), or after the speech said before it (:mod:`gesture_synth.synthesis.
speech_context`; 30 s is the default, 10 and 60 s show how much the length matters).

Scores, beside the real motion of the same utterances:

- **across utterances**: Pearson's r between the utterances' mean level [dB] and their mean
  log kinetic energy (the first and last :data:`EDGE_S` of each left out, where an
  utterance rises from and returns to rest), over the utterances of all three folds, per
  training seed; mean ± sd over seeds. Does a louder utterance move more?
- **within utterances**: the interior-speech r (:func:`~gesture_synth.evaluation.follow.
  interior_series`) of every utterance, z-scored per utterance and pooled
  (:func:`~gesture_synth.evaluation.follow.pooled_correlation`), per fold; mean over seeds.
- mean kinetic energy ÷ the real motion's, and the time to plan an utterance, against
  planning it alone (the peer, in the same run).

The live timing (lag 1 s) streams each utterance as a stream of its own: from the training
speech's statistics each time, or going on with what the last stream learned of the voice
(:class:`~gesture_synth.synthesis.live.VoiceMemory`, as the nodes do with ``remember_voice``).

A control that keeps the context and has no model: speech-gated random clips
(:func:`gesture_synth.evaluation.ablations.gated_clips`) of the same utterances, planned
after the same speech.

Usage: ``python benchmarks/bench_utterance_context.py [--quick]`` (``--quick``: the first
fold, one seed, contexts 0 and 30 s). The real take is read at run time
(``GESTURE_SYNTH_ZEGGS``); nothing is written but temporary files.
"""

import argparse
import pathlib
import tempfile
import time

import numpy as np

from gesture_synth.evaluation import ablations, crossval as cv
from gesture_synth.evaluation import follow
from gesture_synth.evaluation.paper import load_held_out
from gesture_synth.model.training import default_settings, train
from gesture_synth.synthesis.live import LiveSynthesizer
from gesture_synth.synthesis.speech_context import after, SpeechContext
from gesture_synth.synthesis.utterances import UtterancePlanner
from gesture_synth.timing import HOP_LENGTH, WORKING_SR
from zeggs_take import K, TAKE

TRAINING_SEEDS = 5
#: Shortest utterance kept [s], and how much of its pauses each keeps on either side [s].
MIN_UTTERANCE_S = 1.0
PAD_S = 0.2
#: Left out of an utterance's mean kinetic energy at each end [s].
EDGE_S = 0.3
#: The contexts planned with [s]: 0 is the paper's, 30 the default.
CONTEXTS = (0.0, 10.0, 30.0, 60.0)
CONTROL = 'no model: speech-gated random clips, after 30 s'
#: The live rows: name -> whether each stream goes on with the voice the last one heard.
LIVE = {'live at lag 1 s, each stream fresh': False,
        'live at lag 1 s, the voice remembered (remember_voice)': True}


class Utterance:
    """One utterance of a held-out piece: its speech and the real motion under it."""

    def __init__(self, audio: np.ndarray, real: np.ndarray, fps: float):
        self.audio, self.real, self.fps = audio, real, fps

    @property
    def n(self) -> int:
        """Motion frames of the utterance."""
        return len(self.real)


def cut(take) -> list:
    """Cut a held-out piece at its pauses into :class:`Utterance` s (module docstring)."""
    fps, n = take.fps, len(take.real)
    pause = follow.pause_mask(follow.intensity_db(take.audio, WORKING_SR, n, fps=fps), fps=fps)
    edges = np.diff(np.concatenate([[1], pause.astype(int), [1]]))
    pad = int(round(PAD_S * fps))
    out = []
    for a, b in zip(np.flatnonzero(edges == -1), np.flatnonzero(edges == 1)):
        a, b = max(0, a - pad), min(n, b + pad)
        if (b - a) / fps >= MIN_UTTERANCE_S:
            audio = take.audio[int(round(a / fps * WORKING_SR)):int(round(b / fps * WORKING_SR))]
            out.append(Utterance(audio, take.real[a:b].reshape(b - a, -1), fps))
    return out


def on_frames(motion: np.ndarray, n: int) -> np.ndarray:
    """Return ``motion`` cut or held to ``n`` frames."""
    if len(motion) >= n:
        return motion[:n]
    return np.concatenate([motion, np.repeat(motion[-1:], n - len(motion), axis=0)])


def planned(planner: UtterancePlanner, utterances: list) -> tuple:
    """Plan the utterances one after another; return (motions, mean seconds per plan)."""
    from gesture_synth.audio.tts import Speech
    out, spent = [], 0.0
    for u in utterances:
        speech = Speech(u.audio.astype(np.float32), WORKING_SR)
        start = time.perf_counter()
        plan = planner.plan(speech)
        spent += time.perf_counter() - start
        planner.said(speech)
        out.append(on_frames(plan.planned.sample(np.arange(u.n) / u.fps), u.n))
    return out, spent / max(1, len(utterances))


def streamed(synth, utterances: list, remember: bool) -> list:
    """Stream each utterance through the live timing; the voice remembered or not."""
    out, voice = [], None
    for u in utterances:
        live = LiveSynthesizer(synth, voice=voice)
        steps = range(0, len(u.audio), HOP_LENGTH)
        parts = [live.push(u.audio[k:k + HOP_LENGTH]) for k in steps]
        parts.append(live.flush())
        out.append(on_frames(np.concatenate([p.positions for p in parts if len(p)]), u.n))
        voice = live.voice if remember else None
    return out


def gated(synth, utterances: list, rng: np.random.Generator) -> list:
    """Return the no-model control: gated clips of each utterance after the 30 s before it."""
    context, out = SpeechContext(30.0), []
    for u in utterances:
        before = context.samples
        traj = ablations.gated_clips(synth, np.concatenate([before, u.audio]), rng)
        part, _ = after(traj, [], len(before))
        out.append(on_frames(part.sample(np.arange(u.n) / u.fps), u.n))
        context.add(u.audio, WORKING_SR)
    return out


def scores(utterances: list, motions: list) -> dict:
    """Return the level and log KE per utterance and the interior series of each."""
    level, log_ke, inside, ke = [], [], [], []
    for u, m in zip(utterances, motions):
        edge = int(round(EDGE_S * u.fps))
        db = follow.intensity_db(u.audio, WORKING_SR, u.n, fps=u.fps)
        e = follow.kinetic_energy(m, fps=u.fps)
        level.append(float(np.mean(db)))
        log_ke.append(float(np.mean(np.log(e[edge:u.n - edge] + follow.LOG_KE_FLOOR))))
        inside.append(follow.interior_series(u.audio, WORKING_SR, m, u.fps))
        ke.append(float(np.mean(e)))
    return {'level': level, 'log_ke': log_ke, 'inside': inside, 'ke': ke}


def fold_pieces(tmp: pathlib.Path, source, folds) -> list:
    """Write each fold's training and held-out pieces; return [(training, held-out)]."""
    out = []
    for i, (held, rest) in enumerate(folds):
        d = tmp / f'f{i}'
        d.mkdir()
        train_pieces = [cv._write_piece(source, p, d / f'train{j}') for j, p in enumerate(rest)]
        held_pieces = [cv._write_piece(source, p, d / f'test{j}') for j, p in enumerate(held)]
        out.append((train_pieces, held_pieces[0]))
    return out


def measure(quick: bool) -> tuple:
    """Return {method: {seed: {fold: scores}}}, {method: plan seconds} and the utterance count."""
    contexts = (0.0, 30.0) if quick else CONTEXTS
    seeds = 1 if quick else TRAINING_SEEDS
    results, spent, count = {}, {}, 0
    with tempfile.TemporaryDirectory() as tmp:
        source = cv._load_source(TAKE)
        folds = cv.plan_folds([source.duration_s], K)
        pieces = fold_pieces(pathlib.Path(tmp), source, folds)[:1 if quick else K]
        for f, (train_pieces, held) in enumerate(pieces):
            for seed in range(seeds):
                model, _ = train(train_pieces, default_settings(train_pieces, seed=seed),
                                 progress=False)
                synth = cv.make_synthesizer(model, {})
                utterances = cut(load_held_out(held, synth))
                count += len(utterances) if seed == 0 else 0
                real = scores(utterances, [u.real for u in utterances])
                results.setdefault('real motion', {}).setdefault(seed, {})[f] = real
                for c in contexts:
                    name = method_name(c)
                    motions, s = planned(UtterancePlanner(synth, context_s=c), utterances)
                    results.setdefault(name, {}).setdefault(seed, {})[f] = scores(utterances,
                                                                                  motions)
                    spent.setdefault(name, []).append(s)
                for name, remember in LIVE.items():
                    results.setdefault(name, {}).setdefault(seed, {})[f] = scores(
                        utterances, streamed(synth, utterances, remember))
                if not quick:
                    rng = np.random.default_rng(seed)
                    results.setdefault(CONTROL, {}).setdefault(seed, {})[f] = scores(
                        utterances, gated(synth, utterances, rng))
                print(f'fold {f + 1} seed {seed}: {len(utterances)} utterances', flush=True)
    return results, {k: float(np.mean(v)) for k, v in spent.items()}, count


def method_name(context_s: float) -> str:
    """Return the row name of a context."""
    if context_s == 0:
        return 'alone (context 0, as the paper)'
    return f'after {context_s:g} s' + (' (the default)' if context_s == 30.0 else '')


def across(per_seed: dict) -> np.ndarray:
    """Return r(level, mean log KE) over all folds' utterances, one per seed."""
    out = []
    for folds in per_seed.values():
        level = np.concatenate([folds[f]['level'] for f in sorted(folds)])
        log_ke = np.concatenate([folds[f]['log_ke'] for f in sorted(folds)])
        out.append(follow.pearson(level, log_ke))
    return np.array(out)


def within(per_seed: dict, fold: int) -> float:
    """Return the pooled interior r of one fold's utterances, mean over seeds."""
    return float(np.nanmean([follow.pooled_correlation(folds[fold]['inside'])
                             for folds in per_seed.values()]))


def table(results: dict, spent: dict, count: int) -> str:
    """Return the Markdown table of the measurements."""
    folds = sorted(next(iter(results['real motion'].values())))
    real_ke = np.mean([np.mean(np.concatenate([v[f]['ke'] for f in folds]))
                       for v in results['real motion'].values()])
    alone = spent.get(method_name(0.0))
    head = ('| method | r across utterances (level, log KE) | '
            + ' | '.join(f'interior r within utterances, fold {f + 1}' for f in folds)
            + ' | mean KE ÷ real | plan ms per utterance (÷ alone) |')
    lines = [f'{count} utterances held out (folds {", ".join(str(f + 1) for f in folds)}), '
             f'{len(results["real motion"])} training seed(s); mean ± sd over seeds.', '',
             head, '|' + '---|' * (4 + len(folds))]
    for name, per_seed in results.items():
        r = across(per_seed)
        ke = np.mean([np.mean(np.concatenate([v[f]['ke'] for f in folds]))
                      for v in per_seed.values()])
        cost = (f'{1e3 * spent[name]:.0f} ({spent[name] / alone:.2f}×)'
                if name in spent and alone else '—')
        lines.append(f'| {name} | {np.mean(r):+.3f} ± {np.std(r):.3f} | '
                     + ' | '.join(f'{within(per_seed, f):.3f}' for f in folds)
                     + f' | {ke / real_ke:.2f} | {cost} |')
    return '\n'.join(lines)


def run(quick: bool = False) -> str:
    """Run the benchmark; return its table (run_all's interface)."""
    return table(*measure(quick))


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='first fold, one seed')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
