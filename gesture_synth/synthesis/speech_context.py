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

"""The speaker's recent speech, which each utterance of the utterance timing is planned after.

Not in the paper, which normalises the prosody of each utterance by its own statistics
(eq. 4) and decodes it alone. A robot says one short utterance after another, and an
utterance normalised by itself shows the model its prosody only relative to itself: the
same sentence said 12 dB quieter is planned almost as it is at full level (from espeak-ng's
default voice, to the bit), so the arms move as much. The speaker does not: cut the ZEGGS
take at its pauses into 15 utterances (3–4 s on average), and their mean log kinetic energy
follows their mean level with r = +0.69. Planned one by one on their own (held out in 3
folds, training seeds 0–4) the synthesis gave r = −0.22 ± 0.26; planned after the speech
said before them, +0.14 ± 0.30; speech-gated random clips planned after the same speech
(no model), −0.03 (``benchmarks/bench_utterance_context.py``, README). Inside the
utterances (interior r, each utterance z-scored) it moved from 0.45 / 0.31 / 0.41 to
0.39 / 0.35 / 0.50 per fold: not a gain in every fold.

So :class:`SpeechContext` keeps the last ``context_s`` seconds of what the robot said, and
:func:`plan_in_context` plans an utterance as the end of that speech: its normalisation, its
levels, the HSMM's state and the unit before it all come from the speaker's recent
speech, as they do in a long take. Only the new utterance's part of the plan is returned.
The context is kept a whole number of prosody frames long, so the utterance's frames fall
on the same grid as when it is planned alone.
"""

import warnings

import numpy as np

from gesture_synth.audio import io as audio_io
from gesture_synth.errors import ClippedAudioWarning, ParameterError
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.synthesis.utterance_defaults import CONTEXT_RANGE_S, CONTEXT_S
from gesture_synth.timing import HOP_LENGTH, WORKING_SR


def check_context_s(context_s: float) -> float:
    """Return ``context_s`` as a float, or raise ParameterError unless it is in range."""
    low, high = CONTEXT_RANGE_S
    try:
        value = float(context_s)
    except (TypeError, ValueError):
        value = float('nan')
    if not low <= value <= high:
        raise ParameterError(f'the speech context (say --context, context_s) of {context_s!r} '
                             f'is outside [{low:g}, {high:g}] s; {CONTEXT_S:g} plans each '
                             f'utterance after the last {CONTEXT_S:g} s of speech, 0 on its '
                             'own.')
    return value


class SpeechContext:
    """The last ``context_s`` seconds of speech said, mono at the working rate."""

    def __init__(self, context_s: float = CONTEXT_S):
        self.context_s = check_context_s(context_s)
        self._samples = np.zeros(0)

    @property
    def samples(self) -> np.ndarray:
        """The speech kept, oldest first [shape=(n,), n a multiple of the prosody hop]."""
        return self._samples

    @property
    def duration_s(self) -> float:
        """How much speech is kept [s]."""
        return len(self._samples) / WORKING_SR

    def add(self, samples: np.ndarray, sample_rate: int) -> None:
        """Remember speech that was said (any rate; integer PCM or float)."""
        if self.context_s <= 0:
            return
        y = np.concatenate([self._samples, audio_io.to_working_rate(samples, sample_rate)])
        keep = int(self.context_s * WORKING_SR) // HOP_LENGTH * HOP_LENGTH
        keep = min(keep, len(y) // HOP_LENGTH * HOP_LENGTH)
        self._samples = y[len(y) - keep:].copy() if keep else np.zeros(0)

    def clear(self) -> None:
        """Forget everything said (a new speaker, or a new session)."""
        self._samples = np.zeros(0)


def plan_in_context(synth, samples: np.ndarray, sample_rate: int,
                    context: SpeechContext) -> tuple:
    """Plan an utterance after the context's speech; return (trajectory, segments) of its part.

    The trajectory's times run from the utterance's first sample (time 0); the segments
    are on its own 25 ms grid, cut at its start. The utterance itself is checked as
    :meth:`Synthesizer.plan` checks speech.
    """
    y = audio_io.to_working_rate(samples, sample_rate)
    before = context.samples
    if not len(before):
        plan = synth.plan(y, WORKING_SR)
        return plan.trajectory, list(plan.segments)
    audio_io.check_speech(y, WORKING_SR)
    with warnings.catch_warnings():     # the context's clipping was said when it was planned
        warnings.simplefilter('ignore', ClippedAudioWarning)
        plan = synth.plan(np.concatenate([before, y]), WORKING_SR)
    return after(plan.trajectory, plan.segments, len(before))


def after(traj: Trajectory, segments, n_samples: int) -> tuple:
    """Return the part of a plan from sample ``n_samples`` on (a whole number of hops)."""
    start_s = n_samples / WORKING_SR
    first = int(np.searchsorted(traj.times, start_s - 1e-9))
    part = Trajectory(list(traj.joint_names), traj.times[first:] - start_s,
                      traj.positions[first:], traj.labels[first:])
    f0 = n_samples // HOP_LENGTH
    cut = [(int(s), max(int(a), f0) - f0, int(a) + int(n) - max(int(a), f0))
           for s, a, n in segments if int(a) + int(n) > f0]
    return part, cut
