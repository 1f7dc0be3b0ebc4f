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


"""Training, the paper's analysis stage (§2–3): recordings in, a :class:`GestureModel` out.

For each recording (speech + the same session's motion capture): prosody features (eq. 1–4)
and gesture features (eq. 6–7). Then prosody is clustered into prosodic units by a
parallel-branch HMM (§2.1) and arm motion into gesture phrases, semi-supervised from a few
labelled examples (§2.2.1) or unsupervised (§2.2.2). The gesture phrases are moved onto the
25 ms prosody grid, the HSMM is counted from them (eq. 13–16; B with each phrase one
observation unless ``emission_unit='frame'``, :func:`~gesture_synth.model.hsmm.
phrase_emission_counts`), and every phrase goes into
the gesture pool with the rhythm vector of its speech (§2.3). With ``level_emission`` the
HSMM also observes each frame's speech level (:mod:`gesture_synth.model.level_stream`).
The per-take work (features, E-steps, decoding with the fitted clusterers) runs where
``jobs`` or ``scheduler`` say (:mod:`gesture_synth.model.parallel`); the model is the same
either way.
"""

from dataclasses import asdict, dataclass, field
from functools import partial
import logging
import pathlib

import numpy as np
from tqdm.auto import tqdm

from gesture_synth.audio import io as audio_io
from gesture_synth.motion import labels_io
from gesture_synth.audio import prosody
from gesture_synth.audio import rhythm
from gesture_synth.audio.speech_activity import activity_threshold, envelope_levels, pause_mask
from gesture_synth.audio.speech_level import frame_levels, span_levels
from gesture_synth.motion.bvh import format_bvh, read_bvh
from gesture_synth.model.branch_em import estep_runner
from gesture_synth.model.clustering import (GESTURE_STATES, ParallelBranchHMM, PROSODY_BRANCHES,
                                            PROSODY_STATES)
from gesture_synth.errors import MotionError, ParameterError
from gesture_synth.model.energy_classes import split_by_energy
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.model.hsmm import HSMM
from gesture_synth.model.level_stream import (count_level_emission, level_edges, LEVEL_BINS,
                                              LevelStream)
from gesture_synth.model.lone_classes import absorb_lone_classes, MIN_PHRASES
from gesture_synth.model.parallel import one_blas_thread, TakeRunner, Workers
from gesture_synth.model.model_selection import (choose_emission_weight, choose_gesture_classes,
                                                 with_weight)
from gesture_synth.motion.arm import arm_motion, ArmMotion, DEFAULT_ARM_JOINTS, gesture_features
from gesture_synth.model.pool import GesturePool
from gesture_synth.model.speaker_timing import speaker_timing
from gesture_synth.timing import D_MAX_FRAMES, HOP_S, WORKING_SR

log = logging.getLogger(__name__)

#: Largest allowed difference between the speech and the motion of one recording [s].
MAX_LENGTH_MISMATCH_S = 1.0
#: File endings that a folder of recordings may hold labelled seed spans in.
SEED_SUFFIXES = ('.seeds.csv', '.seeds.TextGrid', '.TextGrid')


@dataclass
class Recording:
    """One take: speech, its motion capture and, optionally, labelled seed spans."""

    wav: pathlib.Path
    bvh: pathlib.Path
    seeds: pathlib.Path = None


@dataclass
class TrainingSettings:
    """Everything that shapes a model (stored in the model file)."""

    mode: str = 'semi'                       # 'semi' (§2.2.1) or 'unsupervised' (§2.2.2)
    prosody_branches: int = PROSODY_BRANCHES
    prosody_states: int = PROSODY_STATES
    gesture_branches: int = None             # None: chosen from data (model_selection)
    gesture_states: int = GESTURE_STATES
    joints: tuple = DEFAULT_ARM_JOINTS
    n_iter: int = 15
    d_max: int = D_MAX_FRAMES
    seed: int = 0
    merge_repeats: bool = True
    duration_bandwidth: float = 5.0
    emission_weight: float = None            # None: fitted to the phrase count
    level_emission: bool = True              # the HSMM's level stream (level_stream.py)
    energy_classes: bool = True              # calm/vivid halves of each class (energy_classes.py)
    emission_unit: str = 'phrase'            # B counted per phrase; 'frame': eq. 14 (hsmm.py)
    alpha: float = 0.2
    beta: float = 0.5

    def validate(self) -> None:
        """Raise ParameterError for settings no model can be trained with."""
        if self.mode not in ('semi', 'unsupervised'):
            raise ParameterError(f"mode={self.mode!r}: use 'semi' (labelled seed spans) or "
                                 "'unsupervised'.")
        for name in ('prosody_branches', 'prosody_states', 'gesture_branches',
                     'gesture_states', 'n_iter', 'd_max'):
            if getattr(self, name) is not None and int(getattr(self, name)) < 1:
                raise ParameterError(f'{name}={getattr(self, name)!r} must be at least 1.')
        if self.emission_unit not in ('frame', 'phrase'):
            raise ParameterError(f"emission_unit={self.emission_unit!r}: use 'phrase' (each "
                                 "phrase one observation of B) or 'frame' (eq. 14).")


