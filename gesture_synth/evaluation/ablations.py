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

"""Ablations: every post-decoding rule kept, the learned prosody → gesture mapping destroyed.

A score that an ablation reaches too says nothing about the model (DESIGN.md, "What the
motion follows the speech means"; issue 20). Each ablation makes motion for the same speech
through the same stages after decoding as the synthesizer under test: unit splitting
(``split_phrases``), unit selection (eq. 18–21) and smoothing, stroke retiming
(``align_beats``) and rest in pauses (``rest_in_pauses``), each as that synthesizer has it.
What it destroys:

- ``random_classes``: the decoded phrase boundaries, each phrase given a class drawn
  uniformly from the classes that have pool phrases (what comes when is kept, what comes
  is random);
- ``permuted_segments``: the decoded (class, duration) phrases in a random order, laid end
  to end from the first phrase's start (the multiset of phrases is kept, where they fall
  is random);
- ``shifted_labels``: the HSMM decoding (eq. 17) of the prosody labels circularly shifted
  by half the clip (labels with the speech's own statistics, at the wrong times);
- ``baseline_rules``: the §6.1 baseline (random phrases joined by continuity), then stroke
  retiming and rest in pauses;
- ``gated_clips``: no model at all: random clips of 1–3 s (:data:`CLIP_RANGE_S`) of the
  training motion (the pool's phrases laid end to end) played at their recorded speed,
  strokes retimed as the synthesizer would, and always gated toward rest by the speech's
  pauses (the rest stage).

Every ablation is seeded by the generator it is given. The ablations of the utterance
timing realise their phrases as the utterance timing does. The ablations of the live
timing keep the rules that timing has: its stroke retiming (:func:`live_rules`: at a lag
too short for it, radius 0 under about 2 s, :func:`~gesture_synth.synthesis.live.live_lags`,
the live motion is not retimed, so its ablations are not either), and for the three that
have phrases (random classes, permuted segments, shifted labels) its realisation
(:func:`live_realisation`): the phrases are handed to the live chain in place of the HSMM's
decisions (:class:`ScriptedPhrases`), so each unit is chosen causally from the speech heard
so far and each phrase's end is unknown until it comes, as for the live system. Otherwise a
score of the live timing beside them would measure the live chain's rules (which the
utterance timing's ablations do not have), not the learned mapping.
"""

import copy
import dataclasses

import numpy as np

from gesture_synth.audio import prosody, rhythm
from gesture_synth.errors import ParameterError
from gesture_synth.motion.trajectory import join_trajectories, Trajectory
from gesture_synth.synthesis.baseline import baseline_trajectory
from gesture_synth.synthesis.beat_alignment import align_strokes
from gesture_synth.synthesis.live import live_lags, stream_utterance
from gesture_synth.synthesis.synthesizer import Decoded, Synthesizer
from gesture_synth.timing import WORKING_SR

#: The ablations, in the order of the tables.
ABLATIONS = ('random_classes', 'permuted_segments', 'shifted_labels', 'baseline_rules',
             'gated_clips')
#: Their names in tables.
ABLATION_NAMES = {'random_classes': 'random classes on the decoded boundaries',
                  'permuted_segments': 'decoded segments permuted',
                  'shifted_labels': 'prosody labels shifted by half the clip',
                  'baseline_rules': '§6.1 baseline through the same stages',
                  'gated_clips': 'no model: speech-gated random clips'}
#: The ablations that draw nothing at random (one realisation says all there is of them).
DETERMINISTIC = ('shifted_labels',)
#: Realisations of each random ablation an evaluation averages. One draw is a noisy bar: on
#: the ZEGGS folds, other draws of the same ablations on the same trainings moved them by
#: up to ±0.07 in interior r, and the best of five single draws is biased upwards. The mean
#: of a few draws estimates what the ablation scores, which is what the system must beat.
ABLATION_DRAWS = 3
#: Shortest and longest clip of the training motion of ``gated_clips`` [s].
CLIP_RANGE_S = (1.0, 3.0)


def draw_count(name: str, draws: int = ABLATION_DRAWS) -> int:
    """Return how many realisations of ablation ``name`` to average: 1 if it is not random."""
    return 1 if name in DETERMINISTIC else int(draws)


def live_rules(synth: Synthesizer) -> Synthesizer:
    """Return ``synth`` with the post-decoding rules of its live timing at its lag.

    Rest in pauses, unit splitting and unit selection are the same in both timings; the
    stroke retiming runs live only where the lag leaves it a search radius.
    """
    if not synth.align_beats or live_lags(synth, synth.lag_s)[3] > 0:
        return synth
    live = copy.copy(synth)
    live.align_beats = False
    return live


class ScriptedPhrases:
    """Given phrases in place of the HSMM's live decisions (for the live ablations).

    The interface :class:`~gesture_synth.synthesis.live.LiveDecoder` uses of
    :class:`~gesture_synth.model.hsmm_incremental.IncrementalDecoder`. A phrase is known,
    open (its length so far), from its first frame on, and committed once its last frame is
    pushed: the live chain learns what comes no later than the HSMM would let it, and where
    a phrase ends only when it ends. The labels pushed only count the frames.
    """

    def __init__(self, segments):
        self.segments = [tuple(int(v) for v in seg) for seg in segments]
        self.n_pushed = 0
        self._next = 0                   # the first phrase not yet committed

    def push(self, _label) -> list:
        """Take one frame; return the phrases it completes."""
        self.n_pushed += 1
        done = []
        while self._next < len(self.segments) and sum(self.segments[self._next][1:]) \
                <= self.n_pushed:
            done.append(self.segments[self._next])
            self._next += 1
        return done

    def tentative_since(self, frame: int) -> list:
        """Return the uncommitted phrases begun so far that reach ``frame`` or later."""
        out = []
        for state, start, n in self.segments[self._next:]:
            if start >= self.n_pushed:
                break
            if start + n > frame:
                out.append((state, start, min(n, self.n_pushed - start)))
        return out

    def flush(self) -> list:
        """Return every phrase not yet committed."""
        rest, self._next = self.segments[self._next:], len(self.segments)
        return rest


