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

"""audio_player: the loudspeaker; each audio chunk heard at its stamp + ``playout_delay_s``.

Subscribes ``audio`` (``audio_common_msgs/AudioDataStamped``, or plain ``AudioData`` with
``stamped:=false``, which is stamped on arrival) and ``audio_info``, and plays the chunks,
mixed to mono at their own rate, through PortAudio (sounddevice; the ``speaker`` extra).
A chunk stamped t is heard at t + ``lag_s`` + ``playout_delay_s``: the output stream's DAC
time places it (:mod:`gesture_synth.audio.dac_clock`, :mod:`gesture_synth.audio.playout`
decide everything); give player_node the same ``delay_s`` and the arms move with the sound
as it is heard. ``lag_s`` is how long the motion follows its speech's stamps (the live
chain's lag, 0 for the say action). Frames between chunks are silence; a chunk too late
for its time is dropped, never played late (a throttled warning says how to avoid it).

Publishes ``diagnostics`` (``diagnostic_msgs/DiagnosticArray``) every
``diagnostics_period_s``: the measured output latency (callback to DAC), the latency the
device reports, and the counts of chunks played and dropped by reason. Without sounddevice,
PortAudio or an output device it says so in one line and runs on, silent, so that the rest
of the chain does.
"""

import sys

from audio_common_msgs.msg import AudioData, AudioDataStamped, AudioInfo
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from gesture_synth.audio.io import (MAX_CHANNELS, MAX_RATE_HZ, MIN_RATE_HZ, pcm_to_float,
                                    PCM_FORMATS)
from gesture_synth.audio.playout import ArrivalStamper, DROP_REASONS, DropReport
from gesture_synth.audio.speaker import check_latency, LATENCY_S, NoOutput, Speaker
from gesture_synth.errors import ParameterError
from gesture_synth.nodes.messages import check_stamp
from gesture_synth.nodes.bridge.audio_info import audio_info_format
from gesture_synth.nodes.bridge.callbacks import guarded, throttled_warn
from gesture_synth.nodes.bridge.conversions import from_time_msg
from gesture_synth.nodes.bridge.parameters import describe, LAG_RANGE
from gesture_synth.nodes.bridge.qos import AUDIO_INFO_SUB_QOS, AUDIO_SUB_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run
from gesture_synth.synthesis.stream_policy import clean_samples

NODE_NAME = 'audio_player'


