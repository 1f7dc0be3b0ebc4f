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

"""prosody_node: the audio subscriber; speech chunks in, prosodic-unit labels and rhythm out.

Subscribes ``audio`` (``audio_common_msgs/AudioDataStamped``, or ``AudioData`` with
``stamped:=false``) with a best-effort QoS of depth 2000 (it matches reliable and best-effort
publishers alike) and the latched ``audio_info``. The PCM format comes from ``audio_info``
once it has arrived, from the parameters ``sample_rate``, ``channels``, ``sample_format``
until then. Chunks are decoded (:func:`gesture_synth.audio.io.pcm_to_float`), resampled to
16 kHz by a streaming polyphase filter that carries its state across chunks (the same filter
as ``scipy.signal.resample_poly``, so chunk borders do not click) and pushed into
:class:`gesture_synth.synthesis.live.LiveProsody` one 25 ms hop at a time
(``push_by_hop``). Publishes ``prosody_labels`` and ``rhythm_envelope`` in the layout of
:mod:`gesture_synth.nodes.messages`, a message of each per hop that has any: the decoder
then takes each hop's labels with that hop's envelope, however long the audio chunks are.

Streams (policy: :class:`gesture_synth.synthesis.stream_policy.AudioStreamPolicy`): a stream starts
with the first chunk (its header stamp is the stream start). A gap in the stamps (a chunk stamped
later than the samples so far reach by more than ``gap_tolerance_s``; smaller gaps add up) is
warned about and filled with silence, so that frame indices keep matching the audio clock; a gap of
more than ``new_stream_gap_s``, stamps that go back by as much, a change of format, or no audio for
``end_idle_s`` of wall time (under ``lag_s``) end the stream: the held-back labels are published,
then the end-of-stream marker (a message of no labels), while the motion of the utterance's tail is
still due. The labels carry ``lag_s`` (``lag_ms``). Unstamped audio (``stamped:=false``, or a zero
stamp) is timed by its sample count from the wall time of its first chunk, so its gaps cannot be
seen. A bad message (unknown format, a payload that is not whole frames, empty) is dropped with a
throttled warning; the node keeps running.
"""

import sys

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, Int32MultiArray

from gesture_synth.synthesis.live import LiveProsody, split_lag
from gesture_synth.synthesis.stream_policy import warm_up
from gesture_synth.nodes.messages import ENVELOPE_RATE, envelope_to_msg, labels_to_msg
from gesture_synth.nodes.bridge.audio_input import AudioInput
from gesture_synth.nodes.bridge.parameters import (declare_model_parameters, declare_niceness,
                                                   declare_remember_voice)
from gesture_synth.nodes.bridge.qos import PROSODY_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run


class ProsodyNode(LoggingBridge, Node):
    """Audio in; per-frame prosodic-unit labels and the rhythm envelope out."""

    def __init__(self, **kwargs):
        super().__init__('prosody_node', **kwargs)
        self.synth, self.lag_s, budget = declare_model_parameters(self)
        declare_niceness(self)
        self.label_lag = split_lag(budget)[0]
        self.remember_voice = declare_remember_voice(self)
        self._norm = None                   # the normalisation the next stream goes on with
        warm_up(self.synth, self.label_lag)
        self._labels_pub = self.create_publisher(Int32MultiArray, 'prosody_labels',
                                                 PROSODY_QOS)
        self._env_pub = self.create_publisher(Float64MultiArray, 'rhythm_envelope',
                                              PROSODY_QOS)
        self._reset()
        self.audio = AudioInput(self, self.lag_s, self._on_samples, self._on_end, self._reset)
        self.get_logger().info(f'prosody: label lag {self.label_lag} frames (lag_s '
                               f'{self.lag_s:g} s); audio format until audio_info: '
                               f'{self.audio.current_format()}')

    def _reset(self) -> None:
        self.live = LiveProsody(self.synth.model, self.label_lag, norm=self._norm)
        if self.remember_voice:
            self._norm = self.live.norm
        self.n_frames = 0
        self.n_envelope = 0

    def _on_samples(self, start_s: float, samples: np.ndarray) -> None:
        for labels, envelope, _ in self.live.push_by_hop(samples):
            self._publish(start_s, labels, envelope)

    def _publish(self, start_s: float, labels, envelope=()) -> None:
        if len(envelope):
            self._env_pub.publish(envelope_to_msg(self.n_envelope, ENVELOPE_RATE, start_s,
                                                  envelope))
            self.n_envelope += len(envelope)
        if len(labels):
            self._labels_pub.publish(labels_to_msg(self.n_frames, start_s, labels,
                                                   self.lag_s))
            self.n_frames += len(labels)

    def _on_end(self, start_s: float) -> None:
        try:
            self._publish(start_s, self.live.flush())
        finally:
            self._labels_pub.publish(labels_to_msg(self.n_frames, start_s, [], self.lag_s))
            self.get_logger().info(f'end of stream after {self.n_frames} frames')
            self._reset()


def main(args=None) -> int:
    """Run the prosody_node until shut down."""
    return run(ProsodyNode, 'prosody_node', args)


if __name__ == '__main__':
    sys.exit(main())
