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

"""The say node's trajectories, without rclpy: each lead_s ahead, once per start, re-sent."""

import numpy as np
import pytest

from gesture_synth.audio.tts import Speech
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.synthesis.motion_pacing import MotionPacer
from gesture_synth.synthesis.utterances import on_grid, Utterance, UtteranceQueue

JOINTS = ['a', 'b']
FPS = 50.0
LEAD_S = 0.1


def _utterance(duration_s: float, rate: int = 8000) -> Utterance:
    """Return a fake utterance of duration_s: a tone, both joints at 1 rad."""
    speech = Speech(np.zeros(int(duration_s * rate)), rate)
    times = np.arange(int(duration_s * FPS) + 1) / FPS
    motion = Trajectory(JOINTS, times, np.ones((len(times), 2)))
    return Utterance(speech, on_grid(motion, speech.duration_s, FPS))


def _queue():
    q = UtteranceQueue(JOINTS, blend_s=0.2, gap_s=0.3, lead_s=LEAD_S)
    return q, MotionPacer(q.lead_s)


def _starts(motions):
    return [round(m.start_s, 9) for m in motions]


def test_each_trajectory_goes_out_once_lead_s_before_its_start():
    q, pacer = _queue()
    a = q.say(_utterance(1.0), now_s=10.0)                 # starts at 10.1: due at once
    b = q.say(_utterance(0.5), now_s=10.0)                 # 0.3 s after a's end
    out = pacer.due(q.items, 10.0)
    assert _starts(out) == [round(a.start_s, 9)] and out[0].trajectory is a.motion
    assert pacer.due(q.items, 10.05) == []                 # once
    assert pacer.due(q.items, b.start_s - LEAD_S - 1e-6) == []
    out = pacer.due(q.items, b.start_s - LEAD_S)           # (exactly lead_s ahead: due)
    assert _starts(out) == [round(b.start_s, 9)] and out[0].trajectory is b.motion
    assert pacer.due(q.items, b.end_s + 1.0) == []


@pytest.mark.parametrize('step_s', [0.003, 0.02, 0.1])
def test_asked_often_or_seldom_each_item_goes_out_at_the_first_ask_in_its_lead(step_s):
    q, pacer = _queue()
    items = [q.say(_utterance(0.4), now_s=0.0) for _ in range(3)]
    asked = {}
    for now in np.arange(0.0, 3.0, step_s):
        for m in pacer.due(q.items, float(now)):
            asked[round(m.start_s, 9)] = float(now)
    assert sorted(asked) == [round(i.start_s, 9) for i in items]
    for item in items:
        t = asked[round(item.start_s, 9)]
        assert item.start_s - LEAD_S <= t + 1e-9 < item.start_s - LEAD_S + step_s + 1e-9


def test_an_item_cancelled_before_it_goes_out_never_goes_out():
    q, pacer = _queue()
    a = q.say(_utterance(1.0), now_s=0.0)
    b = q.say(_utterance(1.0), now_s=0.0)
    pacer.due(q.items, 0.0)
    assert pacer.cut(q.cancel(0.5, b.id), 0.5) == []       # a plays, b waits: no blend
    assert pacer.due(q.items, 5.0) == []
    assert q.get(a.id).cancelled is False


def test_an_item_the_queue_moves_goes_out_again_at_its_new_start():
    q, pacer = _queue()
    a = q.say(_utterance(1.0), now_s=0.0)                  # 0.1 .. 1.1, out at once
    b = q.say(_utterance(1.0), now_s=0.0)
    pacer.due(q.items, 0.0)
    assert pacer.cut(q.cancel(0.05, b.id), 0.05) == []     # nothing plays yet: no blend
    assert a.start_s == pytest.approx(0.05 + LEAD_S)       # the queue closed up: a moved
    assert _starts(pacer.due(q.items, 0.06)) == [round(a.start_s, 9)]


def test_a_cancel_sends_its_blend_and_the_items_moved_up_go_out_again():
    q, pacer = _queue()
    a = q.say(_utterance(1.0), now_s=0.0)                  # 0.1 .. 1.1
    b = q.say(_utterance(1.0), now_s=0.0)                  # 1.4 .. 2.4
    c = q.say(_utterance(1.0), now_s=0.0)
    assert _starts(pacer.due(q.items, 0.0)) == [round(a.start_s, 9)]
    assert _starts(pacer.due(q.items, b.start_s - LEAD_S)) == [round(b.start_s, 9)]
    now = b.start_s + 0.2                                  # b plays; c waits
    out = pacer.cut(q.cancel(now, b.id), now)
    assert len(out) == 1 and out[0].start_s == now         # the blend to rest, at once
    assert np.allclose(out[0].trajectory.positions[-1], 0.0)
    assert pacer.due(q.items, now) == []                   # b is cancelled
    assert c.start_s < 1.4 + 2 * 1.3                       # c moved up behind the blend ...
    out = pacer.due(q.items, c.start_s - LEAD_S)
    assert _starts(out) == [round(c.start_s, 9)]           # ... and goes out at its new start


def test_a_blend_takes_back_what_starts_after_it_not_what_started_before():
    q, pacer = _queue()
    a = q.say(_utterance(1.0), now_s=0.0)                  # 0.1 .. 1.1
    b = q.say(_utterance(1.0), now_s=0.0)                  # 1.4 .. 2.4
    assert len(pacer.due(q.items, b.start_s - LEAD_S)) == 2
    blend = Trajectory(JOINTS, np.array([0.0, 0.2]), np.zeros((2, 2)))
    at = 1.2                                               # after a's start, before b's
    assert a.start_s < at < b.start_s
    assert [m.trajectory for m in pacer.cut(blend, at)] == [blend]
    assert pacer.due(q.items, at) == []                    # a stays out; b is not due yet
    assert _starts(pacer.due(q.items, b.start_s - LEAD_S)) == [round(b.start_s, 9)]  # again
    assert pacer.due(q.items, b.start_s) == []


def test_forget_drops_the_marks_of_pruned_items_only():
    q, pacer = _queue()
    a = q.say(_utterance(0.5), now_s=0.0)
    pacer.due(q.items, 0.0)
    pacer.forget([a.id + 1])
    assert _starts(pacer.due(q.items, 0.0)) == [round(a.start_s, 9)]   # (not pruned here)
    pacer.forget([a.id])
    assert pacer.due(q.items, 0.0) == []
