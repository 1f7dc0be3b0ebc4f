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

"""Benchmark: does the motion follow speech the model never heard? Issue 10's second half.

Models trained on the whole ZEGGS take with the CLI's defaults, training seeds
0..TRAINING_SEEDS-1, synthesize espeak-ng speech in eight voices. Scored by
``gesture_synth.evaluation.follow``, apart from the synthesis code:

- on ``PAUSED_SENTENCES`` (three sentences per voice, each followed by 1 s of silence):
  r, the intensity–log KE correlation (target ≥ 0.25), beside the same model's motion for
  the time-reversed audio scored against the original (the control: r must beat it by
  > 0.1), and KE in pauses ÷ speech (target ≤ 0.35);
- within speech, on the voice's passage (``test/passages.py``: those sentences and ten
  more read as connected speech, 30–60 s, where the pause clips hold only 3–11 s of
  interior speech, too little to tell a model from an ablation): the intensity–log KE r on
  interior speech (≥ 0.5 s from any pause) of the synthesis, of its live timing (lag 1 s)
  and of every ablation of ``gesture_synth.evaluation.ablations`` (the configuration's
  post-decoding rules kept, the learned mapping destroyed; utterance timing, seeded per
  pair; a random ablation is the mean of ``ABLATION_DRAWS`` realisations); the count of
  pairs whose synthesis beats every ablation there (issue 20's
  target: ≥ 80 %). A second table gives each ablation's mean.

Configurations: the new defaults, and the paper-faithful settings (eq. 14 counted per frame,
eq. 17 with w = 1, no rest, no stroke retiming, one unit per phrase) as the peer. Each row
is one voice: mean ± sd over the seeds and how many (voice, seed) pairs meet each target;
the last row counts all of them. A last table gives, per model, its decoding's own energy r
(``evaluation.decoded_energy``) on the passages and on its training take.
``--quick`` (CI smoke run): the shipped model (no training) on two voices.

Usage: ``python benchmarks/bench_unseen_speech.py [--quick]``.
"""

import argparse
import dataclasses
import pathlib
import sys
import tempfile
import time

import numpy as np

from gesture_synth.audio.io import load_speech, to_working_rate
from gesture_synth.evaluation.ablations import (ABLATION_NAMES, ablation_motion, ABLATIONS,
                                                draw_count, live_rules)
from gesture_synth.evaluation.decoded_energy import class_energies, decoded_energy_correlation
from gesture_synth.evaluation.follow import evaluate_follow, interior_correlation
from gesture_synth.synthesis.live import stream_utterance
from gesture_synth.timing import WORKING_SR
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.model.training import default_settings, train
from gesture_synth.synthesis.synthesizer import PAPER_SYNTHESIS, Synthesizer
from zeggs_take import TAKE, ZEGGS

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))          # the tests' sentences and their speech
from conftest import PAUSED_SENTENCES, speech_with_pauses  # noqa: E402
from passages import passage_speech  # noqa: E402

TRAINING_SEEDS = 5
#: name -> (training overrides, Synthesizer keyword arguments)
CONFIGURATIONS = {
    'new defaults': ({}, {}),
    'paper-faithful': ({'emission_weight': 1.0, 'emission_unit': 'frame'}, PAPER_SYNTHESIS),
}
QUICK_VOICES = ('en-us', 'de')


#: Columns of one (voice, seed) pair, in the order :func:`scores` returns them.
SCORES = (('r', 'r reversed', 'pause', 'interior r', 'interior r live') + ABLATIONS
          + tuple(f'live {a}' for a in ABLATIONS)
          + ('decoded energy r', 'decoded energy r, prosody alone'))
#: Columns of the utterance timing's ablations, and of the live timing's.
UTTERANCE_ABLATIONS = slice(5, 5 + len(ABLATIONS))
LIVE_ABLATIONS = slice(5 + len(ABLATIONS), 5 + 2 * len(ABLATIONS))
#: Columns of the decoding's own energy r (``evaluation.decoded_energy``): both streams, and
#: the prosody labels alone (the model without its level stream).
DECODED = slice(5 + 2 * len(ABLATIONS), 7 + 2 * len(ABLATIONS))


