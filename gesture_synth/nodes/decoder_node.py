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

"""decoder_node: prosodic-unit labels in, retargeted gesture trajectories out (live timing).

Subscribes ``prosody_labels`` and ``rhythm_envelope`` (layout:
:mod:`gesture_synth.nodes.messages`), pushes them through
:class:`gesture_synth.synthesis.label_stream.LabelStreamDecoder` (which decides everything
below) into :class:`gesture_synth.synthesis.live.LiveDecoder`
(incremental HSMM, eq. 17; causal unit selection, eq. 18-21), retargets each new stretch of
samples to the URDF joints (:class:`gesture_synth.robot.retarget.Retargeter`) and publishes it on
``gesture_trajectory`` with header stamp = stream start + time of its first point + lag_s, so
that the player plays it in step with the speech delayed by lag_s. Each committed phrase is
also published on ``gesture_phrases`` (``std_msgs/String``, JSON ``{"class", "state",
"start_s", "duration_s"}``, times from the stream start); the decoder commits phrases later
than the motion (up to D_max = 10 s after their speech, see :class:`LiveDecoder`), so this
debugging topic trails the motion.

Resynchronisation (policy: :class:`gesture_synth.synthesis.stream_policy.LabelStreamPolicy`): a
frame
gap (lost label messages) of up to ``max_gap_frames`` is filled with the last label (the
envelope with zeros), so the decoder's clock stays right; a longer gap commits what the
decoder holds and restarts it at the new frame. A new stream start stamp commits the old
stream and starts afresh; the end-of-stream marker commits everything, and so does
``end_idle_s`` without labels (a lost marker): the tail is published while it is still due,
and labels that come later start a new segment (the player joins it from where the arm is).
Labels made for another ``lag_s`` (their ``lag_ms``) are warned about.
Header fields are checked before anything is sized from them
(:mod:`gesture_synth.nodes.messages`), labels against the model's; a message that fails is
dropped with a throttled warning naming the field, and an unexpected error drops the stream,
never the node.
alpha, beta and amplitude may be changed while it runs; model, lag_s, urdf and the rule
switches (``paper``, ``rest_in_pauses``, ``align_beats``, ``split_phrases``:
:func:`gesture_synth.nodes.bridge.parameters.declare_rule_parameters`) are read-only. The
stroke retiming needs the speech's intensity frames, which ``prosody_labels`` does not carry,
so this node never retimes strokes whatever ``align_beats`` says (gesture_pipeline does).
"""

import sys
import time
import warnings

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, Int32MultiArray

from gesture_synth.errors import GestureSynthError
from gesture_synth.synthesis.label_stream import LabelStreamDecoder
from gesture_synth.synthesis.live import split_lag
from gesture_synth.synthesis.stream_policy import warm_up
from gesture_synth.timing import D_MAX_FRAMES
from gesture_synth.nodes.messages import msg_to_envelope, msg_to_labels
from gesture_synth.nodes.bridge.callbacks import guarded
from gesture_synth.nodes.bridge.gesture_output import GestureOutput
from gesture_synth.nodes.bridge.parameters import (declare_end_idle, declare_model_parameters,
                                                   declare_niceness, declare_remember_voice,
                                                   describe)
from gesture_synth.nodes.bridge.qos import PROSODY_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run


class DecoderNode(LoggingBridge, Node):
    """Prosody labels in; gesture_trajectory and gesture_phrases out."""

    def __init__(self, **kwargs):
        super().__init__('decoder_node', **kwargs)
        self.synth, self.lag_s, budget = declare_model_parameters(self)
        declare_niceness(self)
        self.declare_parameter('max_gap_frames', D_MAX_FRAMES, describe(
            'Longest frame gap filled with the last label; longer ones restart the decoder.',
            lo=0, hi=100000))
        self.end_idle_s = declare_end_idle(self, min(0.5, 0.5 * self.lag_s), self.lag_s,
                                           'labels')
        self.out = GestureOutput(self, self.synth)
        self.decode_lag = split_lag(budget)[1]
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            warm_up(self.synth, split_lag(budget)[0], self.decode_lag, self.out.retarget)
        self.decoding = LabelStreamDecoder(self.synth, self.decode_lag, self.lag_s,
                                           self.get_parameter('max_gap_frames').value,
                                           self.end_idle_s,
                                           remember_voice=declare_remember_voice(self))
        self.stats = self.decoding.stats
        self.create_subscription(Int32MultiArray, 'prosody_labels', self._on_labels,
                                 PROSODY_QOS)
        self.create_subscription(Float64MultiArray, 'rhythm_envelope', self._on_envelope,
                                 PROSODY_QOS)
        self.create_timer(0.05, self._on_timer)
        self.get_logger().info(f'decoder: lag {self.decode_lag} frames (lag_s '
                               f'{self.lag_s:g} s), joints {self.out.retarget.joint_names}')

    @property
    def start_s(self) -> float:
        """Start stamp of the segment being decoded [s]; None once it is committed."""
        return self.decoding.start_s

    def _publish(self, e) -> None:
        """Publish one :class:`~gesture_synth.synthesis.label_stream.Emission`."""
        if e.begins:
            self.out.phrases.restart(e.origin)
        self.out.publish(e.trajectory, e.stamp_s)
        self.out.publish_phrases(e.segments, e.origin)

    def _on_labels(self, msg: Int32MultiArray) -> None:
        with guarded(self.out.warn, 'prosody_labels', self.decoding.abandon):
            try:
                chunk = msg_to_labels(msg)
                lag_warning = self.decoding.check(chunk)
            except GestureSynthError:
                self.stats['bad_messages'] += 1
                raise
            if lag_warning:
                self.out.warn(lag_warning)
            step, gap_warning = self.decoding.take(chunk, time.monotonic())
            if gap_warning:
                self.out.warn(gap_warning)
            self.decoding.apply(step, chunk, self._publish)

    def _on_envelope(self, msg: Float64MultiArray) -> None:
        with guarded(self.out.warn, 'rhythm_envelope', self.decoding.abandon):
            try:
                chunk = msg_to_envelope(msg)
            except GestureSynthError:
                self.stats['bad_messages'] += 1
                raise
            self.decoding.envelope(chunk)

    def _on_timer(self) -> None:
        """Commit the segment after end_idle_s without labels (its end marker was lost)."""
        with guarded(self.out.warn, 'could not finish the stream', self.decoding.abandon):
            self.decoding.idle(time.monotonic(), self._publish)


def main(args=None) -> int:
    """Run the decoder_node until shut down."""
    return run(DecoderNode, 'decoder_node', args)


if __name__ == '__main__':
    sys.exit(main())
