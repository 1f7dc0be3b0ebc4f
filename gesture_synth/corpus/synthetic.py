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

"""The synthetic speaker: speech, arm motion and ground-truth gesture phrases.

The project ships a model trained on data it makes itself (the real takes may not be
redistributed). :func:`make_corpus` writes utterances of espeak-ng speech with an upper-body
BVH whose arm motion follows a known gesture process, in the shape of the paper's data and
calibrated to the measured statistics of a real speaker (:mod:`speaker_stats`; by default
the ZEGGS numbers that ship in ``data/speaker_stats_zeggs.yaml``, read when the corpus is
made):

- Gesture classes like Table 1 (rest, symmetric, left, right, asymmetric), told apart by
  which arms gesture and how: *left* / *right* raise one arm into the gesture space while
  the other hangs, *symmetric* moves both mirrored and together, *asymmetric* both with
  different postures and amplitudes, the right arm a little behind; *rest* lets both hang.
  Each phrase draws its own posture around its class's (``POSTURE_SPREAD_DEG``) and every
  beat moves the hands somewhere else, so postures vary within a class.
- The class sequence is a semi-Markov chain with a known transition matrix (zero
  diagonal), initial distribution and per-class duration pmfs on the 25 ms grid (discretised
  gamma, truncated to [min, D_max]); ``truth.json`` holds them (the HSMM's Λ = A, D, Π).
- The chain is sampled first and the speech is made to fit it, so the chain's statistics are
  the truth exactly: rest phrases are pauses (≥ 0.5 s); a run of gesture phrases between two
  rests is one sentence, spoken phrase by phrase (one clause each, with the class's loudness,
  pitch and rate, so that prosody is informative about the gesture class), the clauses
  joined by gaps under 0.1 s, so a sentence carries several gestures.
- Beats: preparation (the arm rises into the phrase's posture before the speech starts),
  strokes that end on prominent energy peaks (prosodic peaks) of the clause, each followed by
  a recovery that glides to the next beat's varied start (no holds), and retraction to the
  hanging rest in the pause after the sentence (partial when the pause is short).
- Calibration: the stroke amplitudes of each joint are scaled, per utterance, so that its
  mean speed while speaking is the real speaker's; beats are spaced so that the stroke rate
  is the real speaker's.

Same seed → byte-identical files (every espeak-ng option is set explicitly, no clock).
"""

from dataclasses import dataclass
import json
import logging
import os
import pathlib
import shutil
import subprocess
from typing import NamedTuple

import numpy as np
from scipy import signal, stats
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import gaussian_filter1d
from scipy.io import wavfile

from gesture_synth.motion.bvh import Bvh, BvhJoint, write_bvh
from gesture_synth.errors import AudioError, ParameterError
from gesture_synth.motion.labels_io import Span, write_labels_csv
from gesture_synth.timing import D_MAX_FRAMES, HOP_S, MOTION_FPS, WORKING_SR

logger = logging.getLogger(__name__)

CORPUS_FORMAT = 1
CLASS_NAMES = ('rest', 'symmetric', 'left', 'right', 'asymmetric')
#: True gesture transition matrix A (row = from, column = to; zero diagonal, eq. 13). With
#: DURATION_MEAN_S it gives the gesturing time two arms / left / right ≈ 0.66 / 0.11 / 0.23,
#: the shares of the real speaker's strokes (speaker_stats 'strokes: hands').
TRANSMAT = np.array([[0.00, 0.40, 0.12, 0.20, 0.28],
                     [0.40, 0.00, 0.12, 0.23, 0.25],
                     [0.40, 0.25, 0.00, 0.15, 0.20],
                     [0.40, 0.25, 0.10, 0.00, 0.25],
                     [0.40, 0.25, 0.12, 0.23, 0.00]])