@dataclass
class Take:
    """One recording, loaded and turned into features."""

    name: str
    audio: np.ndarray
    motion: ArmMotion
    frames: prosody.ProsodyFrames
    prosody_x: np.ndarray
    gesture_x: np.ndarray
    seeds: list = field(default_factory=list)   # (label, start_s, end_s)


@dataclass
class TrainingReport:
    """What training found, for the summary and the duration plot (Fig. 5)."""

    class_names: list
    phrases_per_class: dict
    n_prosodic_units: int
    prosodic_unit_durations_s: np.ndarray
    gesture_durations_s: np.ndarray
    gesture_labels: np.ndarray
    total_speech_s: float
    segments: list = field(default_factory=list)   # per take, on the 25 ms grid
    absorbed_classes: dict = field(default_factory=dict)   # name -> phrases, merged away

    def summary(self) -> str:
        """Return a short human-readable summary."""
        lines = [f'trained on {self.total_speech_s:.1f} s of speech',
                 f'{self.n_prosodic_units} prosodic units '
                 f'(mean {np.mean(self.prosodic_unit_durations_s):.2f} s)',
                 f'{len(self.class_names)} gesture classes kept, '
                 f'{sum(self.phrases_per_class.values())} phrases:']
        for name, n in self.phrases_per_class.items():
            durs = self.gesture_durations_s[np.array(
                [self.class_names[k] for k in self.gesture_labels]) == name]
            mean = f'{durs.mean():.2f} s' if len(durs) else '-'
            lines.append(f'  {name:<14s} {n:4d} phrases, mean {mean}')
        if self.absorbed_classes:
            lines.append('absorbed into their nearest classes (fewer than '
                         f'{MIN_PHRASES} phrases): ' + ', '.join(
                             f'{name} ({n})' for name, n in self.absorbed_classes.items()))
        return '\n'.join(lines)


