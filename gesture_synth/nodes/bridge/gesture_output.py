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

"""The output half of decoder_node and gesture_pipeline (:class:`GestureOutput`)."""

from rcl_interfaces.msg import SetParametersResult
from trajectory_msgs.msg import JointTrajectory

from gesture_synth.errors import GestureSynthError
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.nodes.bridge.callbacks import throttled_warn
from gesture_synth.nodes.bridge.conversions import trajectory_to_msg
from gesture_synth.nodes.bridge.parameters import declare_retargeting, describe
from gesture_synth.nodes.bridge.qos import TRAJECTORY_QOS
from gesture_synth.synthesis.amplitude import check_amplitude, MAX_AMPLITUDE
from gesture_synth.synthesis.gesture_stream import ChunkJoiner, PhraseLog


class GestureOutput:
    """The output half of decoder_node and gesture_pipeline.

    Declares alpha, beta, amplitude (live), urdf, retarget_config, frame_id (read-only) and
    warn_period_s on ``node``; retargets trajectories and publishes them with their phrases
    (what is joined and which phrases go out: :mod:`gesture_synth.synthesis.gesture_stream`).
    """

    def __init__(self, node, synth):
        from std_msgs.msg import String
        self.node, self.synth = node, synth
        self.warn = throttled_warn(node)
        d = node.declare_parameter
        d('alpha', float(synth.alpha), describe(
            'Unit-selection weight of eq. 21 (rhythm vs. duration).', lo=0.0, hi=1.0))
        d('beta', float(synth.beta), describe(
            'Unit-selection weight of eq. 21 (join cost).', lo=0.0, hi=1.0))
        d('amplitude', float(synth.amplitude), describe(
            'Gain on the motion around the pool mean pose.', lo=0.0, hi=MAX_AMPLITUDE))
        d('frame_id', '', describe('header.frame_id of gesture_trajectory.'))
        self._set_weights(float(node.get_parameter('alpha').value),
                          float(node.get_parameter('beta').value),
                          float(node.get_parameter('amplitude').value))
        self.retarget = declare_retargeting(node)
        self._traj_pub = node.create_publisher(JointTrajectory, 'gesture_trajectory',
                                               TRAJECTORY_QOS)
        self._phrase_pub = node.create_publisher(String, 'gesture_phrases', TRAJECTORY_QOS)
        self.joiner = ChunkJoiner()
        self.phrases = PhraseLog(synth.model.class_names)
        self.n_published = 0
        node.add_on_set_parameters_callback(self._on_parameters)

    def _set_weights(self, alpha: float, beta: float, amplitude: float) -> None:
        """Check alpha, beta, amplitude and give them to the synthesizer (their one home)."""
        from gesture_synth.synthesis.unit_selection import check_weights
        check_weights(alpha, beta)
        amplitude = check_amplitude(amplitude)
        self.synth.alpha, self.synth.beta, self.synth.amplitude = alpha, beta, amplitude

    def _on_parameters(self, params) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        if 'lag_s' in values and values['lag_s'] != self.synth.lag_s:
            return SetParametersResult(successful=False, reason='lag_s is fixed at start '
                                       '(restart the node with the new lag_s).')
        try:
            self._set_weights(float(values.get('alpha', self.synth.alpha)),
                              float(values.get('beta', self.synth.beta)),
                              float(values.get('amplitude', self.synth.amplitude)))
        except GestureSynthError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def publish(self, traj: Trajectory, stamp_s: float) -> None:
        """Retarget traj (BVH channels, times from the stream start) and publish it.

        ``stamp_s`` [s] is the wall time at which ``traj`` time 0 plays.
        """
        if not len(traj):
            return
        start_s, joined = self.joiner.join(self.retarget.apply(traj), stamp_s)
        self._traj_pub.publish(trajectory_to_msg(
            joined, start_s, self.node.get_parameter('frame_id').value))
        self.n_published += 1

    def publish_phrases(self, segments, offset_frames: int = 0) -> None:
        """Publish committed phrases ``(state, start_frame, n_frames)`` as JSON strings.

        ``segments`` may repeat phrases already published (a window of the recent ones):
        only those starting after the last published one go out.
        """
        import json
        from std_msgs.msg import String
        for phrase in self.phrases.new(segments, offset_frames):
            self._phrase_pub.publish(String(data=json.dumps(phrase)))

    @property
    def n_phrases(self) -> int:
        """Phrases published."""
        return self.phrases.count