#: True initial class distribution Π.
STARTPROB = np.array([0.6, 0.1, 0.1, 0.1, 0.1])
#: Gamma duration laws per class: mean [s], shape, shortest phrase [s].
DURATION_MEAN_S = (1.2, 2.0, 1.4, 1.8, 2.0)
DURATION_SHAPE = (4.0, 5.0, 5.0, 5.0, 5.0)
DURATION_MIN_S = (0.5, 0.75, 0.75, 0.75, 0.75)
#: Mean posture of each class in degrees, per joint (LeftArm, LeftForeArm, RightArm,
#: RightForeArm) as (Z, Y, X) rotations; arms lie along ±X at zero (T-pose), Y is up, +Z
#: is forward. Left arm: Z < 0 lowers it (-90 hangs), Y < 0 swings it forward; the right arm
#: mirrors (Z, Y, X) -> (-Z, -Y, X). Each phrase draws its posture around its class's.
POSTURES_DEG = {
    'rest': [(-85, -8, 0), (0, -12, 0), (85, 8, 0), (0, 12, 0)],
    'symmetric': [(-50, -35, 0), (0, -60, 0), (50, 35, 0), (0, 60, 0)],
    'left': [(-50, -34, 0), (0, -56, 0), (85, 8, 0), (0, 12, 0)],
    'right': [(-85, -8, 0), (0, -12, 0), (50, 34, 0), (0, 56, 0)],
    'asymmetric': [(-30, -60, 20), (0, -90, 0), (70, 12, -10), (0, 30, 0)],
}
#: Per class: stroke amplitude of the left and right arm (relative, before calibration),
#: the right arm's lag [s], and the espeak-ng amplitude, pitch offset and rate factor.
CLASS_STYLE = {
    'rest': dict(beat=(0.0, 0.0), lag=0.0, amplitude=0, pitch=0, rate=1.0),
    'symmetric': dict(beat=(1.0, 1.0), lag=0.0, amplitude=90, pitch=12, rate=0.95),
    'left': dict(beat=(1.0, 0.0), lag=0.0, amplitude=60, pitch=0, rate=1.0),
    'right': dict(beat=(0.0, 1.0), lag=0.0, amplitude=60, pitch=-4, rate=1.05),
    'asymmetric': dict(beat=(1.0, 0.5), lag=0.12, amplitude=75, pitch=6, rate=1.1),
}
#: Stroke direction of the left arm's joints per unit amplitude [deg] (Z, Y, X): the upper
#: arm lifts and swings forward, the forearm flexes, before the stroke comes down through
#: them; the right arm mirrors. Each beat varies it (STROKE_VARIATION).
STROKE_DIRECTION = np.array([[14.0, -8.0, 4.0], [0.0, -22.0, 6.0]])
STROKE_VARIATION = 0.35
#: Stroke: from its start (arm up) to its end (on the prosodic peak) [s]; the end falls
#: STROKE_END_S after the peak.
STROKE_S, STROKE_END_S = 0.28, 0.03
#: Preparation into a sentence's first phrase, retraction after its last, shift between two
#: gesture phrases [s].
PREPARATION_S, RETRACTION_S, SHIFT_S = 0.8, 1.0, 0.4
#: A sentence starts ONSET_S after its first phrase starts and ends TAIL_S before its last
#: phrase ends [s] (uniform ranges): a rest of 0.5 s is a pause of 0.55 s at least.
ONSET_S, TAIL_S = (0.02, 0.12), (0.05, 0.2)
#: Preparation and shifts are centred on their phrase boundary; retraction this much
#: before it, so that less of it falls in the pause [s].
RETRACTION_LEAN_S = 0.0
POSTURE_SPREAD_DEG = 10.0
GLIDE_DEG = 6.0
WOBBLE_DEG = 4.0
VOICES = ('en-us', 'en-gb', 'en-gb-x-rp', 'en-gb-scotland', 'en-029')
POSTURE_JITTER_DEG = 2.0
DRIFT_DEG = 2.0
#: Velocity peaks per beat (the stroke, and the recovery to the next beat's start).
PEAKS_PER_BEAT = 2.0
N_SEEDS_PER_CLASS = 3
UTTERANCE_S = (30.0, 80.0)
ESPEAK_SR = 22050

_SUBJECTS = ('the robot', 'my friend', 'the teacher', 'our little team', 'this idea',
             'the old man', 'a small child', 'the city council', 'everyone here', 'the music',
             'my grandmother', 'the river', 'a clever student', 'the evening news')
_VERBS = ('builds', 'remembers', 'carries', 'explains', 'follows', 'imagines', 'changes',
          'discovers', 'watches', 'answers', 'paints', 'describes', 'reaches', 'forgets')
_OBJECTS = ('a bright red balloon', 'the long story', 'every little detail', 'the garden',
            'a new direction', 'the morning train', 'two heavy boxes', 'the whole picture',
            'a simple question', 'the mountain road', 'our favourite song', 'the last page')
