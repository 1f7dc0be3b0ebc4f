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
:mod:`gesture_synth.nodes.messages`), pushes them into :class:`gesture_synth.live.LiveDecoder`
(incremental HSMM, eq. 17; causal unit selection, eq. 18-21), retargets each new stretch of
samples to the URDF joints (:class:`gesture_synth.retarget.Retargeter`) and publishes it on
``gesture_trajectory`` with header stamp = stream start + time of its first point + lag_s, so
that the player plays it in step with the speech delayed by lag_s. Each committed phrase is
also published on ``gesture_phrases`` (``std_msgs/String``, JSON ``{"class", "state",
"start_s", "duration_s"}``, times from the stream start); the decoder commits phrases later
than the motion (up to D_max = 10 s after their speech, see :class:`LiveDecoder`), so this
debugging topic trails the motion.

Resynchronisation: a frame gap (lost label messages) of up to ``max_gap_frames`` is filled
with the last label (the envelope with zeros), so the decoder's clock stays right; a longer
gap commits what the decoder holds and restarts it at the new frame. A new stream start stamp
commits the old stream and starts afresh; the end-of-stream marker commits everything.
Header fields are checked before anything is sized from them
(:mod:`gesture_synth.nodes.messages`), labels against the model's; a message that fails is
dropped with a throttled warning naming the field, and an unexpected error drops the stream,
never the node.
alpha, beta and amplitude may be changed while it runs; model, lag_s, urdf are read-only.
"""

import json
import sys
import warnings

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, Int32MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from ..errors import GestureSynthError, ParameterError
from ..live import LiveDecoder, split_lag
from ..retarget import Retargeter
from ..timing import D_MAX_FRAMES, HOP_S
from ..trajectory import Trajectory
from ..unit_selection import check_weights
from .messages import EnvelopeFeed, msg_to_envelope, msg_to_labels, SAME_START_S
from .prosody_node import declare_model_parameters, guarded, PROSODY_QOS, warm_up
from .ros_bridge import run
from .ros_bridge import (bridge_logging, describe, share_path, TRAJECTORY_QOS,
                         trajectory_to_msg, unbridge_logging)

#: A trajectory chunk starting within this of the previous one's end is joined to it [s].
JOIN_S = 0.2


class GestureOutput:
    """The output half shared by decoder_node and gesture_pipeline.

    Declares alpha, beta, amplitude (live), urdf, retarget_config, frame_id (read-only) and
    warn_period_s on ``node``; retargets trajectories and publishes them with their phrases.
    """

    def __init__(self, node: Node, synth):
        self.node, self.synth = node, synth
        d = node.declare_parameter
        d('alpha', float(synth.alpha), describe(
            'Unit-selection weight of eq. 21 (rhythm vs. duration).', lo=0.0, hi=1.0))
        d('beta', float(synth.beta), describe(
            'Unit-selection weight of eq. 21 (join cost).', lo=0.0, hi=1.0))
        d('amplitude', float(synth.amplitude), describe(
            'Gain on the motion around the pool mean pose.', lo=0.0, hi=2.0))
        d('urdf', '', describe("URDF to retarget to ('' = urdf/avatar.urdf); read-only.",
                               read_only=True))
        d('retarget_config', '', describe(
            "Retargeting YAML ('' = config/retarget.yaml); read-only.", read_only=True))
        d('frame_id', '', describe('header.frame_id of gesture_trajectory.'))
        if not node.has_parameter('warn_period_s'):
            d('warn_period_s', 2.0, describe('Shortest time between two warnings of a kind [s].',
                                             lo=0.0, hi=60.0))
        self.apply_weights()
        urdf = node.get_parameter('urdf').value or share_path('urdf/avatar.urdf')
        config = node.get_parameter('retarget_config').value or share_path(
            'config/retarget.yaml')
        self.retarget = Retargeter.from_yaml(config, urdf)
        self.selectors = []                 # live selectors whose weights follow alpha/beta
        self._traj_pub = node.create_publisher(JointTrajectory, 'gesture_trajectory',
                                               TRAJECTORY_QOS)
        self._phrase_pub = node.create_publisher(String, 'gesture_phrases', TRAJECTORY_QOS)
        self._last = None                   # (absolute time [s], URDF pose) last published
        self.next_phrase = 0                # frames before this are published
        self.n_phrases = 0
        self.n_published = 0
        node.add_on_set_parameters_callback(self._on_parameters)

    def apply_weights(self) -> None:
        """Copy alpha, beta, amplitude from the parameters into the synthesizer (checked)."""
        get = self.node.get_parameter
        alpha, beta = float(get('alpha').value), float(get('beta').value)
        amplitude = float(get('amplitude').value)
        check_weights(alpha, beta)
        if not 0.0 <= amplitude <= 2.0:
            raise ParameterError(f'amplitude={amplitude:g} must be in [0, 2], e.g. 1.0.')
        self.synth.alpha, self.synth.beta, self.synth.amplitude = alpha, beta, amplitude

    def warn(self, text: str) -> None:
        """Log a warning, at most once per warn_period_s for each call site."""
        self.node.get_logger().warning(text, throttle_duration_sec=float(
            self.node.get_parameter('warn_period_s').value))

    def _on_parameters(self, params) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        alpha = float(values.get('alpha', self.synth.alpha))
        beta = float(values.get('beta', self.synth.beta))
        amplitude = float(values.get('amplitude', self.synth.amplitude))
        try:
            check_weights(alpha, beta)
        except GestureSynthError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if not 0.0 <= amplitude <= 2.0:
            return SetParametersResult(successful=False,
                                       reason=f'amplitude={amplitude:g} must be in [0, 2].')
        if 'lag_s' in values and values['lag_s'] != self.synth.lag_s:
            return SetParametersResult(successful=False, reason='lag_s is fixed at start '
                                       '(restart the node with the new lag_s).')
        self.synth.alpha, self.synth.beta, self.synth.amplitude = alpha, beta, amplitude
        for sel in self.selectors:
            sel.alpha, sel.beta = alpha, beta
        return SetParametersResult(successful=True)

    def publish(self, traj: Trajectory, stamp_s: float) -> None:
        """Retarget traj (BVH channels, times from the stream start) and publish it.

        ``stamp_s`` [s] is the wall time at which ``traj`` time 0 plays.
        """
        if not len(traj):
            return
        out = self.retarget.apply(traj)
        times, pos = out.times + stamp_s, out.positions
        if self._last is not None and 0.0 < times[0] - self._last[0] <= JOIN_S:
            times = np.concatenate([[self._last[0]], times])      # seamless with the last
            pos = np.concatenate([self._last[1][None, :], pos])
        self._last = (float(times[-1]), pos[-1].copy())
        joined = Trajectory(out.joint_names, times - times[0], pos)
        self._traj_pub.publish(trajectory_to_msg(
            joined, float(times[0]), self.node.get_parameter('frame_id').value))
        self.n_published += 1

    def publish_phrases(self, segments, offset_frames: int = 0) -> None:
        """Publish committed phrases ``(state, start_frame, n_frames)`` as JSON strings.

        ``segments`` may repeat phrases already published (a window of the recent ones):
        only those starting after the last published one go out.
        """
        names = list(self.synth.model.class_names)
        for state, start, n in segments:
            start = offset_frames + int(start)
            if start < self.next_phrase:
                continue
            self.next_phrase = start + 1
            self.n_phrases += 1
            state = int(state)
            name = names[state] if state < len(names) else str(state)
            self._phrase_pub.publish(String(data=json.dumps({
                'class': name, 'state': state, 'start_s': start * HOP_S,
                'duration_s': n * HOP_S})))


class DecoderNode(Node):
    """Prosody labels in; gesture_trajectory and gesture_phrases out."""

    def __init__(self, **kwargs):
        super().__init__('decoder_node', **kwargs)
        self._log_handler = bridge_logging(self)
        self.synth, self.lag_s, budget = declare_model_parameters(self)
        self.declare_parameter('max_gap_frames', D_MAX_FRAMES, describe(
            'Longest frame gap filled with the last label; longer ones restart the decoder.',
            lo=0, hi=100000))
        self.out = GestureOutput(self, self.synth)
        self.decode_lag = split_lag(budget)[1]
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            warm_up(self.synth, split_lag(budget)[0], self.decode_lag, self.out.retarget)
        self.stats = {'frames': 0, 'gaps': 0, 'bad_messages': 0, 'streams': 0}
        self.start_s = None              # stream start stamp; None between streams
        self.feed = EnvelopeFeed()
        self.live = None
        self.create_subscription(Int32MultiArray, 'prosody_labels', self._on_labels,
                                 PROSODY_QOS)
        self.create_subscription(Float64MultiArray, 'rhythm_envelope', self._on_envelope,
                                 PROSODY_QOS)
        self.get_logger().info(f'decoder: lag {self.decode_lag} frames (lag_s '
                               f'{self.lag_s:g} s), joints {self.out.retarget.joint_names}')

    def _begin(self, start_s: float, frame: int) -> None:
        """Start a decoder segment at absolute frame ``frame`` of the stream start_s."""
        self.start_s, self.origin, self.next_frame, self.last_label = start_s, frame, frame, 0
        origin = int(round(frame * HOP_S * 80.0))
        if self.feed.start_s is not None and abs(self.feed.start_s - start_s) < SAME_START_S:
            self.feed.restart(origin)
        else:
            self.feed = EnvelopeFeed(start_s, origin)
        self.live = LiveDecoder(self.synth, self.decode_lag, keep_s=self.lag_s)
        self.out.selectors = [self.live.selector]
        self.out.next_phrase = frame

    def _emit(self, traj: Trajectory) -> None:
        offset = self.origin * HOP_S
        self.out.publish(Trajectory(traj.joint_names, traj.times + offset, traj.positions,
                                    traj.labels), self.start_s + self.lag_s)
        self.out.publish_phrases(self.live.segments, self.origin)

    def _finish(self) -> None:
        """Commit what the decoder holds; end the segment."""
        if self.live is not None:
            self._emit(self.live.flush(end_s=(self.next_frame - self.origin) * HOP_S))
        self.live, self.start_s = None, None

    def _abandon(self) -> None:
        """Drop the segment after an unexpected error: the next stream starts afresh."""
        self.live, self.start_s = None, None
        self.feed = EnvelopeFeed()

    def _on_labels(self, msg: Int32MultiArray) -> None:
        with guarded(self.out.warn, 'prosody_labels', self._abandon):
            try:
                chunk = msg_to_labels(msg)
                n_labels = int(self.synth.model.hsmm.n_labels)
                if len(chunk.labels) and chunk.labels.max() >= n_labels:
                    raise ParameterError(f'prosody_labels data[3:] has the label '
                                         f'{chunk.labels.max()}; the model has labels '
                                         f'0..{n_labels - 1}')
            except GestureSynthError:
                self.stats['bad_messages'] += 1
                raise
            self._take_labels(chunk)

    def _take_labels(self, chunk) -> None:
        if self.start_s is not None and abs(chunk.start_s - self.start_s) >= SAME_START_S:
            self._finish()                                   # a new stream began
        if chunk.end:
            self._finish()
            return
        if self.start_s is None:
            self._begin(chunk.start_s, chunk.first)
            self.stats['streams'] += 1
        labels = np.asarray(chunk.labels, dtype=int)
        gap = chunk.first - self.next_frame
        if gap < 0:
            labels = labels[-gap:]                           # repeated frames
        elif gap > int(self.get_parameter('max_gap_frames').value):
            self.stats['gaps'] += 1
            self.out.warn(f'{gap} frames of prosody labels are missing: restarting the '
                          f'decoder at frame {chunk.first}')
            start = self.start_s
            self._finish()
            self._begin(start, chunk.first)
        elif gap > 0:
            self.stats['gaps'] += 1
            self.out.warn(f'{gap} frames of prosody labels are missing (frames '
                          f'{self.next_frame}..{chunk.first - 1}): filled with the last label')
            labels = np.concatenate([np.full(gap, self.last_label), labels])
        if not len(labels):
            return
        self.next_frame += len(labels)
        self.last_label = int(labels[-1])
        self.stats['frames'] += len(labels)
        self._emit(self.live.push(labels, self.feed.take()))

    def _on_envelope(self, msg: Float64MultiArray) -> None:
        with guarded(self.out.warn, 'rhythm_envelope', self._abandon):
            try:
                chunk = msg_to_envelope(msg)
            except GestureSynthError:
                self.stats['bad_messages'] += 1
                raise
            self._take_envelope(chunk)

    def _take_envelope(self, chunk) -> None:
        if self.feed.start_s is None or abs(self.feed.start_s - chunk.start_s) >= SAME_START_S:
            self.feed = EnvelopeFeed(chunk.start_s, chunk.first)
        self.feed.add(chunk)

    def destroy_node(self):
        """Detach the logging bridge, then destroy the node."""
        unbridge_logging(self._log_handler)
        return super().destroy_node()


def main(args=None) -> int:
    """Run the decoder_node until shut down."""
    return run(DecoderNode, 'decoder_node', args)


if __name__ == '__main__':
    sys.exit(main())
