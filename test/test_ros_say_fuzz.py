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

"""A seeded fuzz of speech_gestures' say surface with the real rclpy, quick enough for CI.

Every family of :mod:`say_fuzz` (hostile text, voice and PCM goals; a goal flood; cancel
before accept; an interrupt storm; say_text and say_cancel floods) against the node and
player_node, then: the node still spins and says a plain goal whole, every goal was answered
and every end carries a one-line message, the audio stamps strictly increase, joint_states
stay within the URDF limits, and no espeak-ng process is left.
"""

import os
import pathlib
import shutil

import pytest

from processes import all_dead, descendants
from test_ros_say import _interfaces, _probe
from rosutil import ros_context, Spinner  # noqa: I100 (skips without rclpy)

from rclpy.executors import MultiThreadedExecutor  # noqa: E402, I100
from rclpy.parameter import Parameter  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                                  reason='espeak-ng is not installed')]
URDF = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'avatar.urdf'
RATE_HZ = 50.0


class WideSpinner(Spinner):
    """Spinner with as many threads as speech_gestures' own main (MAX_GOALS + 4) and more.

    Every accepted goal holds an executor thread until it ends: with fewer threads than
    goals, the probe's answers and the cancels would wait for free threads (a starved test
    executor, not the node's behaviour).
    """

    def __init__(self, ctx, *nodes):
        from gesture_synth.nodes.say_node import MAX_GOALS
        super().__init__(ctx, *nodes)
        self.executor = MultiThreadedExecutor(num_threads=MAX_GOALS + 8, context=ctx)
        for node in self.nodes:
            self.executor.add_node(node)


def _engines() -> list:
    """Return the living espeak-ng processes below this one."""
    out = []
    for pid in descendants(os.getpid()):
        try:
            if pathlib.Path(f'/proc/{pid}/comm').read_text().strip() == 'espeak-ng':
                out.append(pid)
        except OSError:
            pass
    return out


def test_the_say_surface_survives_a_fuzz_and_says_the_next_goal(rng):
    import say_fuzz as sf
    from gesture_synth.nodes.player_node import PlayerNode
    from gesture_synth.nodes.say_node import SpeechGestures
    from gesture_synth.robot.kinematics import joint_limits
    Say = _interfaces().Say
    with ros_context() as ctx:
        say = SpeechGestures(context=ctx, parameter_overrides=[
            Parameter('urdf', value=str(URDF)), Parameter('blend_s', value=0.3),
            Parameter('gap_s', value=0.2), Parameter('lead_s', value=0.3)])
        player = PlayerNode(context=ctx, parameter_overrides=[
            Parameter('urdf', value=str(URDF)), Parameter('publish_rate_hz', value=RATE_HZ)])
        probe = _probe('say_fuzz_probe', context=ctx)
        with WideSpinner(ctx, say, player, probe) as spin:
            fuzz = sf.SayFuzzer(probe, Say, spin.wait_for)
            probe.own(fuzz.client)
            assert spin.wait_for(lambda: fuzz.ready() and len(fuzz.states) >= 3, 20.0)
            fuzz.variants(rng, 30)
            fuzz.flood(rng, 30)
            fuzz.cancel_before_accept(rng, 10)
            fuzz.interrupts(rng, 6)
            fuzz.text_flood(rng, 100)
            fuzz.cancel_flood(100)
            assert spin.wait_for(lambda: not say.jobs.pending(), sf.BOUND_S)
            alive = spin._thread.is_alive()
            said = fuzz.normal_goal(say.rate)
            left = _engines()
            rest = all_dead(left)
    counts = fuzz.counts
    assert alive and said == '', (said, counts)
    assert counts['unanswered'] == 0 and counts['bad_messages'] == 0, counts
    assert counts['accepted'] > 0 and counts['rejected'] > 0, counts      # (the flood)
    assert sf.audio_stamps_increase(fuzz.audio)
    faults = sf.joint_state_faults(fuzz.states, joint_limits(str(URDF)), RATE_HZ)
    assert faults['ticks'] > 100 and faults['out'] == 0 and faults['over'] == 0, faults
    assert rest, left