_TAILS = ('very slowly', 'in the evening', 'without any doubt', 'again and again',
          'near the river', 'before the winter', 'with great care', 'right now', 'at last',
          'for a moment', 'all day long', 'on a Sunday')
_LINKS = ('and then', 'but', 'because', 'so', 'although', 'while', 'and')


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


def duration_pmfs(*, hop_s: float = HOP_S, d_max: int = D_MAX_FRAMES) -> np.ndarray:
    """Return the true duration pmfs [shape=(n_classes, d_max)]; ``[i, d-1] = P(d frames)``.

    Each is a gamma law (DURATION_MEAN_S, DURATION_SHAPE) integrated over the frame bins
    ``[(d-½)δ, (d+½)δ)``, zero below DURATION_MIN_S, renormalised on [min, d_max].
    """
    d = np.arange(1, d_max + 1)
    out = np.zeros((len(CLASS_NAMES), d_max))
    for i, (mean, shape, dmin) in enumerate(zip(DURATION_MEAN_S, DURATION_SHAPE,
                                                DURATION_MIN_S)):
        law = stats.gamma(shape, scale=mean / shape)
        p = law.cdf((d + 0.5) * hop_s) - law.cdf((d - 0.5) * hop_s)
        p[d < int(round(dmin / hop_s))] = 0.0
        out[i] = p / p.sum()
    return out


def sample_phrases(rng: np.random.Generator, total_s: float) -> list:
    """Sample gesture phrases from the true semi-Markov chain until total_s is reached.

    Returns
    -------
    list of (class index, duration [frames of HOP_S])
        Whole phrases; their total is the first sum >= total_s (at most one phrase longer).
    """
    cdf_d = np.cumsum(duration_pmfs(), axis=1)
    cdf_a = np.cumsum(TRANSMAT, axis=1)
    state = int(np.searchsorted(np.cumsum(STARTPROB), rng.random(), side='right'))
    out, t = [], 0
    target = int(np.ceil(total_s / HOP_S))
    while t < target:
        d = int(np.searchsorted(cdf_d[state], rng.random() * cdf_d[state, -1],
                                side='right')) + 1
        out.append((state, d))
        t += d
        state = int(np.searchsorted(cdf_a[state], rng.random() * cdf_a[state, -1],
                                    side='right'))
    return out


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
    exe = _espeak_exe()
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
    _write_truth(truth, int(seed), float(minutes), len(plans), total_s, targets)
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


def load_truth(corpus_dir) -> dict:
    """Read truth.json: class names, transmat, startprob, duration_pmfs (numpy arrays)."""
    path = pathlib.Path(corpus_dir) / 'truth.json'
    try:
        truth = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError) as err:
        raise ParameterError(f'Cannot read {os.fspath(path)!r}: {err}.') from err
    if truth.get('format') != CORPUS_FORMAT:
        raise ParameterError(f'{os.fspath(path)!r} has format {truth.get("format")!r}; this '
                             f'version reads format {CORPUS_FORMAT}.')
    for key in ('transmat', 'startprob', 'duration_pmfs'):
        truth[key] = np.asarray(truth[key], dtype=float)
    truth['class_names'] = tuple(truth['class_names'])
    return truth


def add_arguments(parser) -> None:
    """Add the ``make-corpus`` options to an argparse parser."""
    parser.add_argument('-o', '--output', required=True, help='output directory')
    parser.add_argument('--minutes', type=float, default=10.0, help='least total minutes')
    parser.add_argument('--seed', type=int, default=0, help='random seed')
    parser.add_argument('--stats', default=None,
                        help='speaker statistics YAML to calibrate to (default: the shipped '
                             'ZEGGS statistics)')


def main(args) -> int:
    """Run ``gesture-synth make-corpus`` with parsed argparse arguments."""
    info = make_corpus(args.output, minutes=args.minutes, seed=args.seed, stats=args.stats)
    print(f'{info.n_utterances} utterances, {info.duration_s / 60:.1f} min in {info.out_dir}')
    return 0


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


class Targets(NamedTuple):
    """What the motion is calibrated to (from a speaker-statistics YAML)."""

    speed_deg_s: tuple
    strokes_per_s: float
    source: str


