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

"""The audio format on the wire: ``audio_info`` (``audio_common_msgs/AudioInfo``) out and in."""

from gesture_synth.errors import ParameterError
from gesture_synth.nodes.bridge.qos import LATCHED_QOS


#: Period of the audio_info repetition [s]: bounds how long a new subscriber lacks it.
INFO_PERIOD_S = 0.5


def latched_audio_info(node, sample_rate: int, channels: int):
    """Publish the S16LE format on ``audio_info`` (latched) now and every INFO_PERIOD_S.

    Fast DDS often hands a latched sample to a subscriber that matched after it was written
    only at the writer's next heartbeat: it came 3 s after the first audio chunk in 7 of 12
    audio_source starts measured here, and until it comes prosody_node decodes the chunks
    with the previous source's format. Repeated, it comes within about INFO_PERIOD_S
    (at most 0.48 s in the same 12 starts). Returns ``send()``, which publishes it once more
    (a source calls it when the chain has matched: a new sample goes out at once).
    """
    from audio_common_msgs.msg import AudioInfo
    pub = node.create_publisher(AudioInfo, 'audio_info', LATCHED_QOS)
    msg = AudioInfo(channels=int(channels), sample_rate=int(sample_rate),
                    sample_format='S16LE', bitrate=0, coding_format='wave')

    def send() -> None:
        pub.publish(msg)
    send()
    node.create_timer(INFO_PERIOD_S, send)
    return send


#: coding_format values of AudioInfo that mean raw PCM.
RAW_CODINGS = ('', 'wave', 'wav', 'raw', 'pcm')


def audio_info_format(msg) -> tuple:
    """Return (sample_rate, channels, sample_format) of an AudioInfo; ParameterError if bad.

    The header's limits are the PCM ones of :func:`gesture_synth.audio.io.check_pcm_format`
    (the one home of them); only raw PCM codings are taken.
    """
    from gesture_synth.audio.io import check_pcm_format
    from gesture_synth.errors import AudioError
    try:
        fmt = check_pcm_format(int(msg.sample_rate), int(msg.channels), msg.sample_format)
    except AudioError as exc:
        raise ParameterError(f'ignored audio_info: {exc}') from None
    if str(msg.coding_format).lower() not in RAW_CODINGS:
        raise ParameterError(f'ignored audio_info: coding_format={msg.coding_format!r} (need '
                             "raw PCM: set the capture node's format to 'wave')")
    return fmt