def find_recordings(folder) -> list:
    """Pair ``X.wav`` (or ``.flac``) with ``X.bvh`` in a folder, with ``X.seeds.csv`` if any."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise ParameterError(f'{folder} is not a folder of recordings.')
    pairs = []
    for audio in sorted(list(folder.glob('*.wav')) + list(folder.glob('*.flac'))):
        bvh = audio.with_suffix('.bvh')
        if not bvh.exists():
            continue
        seeds = next((audio.with_name(audio.stem + s) for s in SEED_SUFFIXES
                      if audio.with_name(audio.stem + s).exists()), None)
        pairs.append(Recording(audio, bvh, seeds))
    if not pairs:
        raise ParameterError(f'No pairs of X.wav + X.bvh in {folder}.')
    return pairs


def load_take(rec: Recording, settings: TrainingSettings) -> Take:
    """Load one recording, check that speech and motion match, and compute features."""
    y, _ = audio_io.load_audio(rec.wav, sr=WORKING_SR)
    audio_io.check_speech(y, WORKING_SR)
    motion = arm_motion(read_bvh(rec.bvh), joints=settings.joints)
    audio_s, motion_s = len(y) / WORKING_SR, len(motion) / motion.fps
    if abs(audio_s - motion_s) > MAX_LENGTH_MISMATCH_S:
        raise MotionError(f'{rec.wav.name} lasts {audio_s:.2f} s but {rec.bvh.name} lasts '
                          f'{motion_s:.2f} s: speech and motion must be the same take (they '
                          f'may differ by at most {MAX_LENGTH_MISMATCH_S:.0f} s).')
    n_motion = min(len(motion), int(np.floor(audio_s * motion.fps)))
    motion = ArmMotion(motion.joint_names, motion.channel_orders, motion.angles[:n_motion],
                       motion.fps)
    y = y[:int(round(min(audio_s, motion_s) * WORKING_SR))]
    frames = prosody.extract_frames(y, sr=WORKING_SR)
    seeds = labels_io.read_labels(rec.seeds) if rec.seeds else []
    return Take(rec.wav.stem, y, motion, frames, prosody.prosody_features(frames),
                gesture_features(motion), [tuple(s) for s in seeds])


def motion_to_prosody_segments(segments: list, fps: float, n_frames: int) -> list:
    """Move (label, start, n) segments from the motion grid onto the 25 ms prosody grid.

    Boundaries are rounded to the nearest prosody frame; a segment that collapses to no
    frame is dropped, and the last one is stretched to the end of the prosody frames.
    """
    out = []
    for label, start, n in segments:
        a = int(round(start / fps / HOP_S))
        b = int(round((start + n) / fps / HOP_S))
        a, b = min(a, n_frames), min(b, n_frames)
        if b > a:
            out.append((int(label), a, b - a))
    if out:
        label, a, _ = out[-1]
        out[-1] = (label, a, n_frames - a)
        out[0] = (out[0][0], 0, out[0][1] + out[0][2])
    return out


def train(recordings: list, settings: TrainingSettings = None, *,
          progress: bool = True, jobs: int = 1, scheduler: str = None) -> tuple:
    """Learn a gesture model from recordings.

    Parameters
    ----------
    recordings : list of Recording
    settings : TrainingSettings, optional
    progress : bool
        Show progress bars.
    jobs : int
        Processes for the per-take work (features, E-steps, decoding): 1 here, -1 one
        per core.
    scheduler : str, optional
        A Dask scheduler's address (``tcp://HOST:PORT``) to run the per-take work on
        instead; its workers must import gesture_synth and read the recordings' paths.
        The model is identical to the one of ``jobs=1`` for the same settings.

    Returns
    -------
    (GestureModel, TrainingReport)
    """
    settings = settings or TrainingSettings()
    settings.validate()
    workers = Workers(jobs, scheduler)
    if not recordings:
        raise ParameterError('No recordings to train on.')
    with one_blas_thread():
        return _train(recordings, settings, TakeRunner(workers, progress=progress))


def _train(recordings: list, settings: TrainingSettings, runner: TakeRunner) -> tuple:
    """Train (:func:`train`, its arguments checked) with the per-take work on ``runner``."""
    progress = runner.progress
    with runner:
        takes = runner.map(partial(load_take, settings=settings), recordings, desc='features')
        steps = tqdm(total=4, desc='training', disable=not progress)
        prosody_hmm, prosody_labels = fit_prosody(takes, settings, runner=runner)
        steps.update()
        gesture_hmm, class_names, gesture_segments, absorbed = fit_gestures(
            takes, settings, runner=runner)
        parent = None
        if settings.energy_classes:
            gesture_segments, class_names, parent = split_by_energy(
                gesture_segments, [t.motion.angles for t in takes], class_names)
        steps.update()
    grid = [motion_to_prosody_segments(seg, t.motion.fps, len(lab))
            for seg, t, lab in zip(gesture_segments, takes, prosody_labels)]
    hsmm = HSMM.estimate(list(zip(grid, prosody_labels)), n_states=len(class_names),
                         n_labels=settings.prosody_branches, d_max=settings.d_max,
                         duration_bandwidth=settings.duration_bandwidth,
                         emission_unit=settings.emission_unit)
    weight = settings.emission_weight or choose_emission_weight(
        hsmm, prosody_labels, sum(len(g) for g in grid))
    hsmm = with_weight(hsmm, weight)
    level = (fit_level_stream(hsmm, grid, prosody_labels, [t.audio for t in takes])
             if settings.level_emission else None)
    steps.update()
    pool = build_pool(takes, gesture_segments)
    steps.update()
    steps.close()
    model = GestureModel(prosody_hmm, hsmm, pool, class_names,
                         settings=dict(settings_dict(settings, takes[0].motion),
                                       pause_gain=pause_gain(takes),
                                       class_parent=(None if parent is None
                                                     else [int(v) for v in parent])),
                         gesture_hmm=gesture_hmm, skeleton_bvh=skeleton_text(recordings[0]),
                         prior=prosody_prior(takes), timing=speaker_timing(takes), level=level)
    report = make_report(takes, prosody_labels, gesture_segments, class_names, grid)
    report.absorbed_classes = absorbed
    return model, report


def take_levels(audio: np.ndarray, n_frames: int) -> np.ndarray:
    """Return a take's frame levels [dB], measured as both timings measure them."""
    env, rate = rhythm.rhythm_envelope(audio, sr=WORKING_SR)
    return frame_levels(env, rate, n_frames)