def calibration_targets(stats=None) -> Targets:
    """Return the Targets of a speaker-statistics file or dict (default: the ZEGGS file)."""
    from gesture_synth.corpus.speaker_stats import load_stats, ZEGGS_STATS
    source = os.fspath(ZEGGS_STATS if stats is None else stats)
    st = stats if isinstance(stats, dict) else load_stats(stats)
    if isinstance(stats, dict):
        source = 'dict'
    try:
        speed = tuple(float(v) for v in st['speed']['mean_per_joint_deg_s'])
        rate = float(st['strokes']['per_second_speaking'])
    except (KeyError, TypeError, ValueError) as err:
        raise ParameterError(f'Speaker statistics {source!r} lack speed or strokes: '
                             f'{err}.') from err
    if len(speed) != 4 or min(speed) <= 0 or not rate > 0:
        raise ParameterError(f'Speaker statistics {source!r} need four positive joint speeds '
                             f'and a positive stroke rate; got {speed}, {rate}.')
    return Targets(speed, rate, os.path.basename(source))


def _write_utterance(exe: str, rng, phrases: list, seeds: list, files: UtteranceFiles,
                     targets: Targets) -> None:
    bounds = np.concatenate([[0], np.cumsum([d for _, d in phrases])]) * HOP_S
    spans = [Span(CLASS_NAMES[c], bounds[k], bounds[k + 1])
             for k, (c, _) in enumerate(phrases)]
    n_samples = int(round(bounds[-1] * WORKING_SR))
    audio = rng.normal(0.0, 2.0, n_samples)  # a faint noise floor, never digital silence
    voice = VOICES[int(rng.integers(len(VOICES)))]
    base_rate = float(rng.uniform(140, 185))
    base_pitch = float(rng.uniform(35, 65))
    clauses, candidates = [], []
    for run in _sentences(spans):
        for j, k in enumerate(run):
            span, style = spans[k], CLASS_STYLE[spans[k].label]
            first, last = j == 0, j == len(run) - 1
            onset = float(rng.uniform(*ONSET_S) if first else rng.uniform(0.0, 0.03))
            tail = float(rng.uniform(*TAIL_S) if last else rng.uniform(0.02, 0.05))
            avail = (span.end_s - span.start_s) - onset - tail
            if avail < 0.25:
                continue
            rate = base_rate * style['rate'] * float(rng.uniform(0.95, 1.05))
            pitch = int(np.clip(round(base_pitch + style['pitch'] + rng.uniform(-4, 4)), 0, 99))
            n_words = max(1, int(round(avail * rate / 60.0 * 0.9)))
            speech = _speak_fit(exe, _clause(rng, n_words, first=first, last=last), avail,
                                voice=voice, rate=rate, pitch=pitch,
                                amplitude=style['amplitude'])
            t0 = span.start_s + onset
            i0 = int(round(t0 * WORKING_SR))
            audio[i0:i0 + len(speech)] += speech
            clauses.append((t0, t0 + len(speech) / WORKING_SR))
            candidates += [(k, t0 + p) for p in _prosodic_peaks(speech)]
    beats = _pick_beats(rng, spans, candidates, PEAKS_PER_BEAT / targets.strokes_per_s)
    pcm = np.clip(np.round(audio), -32768, 32767).astype(np.int16)
    wavfile.write(files.wav, WORKING_SR, pcm)
    bvh = _motion_bvh(rng, spans, beats, clauses, n_samples / WORKING_SR, targets)
    write_bvh(bvh, files.bvh, precision=4)
    write_labels_csv(files.labels, spans)
    write_labels_csv(files.seeds, seeds)


def _sentences(spans: list) -> list:
    """Return the runs of consecutive gesture (non-rest) span indices: one sentence each."""
    runs, cur = [], []
    for k, s in enumerate(spans):
        if s.label == 'rest':
            if cur:
                runs.append(cur)
            cur = []
        else:
            cur.append(k)
    return runs + ([cur] if cur else [])


def _pick_beats(rng, spans: list, candidates: list, mean_gap_s: float) -> list:
    """Choose beats among the prosodic peaks: (span index, time) at least a gap apart.

    A beat's stroke must start inside its phrase, after PREPARATION_S when the phrase
    follows a rest; gaps are drawn uniformly in [0.6, 1.4] × mean_gap_s.
    """
    out, last = [], -np.inf
    gap = mean_gap_s * float(rng.uniform(0.6, 1.4))
    for k, t in candidates:
        span = spans[k]
        lead = PREPARATION_S if k == 0 or spans[k - 1].label == 'rest' else STROKE_S
        if t - lead < span.start_s or t + STROKE_END_S + 0.1 > span.end_s or t < last + gap:
            continue
        out.append((k, float(t)))
        last = t
        gap = mean_gap_s * float(rng.uniform(0.6, 1.4))
    return out