def scores(synth: Synthesizer, paused: tuple, passage: tuple,
           rng: np.random.Generator) -> tuple:
    """Return one voice's scores, in the order of :data:`SCORES`.

    (r, r of the reversed audio's motion, KE pauses ÷ speech, on the paused sentences; then
    on the passage the interior r, the interior r of the live timing, the interior r of
    every ablation, and of every ablation with the live timing's rules.)
    """
    y, sr = paused
    matched = evaluate_follow(y, sr, synth.plan(y, sr).trajectory.positions, synth.fps)
    reversed_ = evaluate_follow(y, sr, synth.plan(y[::-1].copy(), sr).trajectory.positions,
                                synth.fps)
    y, sr = passage
    speech = to_working_rate(y, sr)
    decoded = synth.decode(speech, WORKING_SR)
    live, live_phrases = stream_utterance(synth, speech)

    def r(motion):
        return interior_correlation(speech, WORKING_SR, motion, synth.fps)

    def ablation_r(rules, name, phrases, live_chain=False):
        """Return the ablation's interior r: the mean over its draws (ABLATION_DRAWS)."""
        draws = [ablation_motion(rules, name, speech, phrases, rng, live=live_chain)
                 for _ in range(draw_count(name))]
        return float(np.nanmean([r(m) for m in draws]))

    within = [r(synth.plan(speech, WORKING_SR).trajectory.positions), r(live.positions)]
    within += [ablation_r(synth, a, decoded) for a in ABLATIONS]
    live_decoded = dataclasses.replace(decoded, segments=list(live_phrases))
    within += [ablation_r(live_rules(synth), a, live_decoded, live_chain=True)
               for a in ABLATIONS]
    return (matched['intensity_logke_r'], reversed_['intensity_logke_r'],
            matched['pause_ke_ratio'], *within, *decoded_energy_r(synth, speech))


def decoded_energy_r(synth: Synthesizer, speech: np.ndarray) -> tuple:
    """Return the decoding's energy r on speech: both streams, then the prosody labels alone.

    Before unit selection (:mod:`gesture_synth.evaluation.decoded_energy`): a negative value
    says the HSMM put its vivid classes under the quiet speech, whatever comes after.
    """
    model = synth.model
    energies = class_energies(model.pool, len(model.class_names))
    n = int(len(speech) / WORKING_SR * synth.fps)
    out = []
    for m in (model, dataclasses.replace(model, level=None)):
        decoded = Synthesizer(m).decode(speech, WORKING_SR)
        out.append(decoded_energy_correlation(speech, WORKING_SR, decoded.segments, energies,
                                              n, synth.fps))
    return tuple(out)


def models(name: str, quick: bool) -> list:
    """Return the configuration's models: one per training seed (quick: the shipped one)."""
    if quick:
        return [GestureModel.load(None)]
    overrides = CONFIGURATIONS[name][0]
    return [train([TAKE], default_settings([TAKE], **dict(overrides, seed=s)),
                  progress=False)[0] for s in range(TRAINING_SEEDS)]


def table(name: str, results: dict) -> list:
    """Markdown rows of one configuration: per voice, then all (voice, seed) pairs."""
    rows, everything = [], []
    for voice, per_seed in results.items():
        v = np.array(per_seed, dtype=float)            # [seeds, SCORES]
        everything.append(v)
        rows.append(_row(f'{name}: {voice}', v))
    rows.append(_row(f'{name}: all voices', np.concatenate(everything)))
    return rows


def ablation_table(name: str, results: dict) -> list:
    """Markdown rows: per voice (and all), the mean interior r of each motion on the passage."""
    rows, everything = [], []
    for voice, per_seed in list(results.items()) + [('all voices', None)]:
        v = (np.concatenate(everything) if per_seed is None
             else np.array(per_seed, dtype=float))
        if per_seed is not None:
            everything.append(v)
        rows.append(f'| {name}: {voice} | '
                    + ' | '.join(f'{np.nanmean(v[:, k]):.2f}' for k in range(3, DECODED.start))
                    + ' |')
    return rows


def _row(label: str, v: np.ndarray) -> str:
    r, rev, pause, inner, live = (v[:, k] for k in range(5))
    best = np.nanmax(v[:, UTTERANCE_ABLATIONS], axis=1)
    utt_beats, live_beats = beats_ablations(v)
    n = len(v)

    def ms(x):
        return f'{np.nanmean(x):.2f} ± {np.nanstd(x, ddof=1) if n > 1 else 0.0:.2f}'
    return (f'| {label} | {ms(r)} | {np.nanmin(r):.2f} | {ms(rev)} | {ms(pause)} | '
            f'{np.nanmax(pause):.2f} | {int(np.sum(r >= 0.25))}/{n} | '
            f'{int(np.sum(r - rev > 0.1))}/{n} | {int(np.sum(pause <= 0.35))}/{n} | '
            f'{ms(inner)} | {ms(live)} | {ms(best)} | '
            f'{int(utt_beats.sum())}/{n} | {int(live_beats.sum())}/{n} |')