def fit_level_stream(hsmm: HSMM, grids: list, prosody_labels: list, audios: list, *,
                     weight: float = None) -> LevelStream:
    """Learn the level stream: bin edges, E (eq. 14's counting) and the joint weight w.

    Parameters
    ----------
    hsmm : HSMM
        The counted Λ^gp (its B is the prosody stream).
    grids, prosody_labels, audios : list
        Per training take: its gesture phrases on the 25 ms grid, its prosody labels and
        its speech at the working rate.
    weight : float, optional
        A fixed w; by default fitted to the phrase count as training fits it for B.
    """
    levels = [take_levels(y, len(lab)) for y, lab in zip(audios, prosody_labels)]
    edges = level_edges(levels, LEVEL_BINS)
    probe = LevelStream(edges, np.full((hsmm.n_states, LEVEL_BINS), 1.0 / LEVEL_BINS), 1.0)
    bins = [probe.bins(v) for v in levels]
    stream = LevelStream(edges, count_level_emission(grids, bins, hsmm.n_states, LEVEL_BINS),
                         1.0)
    if weight is None:
        joint = stream.joint(hsmm)
        seqs = [stream.labels(lab, v) for lab, v in zip(prosody_labels, levels)]
        weight = choose_emission_weight(joint, seqs, sum(len(g) for g in grids))
    stream.emission_weight = float(weight)
    return stream


def add_level_stream(model: GestureModel, recordings: list) -> GestureModel:
    """Return ``model`` with the level stream training would have given it on ``recordings``.

    The training takes' prosody labels and gesture phrases are re-derived with the model's
    own clusterers (as :func:`fit_prosody` and :func:`fit_gestures` derive them after
    fitting), so a model trained without ``level_emission`` on these recordings gets the
    stream that training with it gives (benchmarks reuse their trained models this way).
    """
    takes = [load_take(r, TrainingSettings(joints=tuple(model.settings.get(
        'joints', DEFAULT_ARM_JOINTS)))) for r in recordings]
    labels = [np.asarray(model.prosody_hmm.predict(t.prosody_x)) for t in takes]
    phrases = []
    for t in takes:
        segs = model.gesture_hmm.predict_segments(t.gesture_x)[0]
        phrases.append(merge_repeats(segs) if model.settings.get('merge_repeats', True)
                       else segs)
    if model.settings.get('class_parent'):          # the HSMM's states are energy halves
        phrases, _, _ = split_by_energy(phrases, [t.motion.angles for t in takes],
                                        list(range(model.gesture_hmm.n_branches_)))
    grids = [motion_to_prosody_segments(segs, t.motion.fps, len(lab))
             for segs, t, lab in zip(phrases, takes, labels)]
    model.level = fit_level_stream(model.hsmm, grids, labels, [t.audio for t in takes])
    model.settings = dict(model.settings, level_emission=True)
    return model


def fit_prosody(takes: list, settings: TrainingSettings, *,
                runner: TakeRunner = None) -> tuple:
    """Cluster prosody into prosodic units (§2.1); return the model and per-take labels.

    The E-steps' per-take work, and the labelling of each take on its own (eq. 5's Viterbi
    path), run on ``runner``'s workers.
    """
    x = np.concatenate([t.prosody_x for t in takes])
    lengths = [len(t.prosody_x) for t in takes]
    hmm = ParallelBranchHMM(settings.prosody_branches, settings.prosody_states,
                            n_iter=settings.n_iter, random_state=settings.seed)
    with estep_runner(runner):
        hmm.fit(x, lengths=lengths)
    del x
    labels = (runner or TakeRunner()).map(hmm.predict, [t.prosody_x for t in takes],
                                          desc='prosody labels', bar=False)
    return hmm, [np.asarray(lab) for lab in labels]