def _clause(rng, n_words: int, *, first: bool, last: bool) -> str:
    text = _sentence(rng, n_words)[:-1]
    if not first:
        text = text[0].lower() + text[1:]
    return text + ('.' if last else ',')


def _sentence(rng, n_words: int) -> str:
    words = []
    while len(words) < n_words:
        if words:
            words += str(rng.choice(_LINKS)).split()
        clause = [rng.choice(_SUBJECTS), rng.choice(_VERBS), rng.choice(_OBJECTS)]
        if rng.random() < 0.5:
            clause.append(rng.choice(_TAILS))
        words += ' '.join(map(str, clause)).split()
    return ' '.join(words[:n_words]).capitalize() + '.'


def _espeak_exe() -> str:
    exe = shutil.which('espeak-ng')
    if exe is None:
        raise AudioError('espeak-ng is not installed, and the synthetic corpus speaks with '
                         'it: install it (Debian/Ubuntu: `sudo apt-get install espeak-ng`; '
                         'macOS: `brew install espeak-ng`) and try again.')
    return exe


def _espeak(exe: str, text: str, *, voice: str, rate: float, pitch: int,
            amplitude: int) -> np.ndarray:
    """Speak text; return float samples at WORKING_SR (int16 scale), silences trimmed."""
    cmd = [exe, '-v', voice, '-s', str(int(round(rate))), '-p', str(pitch), '-a',
           str(int(amplitude)), '-g', '0', '-k', '0', '--stdout', text]
    try:
        res = subprocess.run(cmd, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as err:
        msg = getattr(err, 'stderr', b'') or b''
        raise AudioError(f'espeak-ng failed ({" ".join(cmd[:-1])}): '
                         f'{msg.decode(errors="replace").strip() or err}.') from err
    raw = res.stdout
    if len(raw) < 44 or raw[:4] != b'RIFF' or raw[36:40] != b'data':
        raise AudioError('espeak-ng did not write a WAV stream to --stdout.')
    sr = int.from_bytes(raw[24:28], 'little')
    x = np.frombuffer(raw[44:44 + (len(raw) - 44) // 2 * 2], dtype='<i2').astype(float)
    loud = np.flatnonzero(np.abs(x) > 200)
    if len(loud) == 0:
        return np.zeros(0)
    x = x[max(loud[0] - 40, 0):loud[-1] + 40]
    if sr != WORKING_SR:
        g = np.gcd(WORKING_SR, sr)
        x = signal.resample_poly(x, WORKING_SR // g, sr // g)
    return x


def _speak_fit(exe: str, text: str, avail_s: float, *, voice, rate, pitch,
               amplitude) -> np.ndarray:
    """Speak text so that it lasts at most avail_s: re-speak faster once, then cut."""
    x = _espeak(exe, text, voice=voice, rate=rate, pitch=pitch, amplitude=amplitude)
    n_max = int(avail_s * WORKING_SR)
    if len(x) > n_max:
        faster = min(rate * len(x) / n_max * 1.05, 450.0)
        x = _espeak(exe, text, voice=voice, rate=faster, pitch=pitch, amplitude=amplitude)
    if len(x) > n_max:
        x = x[:n_max].copy()
        fade = min(480, n_max)
        x[n_max - fade:] *= np.linspace(1.0, 0.0, fade)
    return x


def _prosodic_peaks(x: np.ndarray) -> np.ndarray:
    """Return the times [s] of the energy peaks of speech x (syllable nuclei: beats land there)."""
    hop, win = WORKING_SR // 100, WORKING_SR // 40
    if len(x) < win:
        return np.zeros(0)
    frames = np.lib.stride_tricks.sliding_window_view(x, win)[::hop]
    db = 10 * np.log10(np.mean(frames ** 2, axis=1) + 1e-3)
    db = np.convolve(db, np.ones(5) / 5, mode='same')
    peaks, _ = signal.find_peaks(db, height=db.max() - 15, prominence=4, distance=25)
    return (peaks * hop + win / 2) / WORKING_SR


# --- motion ---------------------------------------------------------------------------

_HEAD_NOD_DEG = 3.0
_NOD_WIDTH_S = 0.08
_MIRROR = np.array([-1.0, -1.0, 1.0])  # left-arm (Z, Y, X) -> right arm
_SOFT_GAP_S = 0.35


def skeleton() -> list:
    """Return the joints of the upper-body skeleton of the corpus; offsets in cm."""
    rot = ('Zrotation', 'Yrotation', 'Xrotation')
    spec = [('Hips', -1, (0, 0, 0), None), ('Spine', 0, (0, 10, 0), None),
            ('Spine1', 1, (0, 15, 0), None), ('Neck', 2, (0, 20, 0), None),
            ('Head', 3, (0, 8, 0), (0, 15, 0))]
    for side, sgn in (('Left', 1), ('Right', -1)):
        base = len(spec)
        spec += [(f'{side}Shoulder', 2, (3 * sgn, 17, 0), None),
                 (f'{side}Arm', base, (12 * sgn, 0, 0), None),
                 (f'{side}ForeArm', base + 1, (28 * sgn, 0, 0), None),
                 (f'{side}Hand', base + 2, (25 * sgn, 0, 0), (15 * sgn, 0, 0))]
    joints = []
    for name, parent, off, end in spec:
        ch = (('Xposition', 'Yposition', 'Zposition') + rot) if parent < 0 else rot
        joints.append(BvhJoint(name, parent, np.array(off, dtype=float), ch,
                               None if end is None else np.array(end, dtype=float)))
    return joints


def _motion_bvh(rng, spans: list, beats: list, clauses: list, duration_s: float,
                targets: Targets) -> Bvh:
    n = int(round(duration_s * MOTION_FPS))
    t = np.arange(n) / MOTION_FPS
    arms = _arm_angles(rng, spans, beats, clauses, t, targets)  # (n, 12) degrees
    joints = skeleton()
    frames = np.zeros((n, 6 + 3 * (len(joints) - 1)))
    frames[:, 1] = 95.0
    frames[:, 3:] = _drift(rng, t, frames.shape[1] - 3, DRIFT_DEG * 0.5)
    col = {j.name: 6 + 3 * (k - 1) for k, j in enumerate(joints) if k > 0}
    for k, name in enumerate(('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')):
        frames[:, col[name]:col[name] + 3] = arms[:, 3 * k:3 * k + 3]
    for _, tb in beats:  # a small head nod with every beat
        frames[:, col['Head'] + 2] += _HEAD_NOD_DEG * np.exp(-((t - tb) / _NOD_WIDTH_S) ** 2)
    return Bvh(joints, 1.0 / MOTION_FPS, frames)


def _arm_angles(rng, spans: list, beats: list, clauses: list, t: np.ndarray,
                targets: Targets) -> np.ndarray:
    """Return arm angles [shape=(n, 12), deg]: postures + calibrated strokes + drift."""
    speaking, inside = np.zeros(len(t), dtype=bool), np.zeros(len(t), dtype=bool)
    for t0, t1 in clauses:
        speaking[(t >= t0 - 0.15) & (t < t1 + 0.15)] = True  # joined across short gaps
    for a, b in _true_runs(speaking):  # the sentences, 0.25 s in from either end
        inside[a + int(0.25 * MOTION_FPS):b - int(0.25 * MOTION_FPS)] = True
    wobble = _wobble(rng, spans, t, inside, np.asarray(targets.speed_deg_s))
    base = _posture_track(rng, spans, t) + _drift(rng, t, 12, DRIFT_DEG) + wobble
    strokes = np.concatenate([_stroke_track(rng, spans, beats, t, arm) for arm in (0, 1)],
                             axis=1)
    gain = np.ones(4)
    if speaking.sum() > 2 and np.any(strokes):
        target = np.asarray(targets.speed_deg_s)
        for _ in range(4):  # fixed point: the mean speed grows about linearly with gain
            pose = base + strokes * np.repeat(gain, 3)
            speed = np.linalg.norm(np.gradient(pose.reshape(len(t), 4, 3), 1 / MOTION_FPS,
                                               axis=0), axis=2)[speaking].mean(axis=0)
            gain = np.clip(gain * target / np.maximum(speed, 1e-6), 0.2, 5.0)
    return base + strokes * np.repeat(gain, 3)


def _true_runs(mask: np.ndarray) -> list:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _phrase_posture(rng, label: str) -> np.ndarray:
    """Draw one phrase's posture [shape=(12,), deg] around its class's."""
    pose = np.array(POSTURES_DEG[label], dtype=float)
    jitter = rng.normal(0.0, POSTURE_JITTER_DEG, pose.shape)
    spread = rng.uniform(-POSTURE_SPREAD_DEG, POSTURE_SPREAD_DEG, (2, 3))
    spread[:, 2] *= 0.5
    spread[1, 0] = 0.0
    amp_l, amp_r = CLASS_STYLE[label]['beat']
    if amp_l:
        pose[:2] += spread
    if amp_r:
        other = (spread if label == 'symmetric' else
                 rng.uniform(-POSTURE_SPREAD_DEG, POSTURE_SPREAD_DEG, (2, 3)))
        pose[2:] += other * _MIRROR
    return np.ravel(pose + jitter)


def _posture_track(rng, spans: list, t: np.ndarray) -> np.ndarray:
    """Postures blended at the phrase changes: preparation, shift, retraction (min-jerk)."""
    targets = np.array([_phrase_posture(rng, s.label) for s in spans])
    pose = np.tile(targets[0], (len(t), 1))
    for k in range(1, len(spans)):
        b = spans[k].start_s
        if spans[k].label == 'rest':  # starts while the last words are spoken
            dur, mid = RETRACTION_S * float(rng.uniform(0.85, 1.15)), b - RETRACTION_LEAN_S
        elif spans[k - 1].label == 'rest':
            dur, mid = PREPARATION_S, b
        else:
            dur, mid = SHIFT_S, b
        start = mid - dur / 2
        u = np.clip((t - start) / dur, 0.0, 1.0)
        pose += (u ** 3 * (10 - 15 * u + 6 * u ** 2))[:, None] * (targets[k] - targets[k - 1])
    return pose


def _stroke_track(rng, spans: list, beats: list, t: np.ndarray, arm: int) -> np.ndarray:
    """Return one arm's strokes [shape=(n, 6), deg] relative to the posture (PCHIP keys).

    Per beat: the arm is up (+direction) STROKE_S before the beat and comes down through
    the posture to -direction just after it; it then glides to the next beat's start, so
    it never holds. Zero at the phrase boundaries (those at least _SOFT_GAP_S from a stroke
    key, so that no stroke is cut short) and so all through rests.
    """
    keys, soft = {}, {}
    by_span = {}
    for k, tb in beats:
        by_span.setdefault(k, []).append(tb)
    for k, span in enumerate(spans):
        soft[round(span.start_s, 6)] = soft[round(span.end_s, 6)] = np.zeros(6)
        style = CLASS_STYLE[span.label]
        amp = style['beat'][arm]
        if not amp:
            continue
        lag = style['lag'] if arm == 1 else 0.0
        sign = np.ones(3) if arm == 0 else _MIRROR
        if not by_span.get(k):  # no beat: one slow glide through the phrase
            mid = 0.5 * (span.start_s + span.end_s)
            keys[round(mid, 6)] = np.ravel(rng.normal(0.0, GLIDE_DEG, (2, 3)) * sign)
        for tb in by_span.get(k, []):
            a = amp * float(rng.uniform(0.6, 1.3))
            d = STROKE_DIRECTION * (1.0 + rng.normal(0.0, STROKE_VARIATION, (2, 3)))
            glide = rng.normal(0.0, GLIDE_DEG, (2, 3))
            down = float(rng.uniform(0.5, 0.9))
            keys[round(tb + lag - STROKE_S, 6)] = np.ravel((a * d + glide) * sign)
            keys[round(tb + lag + STROKE_END_S, 6)] = np.ravel((glide - down * a * d) * sign)
    hard = np.array(sorted(keys))
    for ts, v in soft.items():  # phrase boundaries are zero unless a stroke is near
        if not len(hard) or np.min(np.abs(hard - ts)) >= _SOFT_GAP_S:
            keys[ts] = v
    times = np.array(sorted(keys))
    values = np.array([keys[k] for k in times])
    keep = np.concatenate([[True], np.diff(times) > 0.5 / MOTION_FPS])
    curve = PchipInterpolator(times[keep], values[keep], axis=0, extrapolate=False)(t)
    return np.nan_to_num(curve)


def _wobble(rng, spans: list, t: np.ndarray, speaking: np.ndarray,
            speed_deg_s: np.ndarray) -> np.ndarray:
    """Return the small quick motion of a gesturing arm while it speaks [shape=(n, 12), deg].

    Four random sinusoids of 1.5–3.5 Hz per channel, WOBBLE_DEG in all for a joint whose
    target speed is 100°/s (in proportion otherwise), faded in and out (σ = 0.1 s) inside
    the sentences (``speaking``), in the phrases in which the arm gestures: the fine
    movement that gives a real arm its speed and acceleration between strokes without
    widening its range, and none of it in the pauses.
    """
    active = np.zeros((len(t), 2))
    for span in spans:
        on = (t >= span.start_s) & (t < span.end_s) & speaking
        for arm in (0, 1):
            active[on, arm] = float(CLASS_STYLE[span.label]['beat'][arm] > 0)
    active = gaussian_filter1d(active, 0.1 * MOTION_FPS, axis=0, mode='nearest')
    f = rng.uniform(1.5, 3.5, (4, 12))
    ph = rng.uniform(0, 2 * np.pi, (4, 12))
    w = 0.5 * WOBBLE_DEG * np.sin(2 * np.pi * f[None] * t[:, None, None] + ph[None]).sum(axis=1)
    return w * np.repeat(active, 6, axis=1) * np.repeat(speed_deg_s / 100.0, 3)


def _drift(rng, t: np.ndarray, m: int, amp_deg: float) -> np.ndarray:
    """Return a slow smooth wander: three random sinusoids (0.05–0.4 Hz) per channel [deg]."""
    f = rng.uniform(0.05, 0.4, (3, m))
    ph = rng.uniform(0, 2 * np.pi, (3, m))
    return amp_deg * np.sin(2 * np.pi * f[None] * t[:, None, None] + ph[None]).sum(axis=1)


def _write_truth(path: pathlib.Path, seed: int, minutes: float, n_utt: int,
                 total_s: float, targets: Targets) -> None:
    truth = {
        'format': CORPUS_FORMAT,
        'class_names': list(CLASS_NAMES),
        'transmat': TRANSMAT.tolist(),
        'startprob': STARTPROB.tolist(),
        'hop_s': HOP_S,
        'd_max_frames': D_MAX_FRAMES,
        'duration_pmfs': np.round(duration_pmfs(), 12).tolist(),
        'duration_pmf_index': 'duration_pmfs[i][d-1] = P(phrase of class i lasts d frames)',
        'seed': seed,
        'minutes': minutes,
        'n_utterances': n_utt,
        'duration_s': round(total_s, 6),
        'generator': {
            'duration_mean_s': list(DURATION_MEAN_S), 'duration_shape': list(DURATION_SHAPE),
            'duration_min_s': list(DURATION_MIN_S), 'duration_law': 'discretised gamma',
            'postures_deg': {k: [list(j) for j in v] for k, v in POSTURES_DEG.items()},
            'posture_joints': ['LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm'],
            'posture_axes': 'ZYX', 'class_style': CLASS_STYLE, 'voices': list(VOICES),
            'posture_spread_deg': POSTURE_SPREAD_DEG, 'posture_jitter_deg': POSTURE_JITTER_DEG,
            'stroke_direction_deg': STROKE_DIRECTION.tolist(),
            'stroke_variation': STROKE_VARIATION, 'stroke_s': STROKE_S,
            'stroke_end_s': STROKE_END_S, 'preparation_s': PREPARATION_S,
            'retraction_s': RETRACTION_S, 'shift_s': SHIFT_S,
            'retraction_lean_s': RETRACTION_LEAN_S,
            'onset_s': list(ONSET_S), 'tail_s': list(TAIL_S), 'glide_deg': GLIDE_DEG,
            'wobble_deg': WOBBLE_DEG,
            'drift_deg': DRIFT_DEG, 'peaks_per_beat': PEAKS_PER_BEAT,
            'n_seeds_per_class': N_SEEDS_PER_CLASS, 'utterance_s': list(UTTERANCE_S),
            'motion_fps': MOTION_FPS, 'sample_rate': WORKING_SR,
            'calibration': targets._asdict(),
        },
    }
    path.write_text(json.dumps(truth, indent=1) + '\n', encoding='utf-8')
