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

"""mic_source: a microphone as an audio source (the optional ``mic`` extra, sounddevice).

Publishes what the default (or the named) input device records on ``audio``
(audio_common_msgs/AudioDataStamped, S16LE, one chunk per ``chunk_ms``; the stamp is the
time of the chunk's first sample on the stream's clock) and its format on ``audio_info``
(transient-local, repeated), exactly like :mod:`audio_source` does for a file, so that prosody_node
and gesture_pipeline take either. ros-drivers' ``audio_capture_node`` does the same job in C++
(see launch/audio_capture_to_rviz.launch.py).
"""

import queue
import sys

from audio_common_msgs.msg import AudioDataStamped
import numpy as np
from rclpy.node import Node

from gesture_synth.audio.io import MAX_CHANNELS, MAX_RATE_HZ, MIN_RATE_HZ
from gesture_synth.nodes.bridge.audio_info import latched_audio_info
from gesture_synth.nodes.bridge.conversions import to_time_msg
from gesture_synth.nodes.bridge.parameters import describe
from gesture_synth.nodes.bridge.qos import AUDIO_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run


def open_input(device, sample_rate: int, channels: int, blocksize: int, sink):
    """Open and start a sounddevice input stream whose blocks go to ``sink(block)``.

    Raises ValueError with what to do when sounddevice, PortAudio or an input device is
    missing.
    """
    try:
        import sounddevice
    except (ImportError, OSError) as exc:
        raise ValueError(f'mic_source needs sounddevice and PortAudio ({exc}): pip install '
                         '"gesture_synth[mic]" and apt-get install libportaudio2, or play a '
                         'file with audio_source.') from exc
    try:
        stream = sounddevice.InputStream(
            device=device or None, samplerate=sample_rate, channels=channels, dtype='int16',
            blocksize=blocksize, callback=lambda data, frames, t, status: sink(data.copy()))
        stream.start()
    except (sounddevice.PortAudioError, ValueError) as exc:
        raise ValueError(f'no audio input device could be opened ({exc}): plug in a '
                         'microphone, choose one with device:=NAME (python -m sounddevice '
                         'lists them), or play a file with audio_source.') from exc
    return stream


class MicSource(LoggingBridge, Node):
    """Publish microphone audio in chunks, with its format latched on ``audio_info``."""

    def __init__(self, **kwargs):
        super().__init__('mic_source', **kwargs)
        self.declare_parameter('device', '', describe('Input device name or index ('' = the '
                                                      'default; read-only).', read_only=True))
        self.declare_parameter('sample_rate', 16000, describe(
            'Recording rate [Hz] (read-only).', lo=MIN_RATE_HZ, hi=MAX_RATE_HZ, read_only=True))
        self.declare_parameter('channels', 1, describe('Channels (read-only).', lo=1,
                                                       hi=MAX_CHANNELS, read_only=True))
        self.declare_parameter('chunk_ms', 20.0, describe('Chunk length [ms] (read-only).',
                                                          lo=5.0, hi=500.0, read_only=True))
        self.declare_parameter('frame_id', 'audio', describe('header.frame_id of the chunks.'))
        self._rate = int(self.get_parameter('sample_rate').value)
        self._channels = int(self.get_parameter('channels').value)
        block = max(1, int(round(self.get_parameter('chunk_ms').value * 1e-3 * self._rate)))
        self._blocks = queue.Queue()
        self._pub = self.create_publisher(AudioDataStamped, 'audio', AUDIO_QOS)
        self._stream = open_input(self.get_parameter('device').value, self._rate,
                                  self._channels, block, self._blocks.put)
        latched_audio_info(self, self._rate, self._channels)
        self._start_s = self.get_clock().now().nanoseconds * 1e-9
        self._n = 0
        self._timer = self.create_timer(block / self._rate / 2, self._drain)
        device = self.get_parameter('device').value or 'the default input'
        self.get_logger().info(f'mic_source: recording {device} at {self._rate} Hz, '
                               f'{self._channels} channel(s), {block} frames a chunk')

    def _drain(self) -> None:
        """Publish every block the device delivered since the last call."""
        while not self._blocks.empty():
            data = self._blocks.get_nowait()
            msg = AudioDataStamped()
            msg.header.stamp = to_time_msg(self._start_s + self._n / self._rate)
            msg.header.frame_id = self.get_parameter('frame_id').value
            msg.audio.data = np.ascontiguousarray(data, dtype='<i2').tobytes()
            self._pub.publish(msg)
            self._n += len(data)

    def destroy_node(self):
        """Stop the recording and the logging bridge, then destroy the node."""
        if getattr(self, '_stream', None) is not None:
            self._stream.stop()
            self._stream.close()
        return super().destroy_node()


def main(args=None) -> int:
    """Run the mic_source node until shut down."""
    return run(MicSource, 'mic_source', args)


if __name__ == '__main__':
    sys.exit(main())