def live_realisation(synth: Synthesizer, segments: list, audio: np.ndarray) -> np.ndarray:
    """Return the joint angles the live chain makes of ``audio`` with these phrases."""
    traj, _ = stream_utterance(synth, audio, decisions=ScriptedPhrases(segments))
    return traj.positions


def random_classes(segments, classes, rng: np.random.Generator) -> list:
    """Return the segments (state, start, n) with each state drawn uniformly from ``classes``."""
    classes = np.asarray(classes, dtype=int)
    if not classes.size:
        raise ParameterError('random_classes needs at least one class to draw from.')
    return [(int(rng.choice(classes)), int(a), int(n)) for _, a, n in segments]


def permuted_segments(segments, rng: np.random.Generator) -> list:
    """Return the (state, n) of the segments in a random order, laid end to end.

    The first starts where the first segment did; each next one where the one before ends.
    """
    if not segments:
        return []
    order = rng.permutation(len(segments))
    out, t = [], int(segments[0][1])
    for i in order:
        state, _, n = segments[i]
        out.append((int(state), t, int(n)))
        t += int(n)
    return out


def shifted_labels(labels) -> np.ndarray:
    """Return the prosody labels circularly shifted by half their length."""
    labels = np.asarray(labels)
    return np.roll(labels, len(labels) // 2)


def with_segments(synth: Synthesizer, decoded: Decoded, segments: list) -> Decoded:
    """Return the decoding with other segments, and the requests that realise them.

    The requests come from :meth:`Synthesizer.phrase_requests`, so unit splitting and the
    speech rhythm under each phrase are those of the synthesizer under test.
    """
    requests = synth.phrase_requests(segments, decoded.envelope, decoded.audio_s)
    return dataclasses.replace(decoded, segments=list(segments), requests=requests)


def pool_classes(synth: Synthesizer) -> np.ndarray:
    """Return the gesture classes that have at least one pool phrase."""
    return np.unique(synth.model.pool.labels)


def speech_analysis(audio: np.ndarray) -> tuple:
    """Return (prosody frames, (rhythm envelope, rate)) of mono speech at ``WORKING_SR``.

    What the stroke retiming and the rest stage read, computed without the model.
    """
    return (prosody.extract_frames(audio, sr=WORKING_SR),
            rhythm.rhythm_envelope(audio, sr=WORKING_SR))


def gated_clips(synth: Synthesizer, audio: np.ndarray, rng: np.random.Generator) -> Trajectory:
    """Return the no-model system's motion for mono speech at ``WORKING_SR``.

    Random clips of :data:`CLIP_RANGE_S` of the pool's frames, joined and bounded by the
    synthesizer's builder, strokes retimed if the synthesizer retimes them, then the rest
    stage over the speech's pauses (always: the gate is what this system is).
    """
    pool = synth.model.pool
    frames, envelope = speech_analysis(audio)
    duration_s = len(audio) / WORKING_SR
    builder, parts, t = synth.new_builder(), [], 0.0
    motion = pool.frames
    while t < duration_s - 1e-9:
        length = min(float(rng.uniform(*CLIP_RANGE_S)), duration_s - t)
        n = int(np.clip(round(length * pool.fps), 2, len(motion)))
        start = int(rng.integers(0, len(motion) - n + 1))
        parts.append(builder.append(synth.scaled(motion[start:start + n]), t, length))
        t += length
    traj = join_trajectories(parts, pool.channel_names)
    if synth.align_beats and len(traj) > 2:
        traj = Trajectory(traj.joint_names, traj.times,
                          align_strokes(traj.positions, synth.fps, frames.intensity,
                                        offsets=synth.stroke_offsets),
                          traj.labels)
    return synth.rest_in_pauses_of(traj, envelope)


def ablation_motion(synth: Synthesizer, name: str, audio: np.ndarray, decoded: Decoded,
                    rng: np.random.Generator, *, live: bool = False) -> np.ndarray:
    """Return the joint angles [shape=(T, n_channels), rad] of one ablation of ``decoded``.

    ``decoded`` is :meth:`Synthesizer.decode` of ``audio`` (mono, ``WORKING_SR``); the
    ablation ``name`` is one of :data:`ABLATIONS` (module docstring). With ``live``, the
    phrases are realised by the live chain (:func:`live_realisation`) and ``synth`` should
    carry the live rules (:func:`live_rules`); ``decoded.segments`` may then be the live
    chain's own committed phrases.
    """
    if name == 'gated_clips':
        return gated_clips(synth, audio, rng).positions
    if name == 'baseline_rules':
        base, _ = baseline_trajectory(synth.model.pool, decoded.audio_s, fps=synth.fps,
                                      rng=rng, builder=synth.new_builder())
        return synth.follow_speech(base, decoded.frames, decoded.envelope).positions
    if name == 'random_classes':
        segments = random_classes(decoded.segments, pool_classes(synth), rng)
    elif name == 'permuted_segments':
        segments = permuted_segments(decoded.segments, rng)
    elif name == 'shifted_labels':
        segments, _ = synth.model.hsmm.decode(shifted_labels(decoded.prosody_labels))
    else:
        raise ParameterError(f'ablation {name!r}: use one of {", ".join(ABLATIONS)}.')
    if live:
        return live_realisation(synth, segments, audio)
    traj, _ = synth.realise(with_segments(synth, decoded, segments))
    return traj.positions