def run(quick: bool) -> str:
    """Train, synthesize every voice, score; return the Markdown table."""
    if not quick and not (TAKE.wav.exists() and TAKE.bvh.exists()):
        return f'The ZEGGS take is not at {ZEGGS} (set GESTURE_SYNTH_ZEGGS): nothing measured.'
    voices = QUICK_VOICES if quick else tuple(PAUSED_SENTENCES)
    configs = ('new defaults',) if quick else tuple(CONFIGURATIONS)
    out = ['| configuration: voice | r | r, lowest | r, reversed audio | KE pauses ÷ speech | '
           'KE pauses ÷ speech, highest | r ≥ 0.25 | r − reversed > 0.1 | pauses ≤ 0.35 | '
           'interior r | interior r, live | interior r, best ablation | interior r > every '
           'ablation | live interior r > every ablation with the live rules |',
           '|' + '---|' * 14]
    timings, pairs, ablation_rows, seed_rows = {}, {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        audio = {v: (speech_with_pauses(folder, v), passage_speech(folder, v)) for v in voices}
        for name in configs:
            start = time.perf_counter()
            synths = [Synthesizer(m, **CONFIGURATIONS[name][1]) for m in models(name, quick)]
            results = {v: [scores(s, *audio[v], np.random.default_rng([i, j]))
                           for j, s in enumerate(synths)] for i, v in enumerate(voices)}
            timings[name] = time.perf_counter() - start
            out += table(name, results)
            ablation_rows[name] = ablation_table(name, results)
            seed_rows[name] = seed_table(name, results, synths, None if quick else TAKE.wav)
            pairs[name] = np.concatenate([np.array(v, dtype=float) for v in results.values()])
    source = ('the shipped model (synthetic speaker, no training)' if quick else
              f'models trained on the whole ZEGGS take {TAKE.wav.name}, training seeds '
              f'0–{TRAINING_SEEDS - 1}')
    out = first_line(pairs) + out
    out += ['', 'Within speech (interior r on the passages), each ablation:', '',
            '| configuration: voice | synthesis | live | '
            + ' | '.join(ABLATION_NAMES[a] for a in ABLATIONS) + ' | '
            + ' | '.join(f'live rules: {ABLATION_NAMES[a]}' for a in ABLATIONS) + ' |',
            '|' + '---|' * (3 + 2 * len(ABLATIONS))]
    for rows in ablation_rows.values():
        out += rows
    out += ['', 'Per model, what its decoding asks for before any unit is chosen '
            '(`evaluation.decoded_energy`: r of the intensity with the decoded class\'s pool '
            'energy on interior speech), on the passages (mean over the voices) and on its '
            'own training take:', '',
            '| configuration: model | interior r | decoded energy r | decoded energy r, '
            'prosody labels alone | pairs > every ablation | decoded energy r, training take '
            '| the same, prosody labels alone |', '|' + '---|' * 7]
    for rows in seed_rows.values():
        out += rows
    out += ['', f'espeak-ng voices {", ".join(voices)}: three sentences each followed by 1 s '
            f'of silence (r, pauses), and a passage of 13 sentences read as connected speech '
            f'(within speech); {source}. Seconds per configuration: '
            + ', '.join(f'{n} {t:.0f}' for n, t in timings.items()) + '.']
    return '\n'.join(out)


def seed_table(name: str, results: dict, synths: list, take_wav) -> list:
    """Markdown rows: per model (training seed), its passages' scores and its training take's.

    ``take_wav`` is the training speech (None: the shipped model, whose speech is not here).
    """
    v = np.array(list(results.values()), dtype=float)          # [voices, seeds, SCORES]
    take = load_speech(take_wav, sr=WORKING_SR)[0] if take_wav is not None else None
    rows = []
    for j, synth in enumerate(synths):
        pairs = v[:, j]
        own = decoded_energy_r(synth, take) if take is not None else (np.nan, np.nan)
        model = 'the shipped model' if take is None else f'seed {j}'
        rows.append(f'| {name}: {model} | {np.nanmean(pairs[:, 3]):.2f} | '
                    + ' | '.join(f'{np.nanmean(pairs[:, k]):.2f}'
                                 for k in range(DECODED.start, DECODED.stop))
                    + f' | {int(beats_ablations(pairs)[0].sum())}/{len(pairs)} | '
                    + ' | '.join('—' if np.isnan(x) else f'{x:.2f}' for x in own) + ' |')
    return rows


def beats_ablations(v: np.ndarray) -> tuple:
    """Return, for pairs [shape=(n, len(SCORES))], (utterance, live) beating every ablation.

    Each timing against the ablations with its own rules (the live timing's: ``live_rules``,
    its realisation of the phrases and its own decoded phrases).
    """
    def best(columns):
        abl = v[:, columns]
        return np.max(np.where(np.isfinite(abl), abl, np.inf), axis=1)
    return (np.isfinite(v[:, 3]) & (v[:, 3] > best(UTTERANCE_ABLATIONS)),
            np.isfinite(v[:, 4]) & (v[:, 4] > best(LIVE_ABLATIONS)))


def first_line(pairs: dict) -> list:
    """Return the yes/no line: does the full system beat every ablation in >= 80 % of pairs."""
    said = []
    for name, v in pairs.items():
        utt, live = beats_ablations(v)
        said.append(f'{name} {int(utt.sum())}/{len(v)} (live {int(live.sum())}/{len(v)})')
    utt, _ = beats_ablations(next(iter(pairs.values())))
    return [f'interior-speech r above every ablation in >= 80 % of (voice, seed) pairs, '
            f'{next(iter(pairs))}: {"yes" if utt.mean() >= 0.8 else "no"} — '
            + '; '.join(said), '']


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='CI smoke run (shipped model)')
    print(run(parser.parse_args().quick))
