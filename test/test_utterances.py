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

"""The utterance queue (say A then B, interrupt, cancel, rest) and the planner on speech."""

import numpy as np
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.audio.tts import Speech
from gesture_synth.synthesis.utterances import on_grid, Utterance, UtteranceQueue

JOINTS = ['a', 'b']
FPS = 50.0


def _utterance(duration_s: float, level: float = 1.0, rate: int = 8000) -> Utterance:
    """Return a fake utterance: a tone of duration_s, a constant pose ``level`` of both joints."""
    t = np.arange(int(duration_s * rate)) / rate
    speech = Speech(0.3 * np.sin(2 * np.pi * 200 * t), rate)
    times = np.arange(int(duration_s * FPS) + 1) / FPS
    motion = Trajectory(JOINTS, times, np.full((len(times), 2), level))
    return Utterance(speech, on_grid(motion, speech.duration_s, FPS))


def _max_step(queue, t0, t1, dt=0.002):
    poses = np.array([queue.pose(t) for t in np.arange(t0, t1, dt)])
    return np.abs(np.diff(poses, axis=0)).max()


def test_say_a_then_b_rest_between_and_one_start_time():
    q = UtteranceQueue(JOINTS, blend_s=0.2, gap_s=0.3, lead_s=0.1)
    a = q.say(_utterance(1.0), now_s=10.0)
    b = q.say(_utterance(0.5), now_s=10.2)
    assert a.start_s == pytest.approx(10.1)
    assert a.audio_end_s == pytest.approx(a.start_s + 1.0)
    assert a.end_s == pytest.approx(a.audio_end_s)          # motion as long as the speech
    assert b.start_s == pytest.approx(a.end_s + 0.3)       # B after A, with a rest gap
    np.testing.assert_allclose(q.pose(a.start_s), 0.0, atol=1e-12)   # rises from rest
    np.testing.assert_allclose(q.pose(a.end_s), 0.0, atol=1e-12)     # returns to rest
    np.testing.assert_allclose(q.pose(a.start_s + 0.5), 1.0)
    np.testing.assert_allclose(q.pose(a.end_s + 0.15), 0.0)          # rest between
    assert q.state(a.id, 10.05) == 'queued' and q.state(a.id, 10.5) == 'playing'
    assert q.state(a.id, 11.2) == 'done' and q.state(b.id, 11.2) == 'queued'
    assert q.progress(a.id, a.start_s + 0.25) == pytest.approx(0.25)
    assert _max_step(q, 10.0, b.end_s + 0.5) < 0.05        # never a jump


def test_cancel_blends_to_rest_stops_audio_and_moves_the_queue_up():
    q = UtteranceQueue(JOINTS, blend_s=0.4, gap_s=0.3, lead_s=0.1)
    a = q.say(_utterance(3.0), now_s=0.0)
    b = q.say(_utterance(1.0, level=-1.0), now_s=0.0)
    old_b = b.start_s
    blend = q.cancel(1.0, a.id)
    assert q.state(a.id, 1.0) == 'cancelled'
    assert a.audio_end_s == pytest.approx(1.0)
    np.testing.assert_allclose(blend.positions[0], q.pose(1.0))
    np.testing.assert_allclose(blend.positions[-1], 0.0, atol=1e-12)
    assert blend.duration_s == pytest.approx(0.4)
    np.testing.assert_allclose(q.pose(1.4), 0.0, atol=1e-12)
    assert b.start_s == pytest.approx(1.4 + 0.3) and b.start_s < old_b
    assert b.audio_end_s == pytest.approx(b.start_s + 1.0)
    assert _max_step(q, 0.0, b.end_s + 0.2) < 0.05
    mixed = q.mix(0.0, b.end_s, 8000)
    assert np.all(mixed[int(1.0 * 8000) + 1:int(1.7 * 8000) - 1] == 0)  # A's audio stopped
    assert np.any(mixed[int(1.8 * 8000):int(2.5 * 8000)] != 0)          # B's plays


