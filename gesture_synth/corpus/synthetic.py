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

"""The synthetic speaker's corpus: utterances of speech, arm motion and true phrases.

The project ships a model trained on data it makes itself (the real takes may not be
redistributed). :func:`make_corpus` writes utterances of espeak-ng speech with an upper-body
BVH whose arm motion follows a known gesture process, in the shape of the paper's data and
calibrated to the measured statistics of a real speaker (:mod:`speaker_stats`; by default
the ZEGGS numbers that ship in ``data/speaker_stats_zeggs.yaml``, read when the corpus is
made). Per utterance it samples the phrases of the true chain
(:mod:`gesture_synth.corpus.gesture_process`), speaks them
(:mod:`gesture_synth.corpus.synthetic_speech`), picks beats on the speech's prosodic peaks
and moves the arms (:mod:`gesture_synth.corpus.synthetic_motion`); ``truth.json``
(:mod:`gesture_synth.corpus.truth`) records what made it.

Same seed → byte-identical files (every espeak-ng option is set explicitly, no clock).
"""

from dataclasses import dataclass
import logging
import os
import pathlib
from typing import NamedTuple

import numpy as np
from scipy.io import wavfile

from gesture_synth.corpus.gesture_process import CLASS_NAMES, sample_phrases
from gesture_synth.corpus.synthetic_motion import (calibration_targets, motion_bvh,
                                                   PEAKS_PER_BEAT, pick_beats, Targets)
from gesture_synth.corpus.synthetic_speech import espeak_exe, speak_utterance
from gesture_synth.corpus.truth import load_truth, write_truth
from gesture_synth.errors import ParameterError
from gesture_synth.motion.bvh import write_bvh
from gesture_synth.motion.labels_io import Span, write_labels_csv
from gesture_synth.timing import HOP_S, WORKING_SR

logger = logging.getLogger(__name__)

#: ``load_truth`` is read from here by the tests and benchmarks that make a corpus.
__all__ = ['CorpusInfo', 'load_corpus', 'load_truth', 'make_corpus', 'N_SEEDS_PER_CLASS',
           'UTTERANCE_S', 'UtteranceFiles']

#: Seed phrases per class (labelled spans for the semi-supervised clustering).
N_SEEDS_PER_CLASS = 3
#: Range of an utterance's duration [s].
UTTERANCE_S = (30.0, 80.0)


class UtteranceFiles(NamedTuple):
    """Paths of one utterance of a corpus."""

    wav: pathlib.Path
    bvh: pathlib.Path
    labels: pathlib.Path
    seeds: pathlib.Path


@dataclass
class CorpusInfo:
    """What :func:`make_corpus` wrote."""

    out_dir: pathlib.Path
    utterances: list
    duration_s: float
    class_names: tuple
    truth: pathlib.Path

    @property
    def n_utterances(self) -> int:
        """Number of utterances."""
        return len(self.utterances)


def make_corpus(out_dir, *, minutes: float = 10.0, seed: int = 0, progress: bool = True,
                stats=None) -> CorpusInfo:
    """Write a synthetic corpus of at least ``minutes`` minutes to out_dir.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Output directory (created if needed; existing corpus files are overwritten).
    minutes : float
        Least total duration [min]; utterances are 30–90 s long.
    seed : int
        Seed of every random choice: the same seed writes byte-identical files.
    progress : bool
        Show a tqdm progress bar over the utterances.
    stats : str, os.PathLike or dict, optional
        The real speaker's statistics to calibrate the motion to (a ``measure-speaker``
        YAML or its dict); default the shipped ZEGGS statistics.

    Returns
    -------
    CorpusInfo
        The paths written: per utterance ``utt_NNN.wav`` (16 kHz mono), ``utt_NNN.bvh``
        (30 fps), ``utt_NNN.labels.csv`` (true phrases), ``utt_NNN.seeds.csv`` (the first
        N_SEEDS_PER_CLASS phrases of each class in the corpus, for semi-supervised
        clustering), and ``truth.json``.

    Raises
    ------
    AudioError
        If espeak-ng is not installed or fails.
    """
    if not (np.isfinite(minutes) and minutes > 0):
        raise ParameterError(f'minutes={minutes!r} must be positive, e.g. 10.')
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f'seed={seed!r} must be a non-negative integer.')
    exe = espeak_exe()
    targets = calibration_targets(stats)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plans = _plan_utterances(int(seed), float(minutes))
    seeds = _seed_spans(plans)
    utts = []
    bar = _progress(plans, progress)
    for i, phrases in enumerate(bar):
        rng = np.random.default_rng([int(seed), i, 1])
        files = UtteranceFiles(*(out / f'utt_{i:03d}.{ext}'
                                 for ext in ('wav', 'bvh', 'labels.csv', 'seeds.csv')))
        _write_utterance(exe, rng, phrases, seeds.get(i, []), files, targets)
        utts.append(files)
    truth = out / 'truth.json'
    total_s = float(sum(d for p in plans for _, d in p) * HOP_S)
    write_truth(truth, int(seed), float(minutes), len(plans), total_s, targets,
                n_seeds_per_class=N_SEEDS_PER_CLASS, utterance_s=UTTERANCE_S)
    logger.info('wrote %d utterances (%.1f s) to %s', len(plans), total_s, out)
    return CorpusInfo(out, utts, total_s, CLASS_NAMES, truth)


