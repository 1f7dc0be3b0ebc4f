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

"""Utterances planned after the speech said before them (speech_context, UtterancePlanner)."""

import warnings

import numpy as np
import pytest

from gesture_synth.audio.tts import load_wav, Speech
from gesture_synth.errors import AudioError, ParameterError
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.synthesis.speech_context import after, plan_in_context, SpeechContext
from gesture_synth.synthesis.utterances import UtterancePlanner
from gesture_synth.timing import HOP_LENGTH, WORKING_SR


def _mean_ke(traj: Trajectory) -> float:
    """Mean squared joint speed of a planned motion [rad²/s²]."""
    v = np.diff(traj.positions, axis=0) / np.diff(traj.times)[:, None]
    return float(np.mean(np.sum(v ** 2, axis=1)))


def _quieter(speech: Speech, gain: float) -> Speech:
    return Speech((speech.samples * gain).astype(np.float32), speech.sample_rate)


def test_context_keeps_the_latest_speech_in_whole_hops():
    ctx = SpeechContext(1.0)
    rng = np.random.default_rng(0)
    said = [rng.uniform(-0.5, 0.5, n).astype(np.float32) for n in (7_000, 5_123, 9_001)]
    for y in said:
        ctx.add(y, WORKING_SR)
    everything = np.concatenate(said)
    keep = WORKING_SR // HOP_LENGTH * HOP_LENGTH            # 1 s is 40 hops
    assert len(ctx.samples) == keep
    np.testing.assert_array_equal(ctx.samples, everything[-keep:])
    assert ctx.duration_s == pytest.approx(1.0)
    ctx.clear()
    assert ctx.duration_s == 0.0


def test_a_short_context_is_cut_to_whole_hops_and_none_keeps_nothing():
    ctx = SpeechContext(30.0)
    ctx.add(np.ones(HOP_LENGTH + 7), WORKING_SR)
    assert len(ctx.samples) == HOP_LENGTH
    off = SpeechContext(0.0)
    off.add(np.ones(50_000), WORKING_SR)
    assert off.duration_s == 0.0


def test_context_resamples_and_scales_pcm():
    ctx = SpeechContext(10.0)
    ctx.add(np.full(8_000, 16384, dtype=np.int16), 8000)      # 1 s of half scale at 8 kHz
    assert ctx.duration_s == pytest.approx(1.0)
    assert np.median(ctx.samples) == pytest.approx(0.5, abs=1e-3)


@pytest.mark.parametrize('bad', [-1.0, float('nan'), 1e6, 'long'])
def test_bad_context_is_one_line(bad):
    with pytest.raises(ParameterError, match=r'speech context .* is outside \[0, 600\] s') as err:
        SpeechContext(bad)
    assert '\n' not in str(err.value)


def test_after_cuts_a_plan_at_the_utterance_start():
    fps = 30.0
    times = np.arange(90) / fps                               # 3 s plan
    traj = Trajectory(['a'], times, times[:, None] * 2.0, np.arange(90) % 3)
    n_before = 40 * HOP_LENGTH                                # 1.0 s of context, 40 frames
    segments = [(1, 0, 30), (2, 30, 20), (0, 50, 70)]         # frames 0-29, 30-49, 50-119
    part, cut = after(traj, segments, n_before)
    assert part.times[0] == 0.0 and part.times[-1] == pytest.approx(89 / fps - 1.0)
    np.testing.assert_allclose(part.positions[:, 0], 2.0 * (part.times + 1.0))
    np.testing.assert_array_equal(part.labels, traj.labels[30:])
    assert cut == [(2, 0, 10), (0, 10, 70)]


def test_without_context_the_plan_is_the_synthesizers(sentence_wav):
    from gesture_synth.synthesis.synthesizer import Synthesizer
    synth = Synthesizer.load()
    speech = load_wav(sentence_wav)
    traj, segments = plan_in_context(synth, speech.samples, speech.sample_rate,
                                     SpeechContext(30.0))
    plan = synth.plan(speech.samples, speech.sample_rate)
    np.testing.assert_array_equal(traj.positions, plan.trajectory.positions)
    assert segments == list(plan.segments)


def test_alone_an_utterance_is_planned_as_if_nothing_came_before(sentence_wav):
    """Context 0 (the paper): what was said before changes nothing."""
    speech = load_wav(sentence_wav)
    planner = UtterancePlanner.load(context_s=0.0)
    first = planner.plan(speech)
    planner.said(_quieter(speech, 0.25))
    np.testing.assert_array_equal(planner.plan(speech).planned.positions,
                                  first.planned.positions)


def test_after_louder_speech_a_quieter_utterance_moves_less(sentence_wav):
    """Planned after what was said, the same sentence 12 dB down moves less than at full level.

    The known truth: the speaker's own utterances move more the louder they are (the ZEGGS
    take cut at its pauses: r = 0.68 between level and log kinetic energy).
    """
    speech = load_wav(sentence_wav)
    planner = UtterancePlanner.load()
    energy = []
    for s in (speech, _quieter(speech, 0.25), speech, _quieter(speech, 0.25)):
        energy.append(_mean_ke(planner.plan(s).planned))
        planner.said(s)
    assert energy[1] < energy[2] and energy[3] < energy[2]


def test_planning_does_not_remember_only_saying_does(sentence_wav):
    speech = load_wav(sentence_wav)
    planner = UtterancePlanner.load()
    first = planner.plan(speech)
    again = planner.plan(speech)                              # planned, never said
    np.testing.assert_array_equal(again.planned.positions, first.planned.positions)
    assert planner.context.duration_s == 0.0
    planner.said(speech)
    assert planner.context.duration_s == pytest.approx(speech.duration_s, abs=0.03)
    after_it = planner.plan(speech)
    assert after_it.motion.times[-1] == pytest.approx(speech.duration_s)
    assert not np.array_equal(after_it.planned.positions, first.planned.positions)


def test_a_bad_utterance_is_refused_as_alone(sentence_wav):
    speech = load_wav(sentence_wav)
    planner = UtterancePlanner.load()
    planner.said(speech)
    with pytest.raises(AudioError):
        planner.plan(Speech(np.zeros(16000, dtype=np.float32), 16000))   # silence


def test_a_clipped_utterance_warns_once_not_again_in_the_next_ones(sentence_wav):
    speech = load_wav(sentence_wav)
    clipped = Speech(np.clip(speech.samples * 50.0, -1.0, 1.0).astype(np.float32),
                     speech.sample_rate)
    planner = UtterancePlanner.load()
    planner.said(speech)
    with pytest.warns(UserWarning, match='full scale'):
        planner.plan(clipped)
    planner.said(clipped)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        planner.plan(speech)