def test_cancel_a_waiting_utterance_drops_it():
    q = UtteranceQueue(JOINTS, blend_s=0.2, gap_s=0.0, lead_s=0.0)
    a = q.say(_utterance(1.0), 0.0)
    b = q.say(_utterance(1.0, level=-1.0), 0.0)
    c = q.say(_utterance(1.0, level=0.5), 0.0)
    assert q.cancel(0.5, b.id) is None
    assert q.state(b.id, 0.5) == 'cancelled'
    assert c.start_s == pytest.approx(a.end_s)
    assert np.all(q.render(0.0, 3.0, 50).positions >= -1e-12)       # B never plays
    q.cancel(0.5)                                                   # cancel all
    assert q.state(a.id, 0.5) == 'cancelled' and q.state(c.id, 0.5) == 'cancelled'
    np.testing.assert_allclose(q.pose(0.95), 0.0, atol=1e-12)


def test_interrupt_blends_from_the_current_pose():
    q = UtteranceQueue(JOINTS, blend_s=0.3, lead_s=0.1)
    a = q.say(_utterance(2.0, level=1.0), 0.0)
    queued = q.say(_utterance(1.0), 0.0)
    b = q.say(_utterance(1.0, level=-1.0), 1.0, interrupt=True)
    assert b.start_s == pytest.approx(1.1)
    assert q.state(a.id, 1.2) == 'cancelled' and q.state(queued.id, 1.2) == 'cancelled'
    assert a.audio_end_s == pytest.approx(1.1)
    np.testing.assert_allclose(q.pose(1.1), 1.0)                    # takes over A's pose
    np.testing.assert_allclose(q.pose(1.6), -1.0)
    assert _max_step(q, 0.0, 3.0) < 0.05


def test_bad_arguments_say_what_would_work():
    with pytest.raises(ParameterError, match='blend_s'):
        UtteranceQueue(JOINTS, blend_s=-1.0)
    q = UtteranceQueue(['x'])
    with pytest.raises(ParameterError, match='queue has'):
        q.say(_utterance(0.5), 0.0)
    with pytest.raises(ParameterError, match='No utterance 7'):
        q.state(7, 0.0)


def test_planner_motion_spans_the_speech(sentence_wav):
    from gesture_synth.audio.tts import load_wav
    from gesture_synth.synthesis.utterances import UtterancePlanner
    planner = UtterancePlanner.load()
    speech = load_wav(sentence_wav)
    utt = planner.plan(speech)
    assert utt.motion.joint_names == planner.retarget.joint_names
    assert utt.motion.times[0] == 0.0
    assert utt.motion.times[-1] == pytest.approx(speech.duration_s)
    assert np.ptp(utt.motion.positions, axis=0).max() > 0.05       # it gestures
    q = UtteranceQueue(utt.motion.joint_names)
    item = q.say(utt, 0.0)
    assert item.audio_end_s - item.start_s == pytest.approx(speech.duration_s)


def test_cancel_near_the_end_moves_the_next_one_behind_the_blend():
    q = UtteranceQueue(JOINTS, blend_s=0.4, gap_s=0.1, lead_s=0.1)
    a = q.say(_utterance(2.0), 0.0)
    b = q.say(_utterance(1.0), 0.0)
    assert b.start_s == pytest.approx(2.2)
    q.cancel(2.0, a.id)                       # the blend to rest lasts until 2.4 s
    assert b.start_s == pytest.approx(2.5)
    assert _max_step(q, 0.0, b.end_s) < 0.05


def test_ramps_respect_the_velocity_limits():
    limit = 2.0                                            # rad/s
    q = UtteranceQueue(JOINTS, blend_s=0.2, lead_s=0.0, velocity=[limit, limit])
    a = q.say(_utterance(3.0, level=1.0), 0.0)
    dt = 0.002
    poses = np.array([q.pose(t) for t in np.arange(0.0, a.end_s, dt)])
    speed = np.abs(np.diff(poses, axis=0)).max() / dt
    assert speed <= 0.8 * limit * 1.01
    assert q.ramp_s([1.0, 0.0]) == pytest.approx(1.5 / (0.8 * limit))
    blend = q.cancel(2.0, a.id)                            # from 1.0 rad: as slow as needed
    assert blend.duration_s == pytest.approx(1.5 / (0.8 * limit))
    np.testing.assert_allclose(q.pose(2.0 + blend.duration_s), 0.0, atol=1e-12)
    with pytest.raises(ParameterError, match='velocity'):
        UtteranceQueue(JOINTS, velocity=[0.0, 1.0])
