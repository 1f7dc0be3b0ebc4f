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

"""audio_source with the real rclpy: chunks of the right size, rate and format arrive."""

import numpy as np
import pytest
import soundfile

from rosutil import require_audio_msgs, ros_context, Spinner  # skips this module without rclpy

from rclpy.parameter import Parameter  # noqa: E402, I100

pytestmark = pytest.mark.ros


@pytest.fixture
def tone_wav(tmp_path):
    sr = 16000
    t = np.arange(int(0.6 * sr)) / sr
    y = (0.3 * np.sin(2 * np.pi * 220.0 * t) * 32767).astype(np.int16)
    path = tmp_path / 'tone.wav'
    soundfile.write(path, y, sr, subtype='PCM_16')
    return path, y, sr


def test_publishes_the_whole_file_in_chunks(tone_wav):
    msgs = require_audio_msgs()
    from gesture_synth.nodes.audio_source import AudioSource
    path, y, sr = tone_wav
    with ros_context() as ctx:
        src = AudioSource(context=ctx, parameter_overrides=[
            Parameter('file', value=str(path)), Parameter('chunk_ms', value=20.0),
            Parameter('rate_factor', value=4.0)])
        sink = rclpy_node(ctx)
        chunks, infos = [], []
        from gesture_synth.nodes.bridge.qos import AUDIO_QOS, LATCHED_QOS
        sink.create_subscription(msgs.AudioDataStamped, 'audio', chunks.append, AUDIO_QOS)
        with Spinner(ctx, src, sink) as spin:
            # the latched info reaches a subscriber that comes late, and comes again (a
            # late-joining DDS reader may get the latched sample only a heartbeat later)
            sink.create_subscription(msgs.AudioInfo, 'audio_info', infos.append, LATCHED_QOS)
            assert spin.wait_for(lambda: sum(len(c.audio.data) for c in chunks) >= 2 * len(y)
                                 and len(infos) >= 2, timeout_s=20.0)
    info = infos[0]
    assert (info.sample_rate, info.channels, info.sample_format) == (sr, 1, 'S16LE')
    sizes = [len(c.audio.data) // 2 for c in chunks]
    assert sizes[0] == 320                       # 20 ms at 16 kHz
    assert all(s == 320 for s in sizes[:-1])
    got = np.frombuffer(b''.join(c.audio.data for c in chunks), dtype='<i2')
    assert got.shape == y.shape and np.array_equal(got, y)
    stamps = np.array([c.header.stamp.sec + 1e-9 * c.header.stamp.nanosec for c in chunks])
    # stamps advance by the chunk's duration divided by rate_factor
    np.testing.assert_allclose(np.diff(stamps), 0.02 / 4.0, atol=1e-6)


def test_bad_parameter_is_refused_with_a_reason(tone_wav):
    require_audio_msgs()
    from gesture_synth.nodes.audio_source import AudioSource
    path, _, _ = tone_wav
    with ros_context() as ctx:
        src = AudioSource(context=ctx, parameter_overrides=[Parameter('file', value=str(path))])
        try:
            result, = src.set_parameters([Parameter('rate_factor', value=0.0)])
            assert not result.successful and result.reason
            result, = src.set_parameters([Parameter('chunk_ms', value=40.0)])
            assert result.successful
            assert src.chunk_frames == 640
        finally:
            src.destroy_node()


def test_missing_file_parameter_is_an_error():
    require_audio_msgs()
    from gesture_synth.nodes.audio_source import AudioSource
    with ros_context() as ctx:
        with pytest.raises(ValueError, match='file'):
            AudioSource(context=ctx)


def rclpy_node(ctx):
    """Return a plain node for subscribing in the test."""
    import rclpy
    return rclpy.create_node('test_sink', context=ctx)