def fit_gestures(takes: list, settings: TrainingSettings, *,
                 runner: TakeRunner = None) -> tuple:
    """Cluster arm motion into gesture phrases (§2.2).

    Returns (model, class names, segments, {name: phrases} of the classes absorbed into
    their nearest classes for holding a single phrase: :mod:`~gesture_synth.model.lone_classes`).
    The E-steps' per-take work, and the decoding of each take's phrases, run on
    ``runner``'s workers.
    """
    x = np.concatenate([t.gesture_x for t in takes])
    lengths = [len(t.gesture_x) for t in takes]
    if settings.mode == 'semi':
        seeds, offset = [], 0
        for t in takes:
            fps = t.motion.fps
            seeds += [(label, offset + int(round(a * fps)), offset + int(round(b * fps)))
                      for label, a, b in t.seeds]
            offset += len(t.gesture_x)
        if not seeds:
            raise ParameterError('Semi-supervised training needs labelled seed spans '
                                 '(X.seeds.csv or X.TextGrid beside X.wav); pass --seeds or '
                                 'use --mode unsupervised.')
        hmm = ParallelBranchHMM(2, settings.gesture_states, n_iter=settings.n_iter,
                                random_state=settings.seed)
        with estep_runner(runner):
            hmm.fit_semi_supervised(x, seeds, lengths=lengths, drop_other=True)
        names = list(hmm.branch_names_)
    else:
        with estep_runner(runner):
            m = settings.gesture_branches or choose_gesture_classes(
                x, lengths, n_states=settings.gesture_states, n_iter=settings.n_iter,
                seed=settings.seed, progress=lambda m, ll: log.info(
                    'M_g = %d: held-out log-likelihood %.3f per frame', m, ll))
            hmm = ParallelBranchHMM(m, settings.gesture_states, n_iter=settings.n_iter,
                                    random_state=settings.seed)
            hmm.fit(x, lengths=lengths)
        names = [f'g{k}' for k in range(m)]
    del x
    xs = [t.gesture_x for t in takes]
    return absorb_lone_classes(hmm, names, lambda h: phrases_of(h, xs, settings, runner))


def phrases_of(hmm: ParallelBranchHMM, xs: list, settings: TrainingSettings,
               runner: TakeRunner = None) -> list:
    """Return each take's gesture phrases (label, start, n) as decoded by Λ^g (eq. 5).

    ``xs`` holds each take's gesture features; ``runner``'s workers decode them.
    """
    decoded = (runner or TakeRunner()).map(hmm.predict_segments, xs, desc='gesture phrases',
                                           bar=False)
    segments = [s[0] for s in decoded]
    if settings.merge_repeats:
        segments = [merge_repeats(s) for s in segments]
    return segments


def merge_repeats(segments: list) -> list:
    """Join consecutive segments of the same class into one gesture phrase.

    A left-to-right branch that runs through its states and re-enters itself mostly marks
    a hold or a second beat inside one phrase, not a new phrase: left split, such phrases
    would bias the duration model (eq. 16) towards short durations.
    """
    out = []
    for label, start, n in segments:
        if out and out[-1][0] == label and out[-1][1] + out[-1][2] == start:
            out[-1] = (label, out[-1][1], out[-1][2] + n)
        else:
            out.append((label, start, n))
    return out


def build_pool(takes: list, segments: list) -> GesturePool:
    """Keep every gesture phrase with its class, angles, speech rhythm and level (§2.2, §2.3)."""
    labels, phrases, rhythms, levels, names = [], [], [], [], None
    for take, segs in zip(takes, segments):
        env, rate = rhythm.rhythm_envelope(take.audio, sr=WORKING_SR)
        flat = take.motion.angles.reshape(len(take.motion), -1)
        names = take.motion.channel_names()
        fps = take.motion.fps
        labels += [int(label) for label, _, _ in segs]
        phrases += [flat[start:start + n] for _, start, n in segs]
        starts, ends = [s / fps for _, s, _ in segs], [(s + n) / fps for _, s, n in segs]
        rhythms.append(rhythm.rhythm_vectors(env, rate, starts, ends))
        levels.append(span_levels(env, rate, starts, ends))
    return GesturePool.from_phrases(names, takes[0].motion.fps, labels, phrases,
                                    np.concatenate(rhythms), np.concatenate(levels))


