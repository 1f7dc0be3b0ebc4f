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


"""The synthesizer facade: speech in, arm trajectory out, in both timings of DESIGN.md.

*Utterance* (``plan``): the whole speech is known; exact Viterbi over prosody labels and the
HSMM (eq. 17), lattice unit selection (§5), then one smoothed trajectory. *Live* (``push``):
audio arrives in chunks; streaming features, fixed-lag prosody labels, the incremental HSMM
decoder and causal unit selection append trajectory samples as phrases commit, never
revising what was already returned.
"""

import copy
from dataclasses import dataclass
import logging

import numpy as np

from gesture_synth.audio import io as audio_io
from gesture_synth.audio import prosody
from gesture_synth.audio import rhythm
from gesture_synth.audio.speech_level import span_levels
from gesture_synth.audio.streaming import StreamingProsody
from gesture_synth.synthesis.amplitude import check_amplitude
from gesture_synth.synthesis.animation import TrajectoryBuilder
from gesture_synth.synthesis.beat_alignment import align_strokes, SpeakerOffsets
from gesture_synth.errors import ParameterError
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.synthesis.level_share import fit_level_share
from gesture_synth.model.hsmm import HSMM
from gesture_synth.synthesis.pauses import RestStage
from gesture_synth.synthesis.realiser import Realiser
from gesture_synth.timing import HOP_S, WORKING_SR
from gesture_synth.motion.trajectory import join_trajectories, Trajectory
from gesture_synth.synthesis.unit_selection import (CandidateSets, check_weights,
                                                    DEFAULT_ALPHA, DEFAULT_BETA,
                                                    DEFAULT_LEVEL_SHARE, PhraseRequest,
                                                    select_units)

log = logging.getLogger(__name__)

#: The live lag L by default [s]: motion plays this long after its speech (the nodes'
#: ``lag_s`` too).
LAG_S = 1.0
#: Synthesizer keywords that turn every departure from §5 off (the benchmarks' paper peer).
PAPER_SYNTHESIS = {'rest_in_pauses': False, 'align_beats': False, 'split_phrases': False,
                   'level_share': 0.0}
#: Synthesizer keywords of the system as printed in the paper: §5 without the rules, and
#: eq. 17 with w = 1 over the prosody labels alone, whatever weight training fitted and
#: whether it learned a level stream (``--paper``; energy sub-classes are training's:
#: ``train --no-energy-classes`` for the paper's classes).
PAPER_SYSTEM = dict(PAPER_SYNTHESIS, emission_weight=1.0, level_stream=False)


def rule_switches(*, paper: bool = False, rest_in_pauses: bool = None,
                  align_beats: bool = None, split_phrases: bool = None) -> dict:
    """Return the Synthesizer keywords of the switches that people run the system with.

    ``paper`` starts from :data:`PAPER_SYSTEM` (else from the Synthesizer's defaults); each
    rule given (not None) is then set as given, so that ``paper=True, rest_in_pauses=True``
    is the paper's system plus one rule: what that rule adds.
    """
    out = dict(PAPER_SYSTEM) if paper else {}
    for name, value in (('rest_in_pauses', rest_in_pauses), ('align_beats', align_beats),
                        ('split_phrases', split_phrases)):
        if value is not None:
            out[name] = bool(value)
    return out


@dataclass
class Plan:
    """What the utterance timing decided, for playback, evaluation and debugging.

    Attributes
    ----------
    trajectory : Trajectory
        Joint angles at the pool's frame rate over the whole speech [rad].
    segments : list of (state, start_frame, n_frames)
        Decoded gesture phrases on the 25 ms prosody grid.
    units : np.ndarray [shape=(n_requests,), int]
        Pool phrase chosen for each request (a long segment has several: ``split_phrases``).
    prosody_labels : np.ndarray [shape=(n_frames,), int]
        Frame-level prosody labels ξ (eq. 5).
    log_likelihood : float
        HSMM log-likelihood of the decoded segmentation.
    frames : prosody.ProsodyFrames
        The raw prosody frames of the speech.
    requests : list of PhraseRequest
        The spans the units realise, in order.
    unit_durations_s : np.ndarray [shape=(n_requests,), s]
        Recorded length of each unit.
    """

    trajectory: Trajectory
    segments: list
    units: np.ndarray
    prosody_labels: np.ndarray
    log_likelihood: float
    frames: object
    audio_s: float = None        # length of the speech [s]
    requests: list = None
    unit_durations_s: np.ndarray = None     # recorded length of each unit [s]

    def unit_log_warp(self) -> float:
        """Return the time-weighted mean |log(span ÷ recorded unit length)| of the units.

        0 plays every unit at the speed it was recorded with; log 2 is a unit played at half
        or double its speed. What ``split_phrases`` keeps small
        (:func:`~gesture_synth.synthesis.unit_selection.unit_count`).
        """
        span = np.array([r.duration_s for r in self.requests or []])
        ok = span > 0                      # (a last span the audio ends before plays nothing)
        if not ok.any():
            return float('nan')
        warp = np.abs(np.log(span[ok] / np.asarray(self.unit_durations_s)[ok]))
        return float(np.average(warp, weights=span[ok]))