def load_corpus(corpus_dir) -> list:
    """Return the UtteranceFiles of a corpus directory, in utterance order."""
    d = pathlib.Path(corpus_dir)
    wavs = sorted(d.glob('utt_*.wav'))
    if not wavs:
        raise ParameterError(f'{os.fspath(d)!r} holds no utt_NNN.wav files; make one with '
                             '`gesture-synth make-corpus -o DIR`.')
    out = []
    for w in wavs:
        stem = w.name[:-len('.wav')]
        f = UtteranceFiles(w, d / f'{stem}.bvh', d / f'{stem}.labels.csv',
                           d / f'{stem}.seeds.csv')
        missing = [p.name for p in f if not p.exists()]
        if missing:
            raise ParameterError(f'Corpus {os.fspath(d)!r} lacks {missing} for {w.name}.')
        out.append(f)
    return out


# --- planning -------------------------------------------------------------------------


def _plan_utterances(seed: int, minutes: float) -> list:
    plans, total = [], 0.0
    while total < minutes * 60.0:
        rng = np.random.default_rng([seed, len(plans), 0])
        target = rng.uniform(*UTTERANCE_S)
        target = min(target, max(UTTERANCE_S[0], minutes * 60.0 - total))
        plans.append(sample_phrases(rng, target))
        total += sum(d for _, d in plans[-1]) * HOP_S
    return plans


def _seed_spans(plans: list) -> dict:
    """Pick the first N_SEEDS_PER_CLASS phrases of each class, grouped by utterance.

    Neither a phrase that opens its utterance nor one that follows a picked phrase is
    picked: the semi-supervised clustering pins seed frames to their class, and two pinned
    classes meeting at one exact frame (or a pinned class at frame 0) leave the scaled
    forward-backward almost no path, whose tiny scale factors overflow its backward pass.
    """
    count = np.zeros(len(CLASS_NAMES), dtype=int)
    out = {}
    for i, phrases in enumerate(plans):
        t, picked = 0, True
        for c, d in phrases:
            picked = not picked and count[c] < N_SEEDS_PER_CLASS
            if picked:
                count[c] += 1
                out.setdefault(i, []).append(Span(CLASS_NAMES[c], t * HOP_S, (t + d) * HOP_S))
            t += d
    return out


def _progress(items, enabled: bool):
    if not enabled:
        return items
    from tqdm import tqdm
    return tqdm(items, desc='utterances', unit='utt')


# --- one utterance --------------------------------------------------------------------


def _write_utterance(exe: str, rng, phrases: list, seeds: list, files: UtteranceFiles,
                     targets: Targets) -> None:
    """Write one utterance: speech, then beats on its peaks, then the motion, labels, seeds."""
    bounds = np.concatenate([[0], np.cumsum([d for _, d in phrases])]) * HOP_S
    spans = [Span(CLASS_NAMES[c], bounds[k], bounds[k + 1])
             for k, (c, _) in enumerate(phrases)]
    audio, clauses, candidates = speak_utterance(exe, rng, spans)
    n_samples = len(audio)
    beats = pick_beats(rng, spans, candidates, PEAKS_PER_BEAT / targets.strokes_per_s)
    pcm = np.clip(np.round(audio), -32768, 32767).astype(np.int16)
    wavfile.write(files.wav, WORKING_SR, pcm)
    bvh = motion_bvh(rng, spans, beats, clauses, n_samples / WORKING_SR, targets)
    write_bvh(bvh, files.bvh, precision=4)
    write_labels_csv(files.labels, spans)
    write_labels_csv(files.seeds, seeds)
