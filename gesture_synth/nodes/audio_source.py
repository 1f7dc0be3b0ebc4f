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

"""audio_source: play a WAV/FLAC file onto the `audio` topic at real-time pace.

Publishes ``audio_common_msgs/AudioDataStamped`` chunks of interleaved S16LE samples on
``audio`` (header stamp = wall time of the chunk's first sample) and a latched
``audio_common_msgs/AudioInfo`` on ``audio_info``, as audio_common's capture node does, so
that the rest of the graph cannot tell a file from a microphone.
The info is repeated every ``INFO_PERIOD_S``
(:func:`gesture_synth.nodes.bridge.audio_info.latched_audio_info`, which says why). Playing
starts only once the chain downstream has subscribed (``wait_for_subscribers``, or after
``wait_timeout_s`` with a warning: :class:`gesture_synth.nodes.bridge.chain_gate.ChainGate`),
so that its first words are not spoken to nodes still starting.
"""

import sys
import time

from audio_common_msgs.msg import AudioDataStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
import soundfile

from gesture_synth.audio.file_pacing import FilePacer
from gesture_synth.nodes.bridge.audio_info import latched_audio_info
from gesture_synth.nodes.bridge.chain_gate import ChainGate
from gesture_synth.nodes.bridge.conversions import to_time_msg
from gesture_synth.nodes.bridge.parameters import describe
from gesture_synth.nodes.bridge.qos import AUDIO_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run

#: Topics whose subscribers mean the chain is up, by default (config/gesture_synth.yaml
#: names the whole chain).
CHAIN_TOPICS = ['audio']
#: After the chain is ready, audio_info is sent again and the audio waits this long [s]: a
#: reader may match its writer a little after the writer has matched it.
SETTLE_S = 0.2


class AudioSource(LoggingBridge, Node):
    """Publish a sound file in chunks at real-time pace (``rate_factor`` times faster)."""

    def __init__(self, **kwargs):
        super().__init__('audio_source', **kwargs)
        self.declare_parameter('file', '', describe('WAV/FLAC file to play (read-only).',
                                                    read_only=True))
        self.declare_parameter('chunk_ms', 20.0, describe(
            'Length of one published chunk [ms].', lo=1.0, hi=1000.0))
        self.declare_parameter('loop', False, describe('Start again at the end of the file.'))
        self.declare_parameter('rate_factor', 1.0, describe(
            'Playback speed: 1 = real time, 2 = twice as fast (for tests).', lo=0.01, hi=100.0))
        self.declare_parameter('frame_id', 'audio', describe('header.frame_id of the chunks.'))
        path = self.get_parameter('file').value
        if not path:
            raise ValueError('audio_source needs the parameter file:=<a WAV or FLAC file>.')
        self._samples, self._rate = soundfile.read(path, dtype='int16', always_2d=True)
        self._channels = self._samples.shape[1]
        self._pacer = FilePacer(self._samples, self._rate,
                                float(self.get_parameter('chunk_ms').value) * 1e-3,
                                float(self.get_parameter('rate_factor').value))
        self._pub = self.create_publisher(AudioDataStamped, 'audio', AUDIO_QOS)
        self._send_info = latched_audio_info(self, self._rate, self._channels)
        self._gate = ChainGate(self, CHAIN_TOPICS, {'audio': self._pub})
        self._play_after = None     # monotonic time the first chunk may go [s]
        self._timer = None
        self._restart_timer()
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(f'playing {path}: {len(self._samples) / self._rate:.2f} s, '
                               f'{self._rate} Hz, {self._channels} channel(s)')

    @property
    def chunk_frames(self) -> int:
        """Samples (per channel) in one chunk."""
        return self._pacer.chunk_frames

    def _restart_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = self.create_timer(self._pacer.period_s, self._tick)

    def _on_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == 'chunk_ms' and not 1.0 <= float(p.value) <= 1000.0:
                return SetParametersResult(successful=False,
                                           reason=f'chunk_ms={p.value} must be in [1, 1000].')
            if p.name == 'rate_factor' and not 0.01 <= float(p.value) <= 100.0:
                return SetParametersResult(successful=False,
                                           reason=f'rate_factor={p.value} must be in '
                                                  '[0.01, 100].')
        for p in params:
            if p.name == 'chunk_ms':
                self._pacer.chunk_s = float(p.value) * 1e-3
            elif p.name == 'rate_factor':
                self._pacer.rate_factor = float(p.value)
        if any(p.name in ('chunk_ms', 'rate_factor') for p in params):
            self._restart_timer()
        return SetParametersResult(successful=True)

    def _waiting(self) -> bool:
        """Return True until the chain is ready and SETTLE_S has passed (see ChainGate)."""
        if self._play_after is None:
            if not self._gate.ready():
                return True
            self._send_info()                   # a fresh sample, not the latched one
            self._play_after = time.monotonic() + SETTLE_S
        return time.monotonic() < self._play_after

    def _tick(self) -> None:
        """Publish the chunks that are due (:class:`FilePacer`); stop at the end of the file."""
        if self._waiting():
            return
        chunks = self._pacer.due(self.get_clock().now().nanoseconds * 1e-9,
                                 loop=self.get_parameter('loop').value)
        if self._pacer.ended:
            self.destroy_timer(self._timer)
            self.get_logger().info('end of file')
            return
        for stamp, chunk in chunks:
            msg = AudioDataStamped()
            msg.header.stamp = to_time_msg(stamp)
            msg.header.frame_id = self.get_parameter('frame_id').value
            msg.audio.data = np.ascontiguousarray(chunk, dtype='<i2').tobytes()
            self._pub.publish(msg)


def main(args=None) -> int:
    """Run the audio_source node until shut down."""
    return run(AudioSource, 'audio_source', args)


if __name__ == '__main__':
    sys.exit(main())