def pause_speed_ratio(envelope: np.ndarray, rate: float, angles: np.ndarray,
                      fps: float) -> tuple:
    """Measure how fast a speaker's arms move in pauses relative to speech.

    Parameters
    ----------
    envelope : np.ndarray [shape=(m,)]
        The take's rhythm envelope at ``rate``
        (:func:`gesture_synth.audio.rhythm.rhythm_envelope`).
    angles : np.ndarray [shape=(n, ...), rad]
        The same take's arm angles at ``fps``.

    Returns
    -------
    (ratio, pause_s) : (float, float)
        Mean joint speed in pauses ÷ mean joint speed in speech (nan without a pause or
        without speech), and the total length of the pauses [s].
    """
    x = np.asarray(angles, dtype=float).reshape(len(angles), -1)
    if len(x) < 2:
        return float('nan'), 0.0
    levels = envelope_levels(envelope, rate, fps, 0, len(x))
    pause = pause_mask(levels > activity_threshold(levels), hop_s=1.0 / fps)[1:]
    speed = np.linalg.norm(np.diff(x, axis=0), axis=1)
    if not pause.any() or pause.all():
        return float('nan'), float(pause.sum() / fps)
    return float(speed[pause].mean() / speed[~pause].mean()), float(pause.sum() / fps)


def pause_gain(takes: list) -> float:
    """Return g₀ (:mod:`~gesture_synth.synthesis.pauses`): the pause ÷ speech joint speed.

    Pooled over the takes by the length of their pauses; 0 (hold still) when the training
    speech has no pause to measure it in.
    """
    ratios, weights = [], []
    for t in takes:
        env, rate = rhythm.rhythm_envelope(t.audio, sr=WORKING_SR)
        ratio, pause_s = pause_speed_ratio(env, rate, t.motion.angles, t.motion.fps)
        if np.isfinite(ratio):
            ratios.append(min(ratio, 1.0))
            weights.append(pause_s)
    return float(np.average(ratios, weights=weights)) if ratios else 0.0


def prosody_prior(takes: list) -> dict:
    """Return the raw prosody statistics of all the speech: warm-up of live normalisation."""
    stats = prosody.NormStats.from_frames(
        prosody.ProsodyFrames.concatenate([t.frames for t in takes]))
    return {'mean': stats.mean, 'std': stats.std}


def skeleton_text(rec: Recording) -> str:
    """Return the training skeleton with its first frame as BVH text (to write results on)."""
    bvh = read_bvh(rec.bvh)
    bvh.frames = bvh.frames[:1]
    return format_bvh(bvh)


def settings_dict(settings: TrainingSettings, motion: ArmMotion) -> dict:
    """Return the settings plus what synthesis must know about the motion, JSON-ready."""
    d = asdict(settings)
    d['joints'] = list(motion.joint_names)
    d['channel_orders'] = list(motion.channel_orders)
    d['channel_names'] = motion.channel_names()
    d['motion_fps'] = motion.fps
    return d


def make_report(takes, prosody_labels, gesture_segments, class_names, grid) -> TrainingReport:
    """Collect the numbers of the training summary and of the duration plot."""
    unit_durs = []
    for lab in prosody_labels:
        change = np.flatnonzero(np.diff(lab)) + 1
        bounds = np.concatenate([[0], change, [len(lab)]])
        unit_durs.append(np.diff(bounds) * HOP_S)
    labels = np.array([s[0] for segs in gesture_segments for s in segs], dtype=int)
    durs = np.array([s[2] / t.motion.fps for segs, t in zip(gesture_segments, takes)
                     for s in segs])
    per_class = {name: int(np.sum(labels == k)) for k, name in enumerate(class_names)}
    units = np.concatenate(unit_durs)
    return TrainingReport(list(class_names), per_class, len(units), units, durs, labels,
                          sum(len(t.audio) for t in takes) / WORKING_SR, grid)


def default_settings(recordings: list, **overrides) -> TrainingSettings:
    """Return the settings that ``gesture-synth train`` uses for these recordings.

    The gesture clustering is semi-supervised (§2.2.1) when any recording has labelled seed
    spans, unsupervised (§2.2.2) otherwise; each keyword that is not None replaces the
    default of the field of that name (the command line and cross-validation both start
    here, so the defaults live in one place).
    """
    unknown = sorted(set(overrides) - set(TrainingSettings.__dataclass_fields__))
    if unknown:
        raise ParameterError(f'unknown training setting(s) {", ".join(unknown)}; known: '
                             f'{", ".join(TrainingSettings.__dataclass_fields__)}.')
    chosen = {k: v for k, v in overrides.items() if v is not None}
    if 'joints' in chosen:
        chosen['joints'] = tuple(chosen['joints'])
    chosen.setdefault('mode', 'semi' if any(r.seeds for r in recordings) else 'unsupervised')
    return TrainingSettings(**chosen)