@dataclass
class Decoded:
    """The decoding half of a plan: what the HSMM decided, before unit selection."""

    segments: list
    prosody_labels: np.ndarray
    log_likelihood: float
    frames: object
    requests: list
    envelope: tuple = None       # (rhythm envelope, its rate): eq. 8 and the pauses
    audio_s: float = None        # length of the speech [s]


class Synthesizer:
    """Turns speech into arm motion with a trained :class:`GestureModel`.

    Parameters
    ----------
    model : GestureModel
    lag_s : float
        Live timing: the most a committed gesture may lag its speech [s].
    alpha, beta : float
        Unit-selection weights of eq. 21.
    amplitude : float
        Scale of the motion around the pool's mean pose (1 = as recorded).
    rest_in_pauses : bool
        Hold the arms still in the speech's pauses (:mod:`gesture_synth.synthesis.pauses`; not in
        the
        paper).
    align_beats : bool
        Retime the strokes onto the prosodic peaks (:mod:`gesture_synth.synthesis.beat_alignment`;
        not in the paper).
    split_phrases : bool
        Realise a phrase much longer than its class's typical one by several units of the
        class instead of one slowed-down unit
        (:func:`~gesture_synth.synthesis.unit_selection.unit_count`; not in the paper).
    level_share : float or None
        λ in [0, 1]: the share of eq. 21's speech term that matches the speech's level
        against the level each candidate was recorded with
        (:mod:`~gesture_synth.synthesis.unit_selection`; not in the paper). 0 (the
        default): eq. 21 as printed. None: chosen from the model's pool
        (:func:`~gesture_synth.synthesis.level_share.fit_level_share`); off by default
        because it lifts the ablations as much as the system (README, decisions).
    emission_weight : float, optional
        Decode eq. 17 with this emission weight w instead of the one training fitted
        (1 is the paper's HSMM); the model given is not changed.
    level_stream : bool
        Decode with the model's level stream, if it has one (False: the prosody labels
        alone, as the paper; the model given is not changed).
    """

    def __init__(self, model: GestureModel, *, lag_s: float = LAG_S,
                 alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA,
                 amplitude: float = 1.0, rest_in_pauses: bool = True,
                 align_beats: bool = True, split_phrases: bool = True,
                 level_share: float = DEFAULT_LEVEL_SHARE,
                 emission_weight: float = None, level_stream: bool = True):
        check_weights(alpha, beta)
        if level_share is None:
            level_share = fit_level_share(model.pool)
        if not (np.isfinite(lag_s) and lag_s > 0):
            raise ParameterError(f'lag_s = {lag_s!r} must be a positive number of seconds, '
                                 f'e.g. {LAG_S:g}.')
        if emission_weight is not None:
            model = copy.copy(model)
            h = model.hsmm
            model.hsmm = HSMM(h.pi, h.A, h.B, h.D, emission_weight=emission_weight)
        if not level_stream and model.level is not None:
            model = copy.copy(model)
            model.level = None
        self.model, self.lag_s = model, float(lag_s)
        self.rest_in_pauses, self.align_beats = bool(rest_in_pauses), bool(align_beats)
        self.realiser = Realiser(model, CandidateSets(model.pool, model.hsmm.n_states,
                                                      model.hsmm.D),
                                 alpha=alpha, beta=beta, level_share=level_share,
                                 amplitude=amplitude, split_phrases=split_phrases)

    @classmethod
    def load(cls, model_path=None, **kwargs) -> 'Synthesizer':
        """Load a model file (``None``: the shipped model) and wrap it."""
        return cls(GestureModel.load(model_path), **kwargs)

    @property
    def fps(self) -> float:
        """Sample rate of the output trajectory [samples/s]."""
        return self.model.pool.fps

    # -- the post-decoding steps: the realiser's (their one home) --------------------------
    alpha = property(lambda self: self.realiser.alpha,
                     lambda self, v: setattr(self.realiser, 'alpha', float(v)),
                     doc='α of eq. 21 (the realiser\'s).')
    beta = property(lambda self: self.realiser.beta,
                    lambda self, v: setattr(self.realiser, 'beta', float(v)),
                    doc='β of eq. 21 (the realiser\'s).')
    amplitude = property(lambda self: self.realiser.amplitude,
                         lambda self, v: setattr(self.realiser, 'amplitude',
                                                 check_amplitude(v)),
                         doc='Scale of the motion around the pool\'s mean pose.')
    level_share = property(lambda self: self.realiser.level_share,
                           doc='λ of eq. 21\'s level match (the realiser\'s).')
    split_phrases = property(lambda self: self.realiser.split_phrases,
                             doc='Long phrases cut into units (the realiser\'s).')
    candidates = property(lambda self: self.realiser.candidates,
                          doc='Each class\'s pool phrases (the realiser\'s).')

    def new_builder(self) -> TrajectoryBuilder:
        """Return a trajectory builder bounded by the pool's own steps and joint ranges."""
        return self.realiser.new_builder()

    # -- utterance timing ---------------------------------------------------------------
    def plan(self, audio: np.ndarray, sample_rate: int) -> Plan:
        """Plan the gestures of a whole utterance (exact decoding; no lag).

        Parameters
        ----------
        audio : np.ndarray [shape=(n,) or (n, channels)]
            Speech samples, float in [-1, 1] or integer PCM.
        sample_rate : int
            Its sample rate [Hz]; any rate, resampled to the working rate.
        """
        return self.plan_stream(audio_io.blocks(audio_io.to_working_rate(audio, sample_rate)))

    def plan_file(self, path) -> Plan:
        """Plan the gestures of a speech file (WAV, FLAC), read block by block.

        The same plan as :meth:`plan` of :func:`audio_io.load_audio`'s samples, without
        holding the recording: what a 2 h input needs.
        """
        return self.plan_stream(audio_io.audio_blocks(path, sr=WORKING_SR))

    def plan_stream(self, blocks) -> Plan:
        """Plan the gestures of speech given as consecutive mono blocks at ``WORKING_SR``."""
        decoded = self.decode_stream(blocks)
        traj, units = self.realise(decoded)
        return Plan(traj, decoded.segments, units, decoded.prosody_labels,
                    decoded.log_likelihood, decoded.frames, decoded.audio_s, decoded.requests,
                    self.model.pool.durations_s[units])

    def decode(self, audio: np.ndarray, sample_rate: int) -> 'Decoded':
        """Prosody labels (eq. 5) and the HSMM's gesture phrases (eq. 17) of an utterance."""
        return self.decode_stream(audio_io.blocks(audio_io.to_working_rate(audio, sample_rate)))

    def decode_stream(self, blocks) -> 'Decoded':
        """:meth:`decode` of speech given as consecutive mono blocks at ``WORKING_SR``.

        The prosody frames and the rhythm envelope are computed block by block with the
        chunk-invariant stream (:class:`~gesture_synth.audio.streaming.StreamingProsody`:
        each frame from its own window and the running peak, the envelope's IIR filters
        with carried state), so they equal the whole-utterance
        :func:`prosody.extract_frames` and :func:`rhythm.rhythm_envelope` sample for
        sample while memory stays a block (YIN's difference table of a whole 2 h utterance
        alone took 0.5 GB). The speech is checked as :func:`audio_io.check_speech` would
        (its errors are raised once all blocks are in: a refused input costs its analysis).
        """
        check = audio_io.SpeechCheck(WORKING_SR)
        stream = StreamingProsody(sr=WORKING_SR, rhythm=True)
        parts = []
        for block in blocks:
            check.push(block)
            if check.finite:    # a NaN is refused by check.finish: analyse no further
                parts.append(stream.push(block))
        check.finish(stacklevel=3)
        frames = prosody.ProsodyFrames.concatenate(parts)
        envelope = (stream.take_envelope(), rhythm.ENVELOPE_RATE)
        duration_s = check.n_samples / WORKING_SR
        labels = np.asarray(self.model.prosody_hmm.predict(prosody.prosody_features(frames)))
        segments, loglik = self.model.decoding_hsmm.decode(
            self.model.observations_of(labels, envelope))
        requests = self.phrase_requests(segments, envelope, duration_s)
        log.info('decoded %d phrases over %.1f s', len(segments), duration_s)
        return Decoded(segments, labels, float(loglik), frames, requests, envelope, duration_s)

    def realise(self, decoded: Decoded, *, alpha: float = None, beta: float = None) -> tuple:
        """Select units (eq. 18–21), smooth them and follow the speech (rest, strokes).

        Returns (trajectory, chosen units): what :meth:`plan` gives, for any (α, β).
        """
        alpha = self.alpha if alpha is None else alpha
        beta = self.beta if beta is None else beta
        requests = decoded.requests
        units = select_units(self.model.pool, requests, alpha=alpha, beta=beta,
                             candidates=self.candidates, level_share=self.level_share)
        builder = self.new_builder()
        parts = [builder.append(self.scaled(self.model.pool.phrase(u)), r.start_s,
                                r.duration_s, r.label) for r, u in zip(requests, units)]
        traj = join_trajectories(parts, self.model.channel_names)
        return self.follow_speech(traj, decoded.frames, decoded.envelope), units

    def follow_speech(self, traj: Trajectory, frames, envelope: tuple) -> Trajectory:
        """Put the strokes on the prosodic peaks and rest in the pauses of the speech."""
        if len(traj) < 2:
            return traj
        pos = traj.positions
        if self.align_beats:
            pos = align_strokes(pos, self.fps, frames.intensity, offsets=self.stroke_offsets)
        traj = Trajectory(traj.joint_names, traj.times, pos, traj.labels)
        if self.rest_in_pauses:
            return self.rest_in_pauses_of(traj, envelope)
        return Trajectory(traj.joint_names, traj.times, self.model.pool.bound(traj.positions),
                          traj.labels)

    def rest_in_pauses_of(self, traj: Trajectory, envelope: tuple) -> Trajectory:
        """Hold the motion in the pauses of the speech (its whole rhythm envelope at once)."""
        env, rate = envelope
        stage = self.rest_stage(rate, keep_s=None)
        stage.push_envelope(env)
        traj = stage.apply(traj)
        return Trajectory(traj.joint_names, traj.times, self.model.pool.bound(traj.positions),
                          traj.labels)

    @property
    def stroke_offsets(self) -> SpeakerOffsets:
        """Where the training speaker's strokes fall relative to the peaks (retiming target)."""
        return self.realiser.stroke_offsets

    @property
    def pause_energy(self) -> float:
        """ρ, the training speaker's pause ÷ speech kinetic energy; None in a format-1 model."""
        return self.realiser.pause_energy

    def rest_stage(self, envelope_rate: float, **kwargs) -> RestStage:
        """Return a fresh rest stage (:mod:`~gesture_synth.synthesis.pauses`) with ρ (or g₀)."""
        return self.realiser.rest_stage(envelope_rate, **kwargs)

    def phrase_requests(self, segments, envelope: tuple, duration_s: float) -> list:
        """Turn decoded segments into unit-selection requests with their speech rhythm.

        ``envelope`` is (rhythm envelope, rate) of the speech; each request carries the
        rhythm (eq. 8) and the level of its speech. The last phrase is stretched
        to the end of the audio, so that the motion is exactly as long as the speech. A
        phrase much longer than its class's typical one becomes several requests of its
        class (:meth:`unit_spans`).
        """
        if not segments:
            return []
        env, rate = envelope
        ends = [(start + n) * HOP_S for _, start, n in segments]
        ends[-1] = duration_s
        spans = [piece for (state, start, _), end in zip(segments, ends)
                 for piece in self.unit_spans(int(state), start * HOP_S, end)]
        starts = np.array([a for _, a, _ in spans])
        stops = np.array([b for _, _, b in spans])
        vectors = rhythm.rhythm_vectors(env, rate, starts, stops)
        levels = span_levels(env, rate, starts, stops)
        return [PhraseRequest(label, a, b - a, vec, float(level))
                for (label, a, b), vec, level in zip(spans, vectors, levels)]

    def unit_spans(self, state: int, start_s: float, end_s: float) -> list:
        """Return the (state, a, b) spans whose units realise a phrase (the realiser's)."""
        return self.realiser.unit_spans(state, start_s, end_s)

    def scaled(self, frames: np.ndarray) -> np.ndarray:
        """Scale a phrase around the pool's mean pose by the amplitude parameter."""
        return self.realiser.scaled(frames)
