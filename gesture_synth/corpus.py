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
BVH whose arm motion follows a known gesture process, in the shape of the paper's data:

- Gesture classes like Table 1 (rest, symmetric, left, right, asymmetric), each a posture
  region of the four arm joints (tens of degrees apart, so that eq. 6–7 features separate
  them) plus beats: short down-up strokes placed on the energy peaks (prosodic peaks) of the
  speech inside the phrase.
- The class sequence is a semi-Markov chain with a known transition matrix (zero
  diagonal), initial distribution and per-class duration pmfs on the 25 ms grid (discretised
  gamma, truncated to [min, D_max]); ``truth.json`` holds them (the HSMM's Λ = A, D, Π).
- The chain is sampled first and the speech is made to fit it, so the chain's statistics are
  the truth exactly: rest phrases are pauses; every other phrase is one espeak-ng sentence
  started shortly after the phrase onset and ending before its end (re-spoken faster if it
  would not fit), with a class-dependent loudness, pitch and rate, so that prosody is
  informative about the gesture class.
- Transitions blend the postures over 0.3 s (minimum-jerk), so the motion is continuous.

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
from scipy.io import wavfile

from .bvh import Bvh, BvhJoint, write_bvh
from .errors import AudioError, ParameterError
from .labels_io import Span, write_labels_csv
from .timing import D_MAX_FRAMES, HOP_S, MOTION_FPS, WORKING_SR

logger = logging.getLogger(__name__)

CORPUS_FORMAT = 1
CLASS_NAMES = ('rest', 'symmetric', 'left', 'right', 'asymmetric')
#: True gesture transition matrix A (row = from, column = to; zero diagonal, eq. 13).
TRANSMAT = np.array([[0.00, 0.35, 0.20, 0.20, 0.25],
                     [0.50, 0.00, 0.15, 0.15, 0.20],
                     [0.50, 0.20, 0.00, 0.15, 0.15],
                     [0.50, 0.20, 0.15, 0.00, 0.15],
                     [0.50, 0.20, 0.15, 0.15, 0.00]])
#: True initial class distribution Π.
STARTPROB = np.array([0.6, 0.1, 0.1, 0.1, 0.1])
#: Gamma duration laws per class: mean [s], shape, shortest phrase [s].
DURATION_MEAN_S = (2.5, 2.0, 1.5, 1.5, 2.0)
DURATION_SHAPE = (6.0, 5.0, 5.0, 5.0, 5.0)
DURATION_MIN_S = (0.5, 0.75, 0.75, 0.75, 0.75)
#: Posture of each class in degrees, per joint (LeftArm, LeftForeArm, RightArm,
#: RightForeArm) as (Z, Y, X) rotations; arms lie along ±X at zero (T-pose), Y is up, +Z
#: is forward. Left arm: Z < 0 lowers it, Y < 0 swings it forward; the right arm mirrors.
POSTURES_DEG = {
    'rest': [(-80, -10, 0), (0, -15, 0), (80, 10, 0), (0, 15, 0)],
    'symmetric': [(-50, -35, 0), (0, -55, 0), (50, 35, 0), (0, 55, 0)],
    'left': [(-40, -50, 0), (0, -75, 0), (80, 10, 0), (0, 15, 0)],
    'right': [(-80, -10, 0), (0, -15, 0), (40, 50, 0), (0, 75, 0)],
    'asymmetric': [(-30, -60, 20), (0, -90, 0), (55, 20, -10), (0, 35, 0)],
}
#: Per class: beat amplitude of the left and right arm [deg], espeak-ng amplitude, pitch
#: offset and rate factor of the speech.
CLASS_STYLE = {
    'rest': dict(beat=(0.0, 0.0), amplitude=0, pitch=0, rate=1.0),
    'symmetric': dict(beat=(12.0, 12.0), amplitude=90, pitch=12, rate=0.95),
    'left': dict(beat=(10.0, 0.0), amplitude=60, pitch=0, rate=1.0),
    'right': dict(beat=(0.0, 10.0), amplitude=60, pitch=-4, rate=1.05),
    'asymmetric': dict(beat=(12.0, 6.0), amplitude=75, pitch=6, rate=1.1),
}
VOICES = ('en-us', 'en-gb', 'en-gb-x-rp', 'en-gb-scotland', 'en-029')
BLEND_S = 0.3
POSTURE_JITTER_DEG = 3.0
DRIFT_DEG = 1.0
BEAT_WIDTH_S = 0.06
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


def make_corpus(out_dir, *, minutes: float = 10.0, seed: int = 0,
                progress: bool = True) -> CorpusInfo:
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
        _write_utterance(exe, rng, phrases, seeds.get(i, []), files)
        utts.append(files)
    truth = out / 'truth.json'
    total_s = float(sum(d for p in plans for _, d in p) * HOP_S)
    _write_truth(truth, int(seed), float(minutes), len(plans), total_s)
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


def main(args) -> int:
    """Run ``gesture-synth make-corpus`` with parsed argparse arguments."""
    info = make_corpus(args.output, minutes=args.minutes, seed=args.seed)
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
    """Pick the first N_SEEDS_PER_CLASS phrases of each class, grouped by utterance."""
    count = np.zeros(len(CLASS_NAMES), dtype=int)
    out = {}
    for i, phrases in enumerate(plans):
        t = 0
        for c, d in phrases:
            if count[c] < N_SEEDS_PER_CLASS:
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


def _write_utterance(exe: str, rng, phrases: list, seeds: list,
                     files: UtteranceFiles) -> None:
    bounds = np.concatenate([[0], np.cumsum([d for _, d in phrases])]) * HOP_S
    spans = [Span(CLASS_NAMES[c], bounds[k], bounds[k + 1])
             for k, (c, _) in enumerate(phrases)]
    n_samples = int(round(bounds[-1] * WORKING_SR))
    audio = rng.normal(0.0, 2.0, n_samples)  # a faint noise floor, never digital silence
    voice = VOICES[int(rng.integers(len(VOICES)))]
    base_rate = float(rng.uniform(140, 185))
    base_pitch = float(rng.uniform(35, 65))
    beats = []
    for span in spans:
        if span.label == 'rest':
            continue
        style = CLASS_STYLE[span.label]
        onset = float(rng.uniform(0.05, 0.2))
        avail = (span.end_s - span.start_s) - onset - float(rng.uniform(0.15, 0.35))
        if avail < 0.25:
            continue
        rate = base_rate * style['rate'] * float(rng.uniform(0.95, 1.05))
        pitch = int(np.clip(round(base_pitch + style['pitch'] + rng.uniform(-4, 4)), 0, 99))
        n_words = max(1, int(round(avail * rate / 60.0 * 0.9)))
        speech = _speak_fit(exe, _sentence(rng, n_words), avail, voice=voice, rate=rate,
                            pitch=pitch, amplitude=style['amplitude'])
        i0 = int(round((span.start_s + onset) * WORKING_SR))
        audio[i0:i0 + len(speech)] += speech
        beats += [(span.label, t) for t in span.start_s + onset + _prosodic_peaks(speech)]
    pcm = np.clip(np.round(audio), -32768, 32767).astype(np.int16)
    wavfile.write(files.wav, WORKING_SR, pcm)
    write_bvh(_motion_bvh(rng, spans, beats, n_samples / WORKING_SR), files.bvh, precision=4)
    write_labels_csv(files.labels, spans)
    write_labels_csv(files.seeds, seeds)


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


def _motion_bvh(rng, spans: list, beats: list, duration_s: float) -> Bvh:
    n = int(round(duration_s * MOTION_FPS))
    t = np.arange(n) / MOTION_FPS
    arms = _arm_angles(rng, spans, beats, t)  # (n, 12) degrees
    joints = skeleton()
    frames = np.zeros((n, 6 + 3 * (len(joints) - 1)))
    frames[:, 1] = 95.0
    frames[:, 3:] = _drift(rng, t, frames.shape[1] - 3, DRIFT_DEG * 0.5)
    col = {j.name: 6 + 3 * (k - 1) for k, j in enumerate(joints) if k > 0}
    for k, name in enumerate(('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')):
        frames[:, col[name]:col[name] + 3] = arms[:, 3 * k:3 * k + 3]
    for _, tb in beats:  # a small head nod with every beat
        frames[:, col['Head'] + 2] += _HEAD_NOD_DEG * np.exp(-((t - tb) / BEAT_WIDTH_S) ** 2)
    return Bvh(joints, 1.0 / MOTION_FPS, frames)


def _arm_angles(rng, spans: list, beats: list, t: np.ndarray) -> np.ndarray:
    """Return arm angles [shape=(n, 12), deg]: blended postures + beats + slow drift."""
    targets = np.array([np.ravel(POSTURES_DEG[s.label]) for s in spans], dtype=float)
    targets += rng.normal(0.0, POSTURE_JITTER_DEG, targets.shape)
    pose = np.tile(targets[0], (len(t), 1))
    for k in range(1, len(spans)):
        u = np.clip((t - spans[k].start_s) / BLEND_S + 0.5, 0.0, 1.0)
        s = u ** 3 * (10 - 15 * u + 6 * u ** 2)  # minimum-jerk blend
        pose += s[:, None] * (targets[k] - targets[k - 1])
    for label, tb in beats:
        amp_l, amp_r = CLASS_STYLE[label]['beat']
        scale = float(rng.uniform(0.7, 1.3))
        lag_r = 0.1 if label == 'asymmetric' else 0.0
        for amp, lag, arm, fore, sgn in ((amp_l, 0.0, 2, 4, 1.0), (amp_r, lag_r, 8, 10, -1.0)):
            if amp == 0.0:
                continue
            g = amp * scale * np.exp(-((t - tb - lag) / BEAT_WIDTH_S) ** 2)
            pose[:, arm] -= sgn * 0.5 * g  # the upper arm drops a little ...
            pose[:, fore] += sgn * g  # ... and the forearm opens: the hand strikes down
    return pose + _drift(rng, t, pose.shape[1], DRIFT_DEG)


def _drift(rng, t: np.ndarray, m: int, amp_deg: float) -> np.ndarray:
    """Return a slow smooth wander: three random sinusoids (0.05–0.4 Hz) per channel [deg]."""
    f = rng.uniform(0.05, 0.4, (3, m))
    ph = rng.uniform(0, 2 * np.pi, (3, m))
    return amp_deg * np.sin(2 * np.pi * f[None] * t[:, None, None] + ph[None]).sum(axis=1)


def _write_truth(path: pathlib.Path, seed: int, minutes: float, n_utt: int,
                 total_s: float) -> None:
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
            'blend_s': BLEND_S, 'posture_jitter_deg': POSTURE_JITTER_DEG,
            'drift_deg': DRIFT_DEG, 'beat_width_s': BEAT_WIDTH_S,
            'n_seeds_per_class': N_SEEDS_PER_CLASS, 'utterance_s': list(UTTERANCE_S),
            'motion_fps': MOTION_FPS, 'sample_rate': WORKING_SR,
        },
    }
    path.write_text(json.dumps(truth, indent=1) + '\n', encoding='utf-8')
