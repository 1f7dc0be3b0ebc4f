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

"""gesture_pipeline: the whole chain in one process; audio in, gesture_trajectory out.

The audio handling of prosody_node
(:class:`gesture_synth.nodes.bridge.audio_input.AudioInput`: ``audio``, ``audio_info``,
format parameters, resampling, gaps, streams) and the output of decoder_node
(:class:`gesture_synth.nodes.bridge.gesture_output.GestureOutput`: retargeting,
``gesture_trajectory``, ``gesture_phrases``, live alpha/beta/amplitude) around one of the two
timings of DESIGN.md, chosen by the read-only parameter ``timing``:

- ``live``: :class:`gesture_synth.synthesis.live.LiveSynthesizer`; trajectory stamps = stream
start +
  point time + lag_s, as decoder_node's.
- ``utterance``: the audio of a stream is buffered; when the stream ends (no audio for
  ``end_idle_s`` of wall time, a stamp jump of ``new_stream_gap_s``, or ``max_utterance_s`` of
  audio) the utterance is planned whole
  (:meth:`gesture_synth.synthesis.synthesizer.Synthesizer.plan`, exact Viterbi, no lag)
  after the last ``context_s`` of the utterances before it
  (:mod:`gesture_synth.synthesis.speech_context`), and published with header stamp = the
  time the plan is done: a speaker that publishes its utterance before playing it starts
  the sound when the trajectory arrives. Meant for text-to-speech; a microphone never ends
  a stream.
"""

import sys
import warnings

import numpy as np
from rclpy.node import Node

from gesture_synth.synthesis.live import LiveSynthesizer, split_lag
from gesture_synth.synthesis.speech_context import plan_in_context, SpeechContext
from gesture_synth.synthesis.stream_policy import UtteranceAudio, warm_up
from gesture_synth.timing import WORKING_SR
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.nodes.bridge.audio_input import AudioInput
from gesture_synth.nodes.bridge.gesture_output import GestureOutput
from gesture_synth.nodes.bridge.parameters import (declare_context, declare_model_parameters,
                                                   declare_niceness, declare_remember_voice,
                                                   describe)
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run

TIMINGS = ('live', 'utterance')


class PipelineNode(LoggingBridge, Node):
    """Audio in; gesture_trajectory and gesture_phrases out, in live or utterance timing."""

    def __init__(self, **kwargs):
        super().__init__('gesture_pipeline', **kwargs)
        self.synth, self.lag_s, self.budget_s = declare_model_parameters(self)
        declare_niceness(self)
        self.declare_parameter('timing', 'live', describe(
            "'live' (bounded lag) or 'utterance' (plan each utterance whole); read-only.",
            read_only=True))
        self.declare_parameter('max_utterance_s', 30.0, describe(
            'Utterance timing: plan at the latest after this much audio [s].',
            lo=1.0, hi=600.0))
        self.speech_context = SpeechContext(declare_context(self))
        self.remember_voice = declare_remember_voice(self)
        self.voice = None                   # what the next live stream goes on with
        self.timing = self.get_parameter('timing').value
        if self.timing not in TIMINGS:
            raise ValueError(f"timing={self.timing!r} must be 'live' or 'utterance'.")
        self.out = GestureOutput(self, self.synth)
        label_lag, decode_lag = split_lag(self.budget_s)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            warm_up(self.synth, label_lag, decode_lag, self.out.retarget)
        self.live = None
        self.buffer = UtteranceAudio(self.get_parameter('max_utterance_s').value)
        self.stats = {'utterances': 0}
        self.audio = AudioInput(self, self.lag_s, self._on_samples, self._on_end, self._abandon)
        self.get_logger().info(f'gesture_pipeline: {self.timing} timing, lag_s {self.lag_s:g} s')

    def _on_samples(self, start_s: float, samples: np.ndarray) -> None:
        if self.timing == 'utterance':
            self.buffer.max_s = self.get_parameter('max_utterance_s').value
            if self.buffer.append(samples):
                self.audio.end_stream()
            return
        if self.live is None:
            self.live = LiveSynthesizer(self.synth, self.budget_s, voice=self.voice)
            if self.remember_voice:
                self.voice = self.live.voice
            self.out.phrases.restart()
        self._emit(self.live.push(samples), start_s + self.lag_s)

    def _abandon(self) -> None:
        self.live = None
        self.buffer.clear()

    def _emit(self, traj: Trajectory, stamp_s: float) -> None:
        self.out.publish(traj, stamp_s)
        self.out.publish_phrases(self.live.segments)

    def _on_end(self, start_s: float) -> None:
        if self.timing == 'live':
            if self.live is not None:
                try:
                    self._emit(self.live.flush(), start_s + self.lag_s)
                finally:
                    self.live = None
            return
        samples = self.buffer.take()
        trajectory, segments = plan_in_context(self.synth, samples, WORKING_SR,
                                               self.speech_context)
        self.speech_context.add(samples, WORKING_SR)
        self.out.publish(trajectory, self.get_clock().now().nanoseconds * 1e-9)
        self.out.phrases.restart()
        self.out.publish_phrases(segments)
        self.stats['utterances'] += 1


def main(args=None) -> int:
    """Run the gesture_pipeline node until shut down."""
    return run(PipelineNode, 'gesture_pipeline', args)


if __name__ == '__main__':
    sys.exit(main())
