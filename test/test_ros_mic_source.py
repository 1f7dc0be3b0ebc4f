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

"""mic_source with the real sounddevice/PortAudio: publishes a device, or says clearly why not."""

import pytest
from rosutil import require_audio_msgs, ros_context, Spinner


def input_devices():
    sounddevice = pytest.importorskip('sounddevice')
    try:
        return [d for d in sounddevice.query_devices() if d['max_input_channels'] > 0]
    except sounddevice.PortAudioError:
        return []


@pytest.mark.ros
def test_microphone_or_a_clear_message():
    msgs = require_audio_msgs()
    from gesture_synth.nodes.mic_source import MicSource
    from gesture_synth.nodes.bridge.qos import AUDIO_QOS
    with ros_context() as ctx:
        if not input_devices():
            with pytest.raises(ValueError, match='no audio input device'):
                MicSource(context=ctx)
            return
        src = MicSource(context=ctx)
        import rclpy
        sink = rclpy.create_node('mic_sink', context=ctx)
        chunks = []
        sink.create_subscription(msgs.AudioDataStamped, 'audio', chunks.append, AUDIO_QOS)
        with Spinner(ctx, src, sink) as spin:
            assert spin.wait_for(lambda: len(chunks) >= 5, timeout_s=10.0)
    assert all(len(c.audio.data) == 2 * 320 for c in chunks)