class AudioPlayer(LoggingBridge, Node):
    """Play timed audio chunks on the default (or the named) output device."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        d = self.declare_parameter
        d('device', '', describe("Output device ('' = the default; python -m sounddevice lists "
                                 'them); read-only.', read_only=True))
        d('playout_delay_s', 0.25, describe(
            'A chunk is heard this long after its stamp (+ lag_s) [s]: more than its arrival '
            "delay plus the device's output latency; player_node's delay_s must be the same; "
            'read-only.', lo=0.0, hi=10.0, read_only=True))
        d('output_latency_s', LATENCY_S, describe(
            'Output buffer asked of the device [s]: deeper rides out a starved callback; '
            'under playout_delay_s; read-only.', lo=0.005, hi=2.0, read_only=True))
        d('lag_s', 0.0, describe(
            "How long the motion follows its speech's stamps [s]: the live chain's lag_s, 0 "
            'for the say action; read-only.', lo=0.0, hi=LAG_RANGE[1], read_only=True))
        d('stamped', True, describe('audio is AudioDataStamped (true) or AudioData, stamped '
                                    'on arrival (false); read-only.', read_only=True))
        d('sample_rate', 16000, describe('Audio rate [Hz] until audio_info arrives; '
                                         'read-only.', lo=MIN_RATE_HZ, hi=MAX_RATE_HZ,
                                         read_only=True))
        d('channels', 1, describe('Interleaved channels until audio_info arrives; read-only.',
                                  lo=1, hi=MAX_CHANNELS, read_only=True))
        d('sample_format', 'S16LE', describe(
            f'PCM format until audio_info arrives: one of {", ".join(PCM_FORMATS)}; '
            'read-only.', read_only=True))
        d('diagnostics_period_s', 1.0, describe('Period of the diagnostics [s].', lo=0.05,
                                                hi=60.0))
        get = self.get_parameter
        check_latency(get('output_latency_s').value, get('playout_delay_s').value)
        self.delay_s = float(get('playout_delay_s').value) + float(get('lag_s').value)
        self.warn = throttled_warn(self)
        self.format = (int(get('sample_rate').value), int(get('channels').value),
                       str(get('sample_format').value).upper())
        if self.format[2] not in PCM_FORMATS:
            raise ParameterError(f'sample_format={self.format[2]!r} must be one of '
                                 f'{", ".join(PCM_FORMATS)}.')
        self.output = None          # the open Speaker, or None (no device)
        self.problem = ''           # why there is no sound, in one line
        self._drops = DropReport()
        self._open(self.format[0])
        self._arrivals = ArrivalStamper(self.format[0])
        stamped = bool(get('stamped').value)
        self.create_subscription(AudioDataStamped if stamped else AudioData, 'audio',
                                 self._on_audio, AUDIO_SUB_QOS)
        self.create_subscription(AudioInfo, 'audio_info', self._on_info, AUDIO_INFO_SUB_QOS)
        self._diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_timer(float(get('diagnostics_period_s').value), self._on_timer)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _open(self, rate: int) -> None:
        """Open the output stream at ``rate`` (closing the one before); log why not."""
        if self.output is not None:
            self.output.close()
            self.output = None
        try:
            self.output = Speaker(self.get_parameter('device').value, rate, self._now_s,
                                  float(self.get_parameter('output_latency_s').value))
        except NoOutput as exc:
            self.problem = str(exc)
            self.get_logger().error(f'{exc}: playing nothing; the rest of the chain runs on')
            return
        self.problem = ''
        self.get_logger().info(f'playing audio on {self.output.name} at {rate} Hz, '
                               f'{self.delay_s:g} s after the stamps '
                               f'(device latency {self.output.reported_latency_s * 1e3:.0f} ms)')

    def _on_info(self, msg: AudioInfo) -> None:
        with guarded(self.warn, 'audio_info'):
            try:
                fmt = audio_info_format(msg)
            except ParameterError as exc:
                self.warn(f'{exc}; keeping {self.format}')
                return
            if fmt == self.format:
                return
            old, self.format = self.format, fmt
            if fmt[0] != old[0]:
                self._arrivals = ArrivalStamper(fmt[0])
                if self.output is not None:
                    self._open(fmt[0])

    def _on_audio(self, msg) -> None:
        with guarded(self.warn, 'dropped an audio chunk'):
            now = self._now_s()
            data = msg.audio.data if hasattr(msg, 'audio') else msg.data
            if not len(data):
                return                              # nothing to play
            rate, channels, sample_format = self.format
            x, _, _ = clean_samples(pcm_to_float(bytes(data), sample_format, channels))
            stamp = 0.0
            if hasattr(msg, 'header'):
                stamp = check_stamp(from_time_msg(msg.header.stamp), 'header.stamp')
            if stamp == 0.0:                        # unstamped: on arrival, back to back
                stamp = self._arrivals.stamp(now, len(x))
            if self.output is not None:
                self.output.queue.push(stamp + self.delay_s, x, now)

    def _on_timer(self) -> None:
        with guarded(self.warn, 'diagnostics failed'):
            self._warn_drops()
            self._diag.publish(self.diagnostics())

    def _warn_drops(self) -> None:
        if self.output is None:
            return
        warning = self._drops.check(self.output.queue.stats, self.delay_s,
                                    self.output.clock.latency_s,
                                    self.output.reported_latency_s)
        if warning:
            self.warn(warning)

    def diagnostics(self) -> DiagnosticArray:
        """Return the loudspeaker's state: latency, counts, or why it plays nothing."""
        out = DiagnosticArray()
        out.header.stamp = self.get_clock().now().to_msg()
        st = DiagnosticStatus(name=f'{NODE_NAME}: output', hardware_id='')
        values = {'playout_delay_s': self.delay_s, 'sample_rate': self.format[0]}
        if self.output is None:
            st.level, st.message = DiagnosticStatus.ERROR, self.problem or 'no output'
        else:
            q, clock = self.output.queue, self.output.clock
            st.hardware_id = self.output.name
            late = q.stats.dropped['late']
            st.level = DiagnosticStatus.WARN if late else DiagnosticStatus.OK
            st.message = f'{late} late chunk(s) dropped' if late else 'ok'
            values.update({'output_latency_s': clock.latency_s,
                           'reported_latency_s': self.output.reported_latency_s,
                           'chunks_pushed': q.stats.pushed, 'chunks_played': q.stats.played,
                           'underflows': self.output.underflows, 'queued_s': q.queued_s()})
            values.update({f'dropped_{r}': q.stats.dropped[r] for r in DROP_REASONS})
        st.values = [KeyValue(key=k, value='' if v is None else f'{v:g}'
                              if isinstance(v, float) else str(v)) for k, v in values.items()]
        out.status = [st]
        return out

    def destroy_node(self):
        """Close the stream, detach the logging bridge, then destroy the node."""
        if self.output is not None:
            self.output.close()
        return super().destroy_node()


def main(args=None) -> int:
    """Run the audio_player node until shut down."""
    return run(AudioPlayer, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
