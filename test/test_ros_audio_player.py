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

"""audio_player with the real rclpy on a real sound server (PulseAudio's null sink).

A probe publishes stamped chunks of tone bursts (and audio_info); the sink's monitor is
recorded. Checked: the sound arrives, in order, with silence between; a late chunk is
dropped and counted on ``diagnostics``; plain AudioData plays; bad messages do not stop it;
without an output device it says so in one line and runs on. No time is asserted.
"""

import time

import numpy as np
import pytest

from conftest import require
from rosutil import (require_audio_msgs, ros_context, spawn_node, Spinner,  # skips w/o rclpy
                     stop_nodes)
from soundserver import onsets, SINK_RATE, SinkRecorder

from rclpy.parameter import Parameter  # noqa: E402, I100

pytestmark = pytest.mark.ros
RATE = 22050
CHUNK = 441                                     # 20 ms


def _pcm(freq_hz: float, length_s: float) -> np.ndarray:
    t = np.arange(int(length_s * RATE)) / RATE
    return (0.5 * 32767 * np.sin(2 * np.pi * freq_hz * t)).astype('<i2')


def _pitch(x: np.ndarray) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    return float(np.fft.rfftfreq(len(x), 1 / SINK_RATE)[np.argmax(spectrum)])


class Probe:
    """A node that publishes audio and audio_info and keeps the diagnostics it hears."""

    def __init__(self, ctx, stamped: bool = True):
        import rclpy
        from audio_common_msgs.msg import AudioData, AudioDataStamped, AudioInfo
        from diagnostic_msgs.msg import DiagnosticArray
        from gesture_synth.nodes.bridge.qos import AUDIO_QOS, LATCHED_QOS
        self.node = rclpy.create_node('audio_probe', context=ctx)
        self.stamped = stamped
        self.audio = self.node.create_publisher(AudioDataStamped if stamped else AudioData,
                                                'audio', AUDIO_QOS)
        self.info = self.node.create_publisher(AudioInfo, 'audio_info', LATCHED_QOS)
        self.info_msg = AudioInfo(channels=1, sample_rate=RATE, sample_format='S16LE',
                                  coding_format='wave')
        self.diagnostics = []
        self.node.create_subscription(DiagnosticArray, 'diagnostics', self.diagnostics.append,
                                      10)

    def values(self) -> dict:
        """Return the key-values of the last diagnostics heard."""
        return {kv.key: kv.value for kv in self.diagnostics[-1].status[0].values}

    def send(self, pcm: np.ndarray, start_s: float) -> int:
        """Publish pcm in 20 ms chunks stamped from start_s; return the number of chunks."""
        from audio_common_msgs.msg import AudioData, AudioDataStamped
        from gesture_synth.nodes.bridge.conversions import to_time_msg
        n = 0
        for k in range(0, len(pcm), CHUNK):
            data = pcm[k:k + CHUNK].tobytes()
            if self.stamped:
                msg = AudioDataStamped()
                msg.header.stamp = to_time_msg(start_s + k / RATE)
                msg.audio.data = data
            else:
                msg = AudioData(data=data)
            self.audio.publish(msg)
            n += 1
        return n


def _player(ctx, **params):
    from gesture_synth.nodes.audio_player import AudioPlayer
    defaults = {'playout_delay_s': 0.3, 'sample_rate': RATE, 'diagnostics_period_s': 0.2}
    defaults.update(params)
    return AudioPlayer(context=ctx, parameter_overrides=[Parameter(k, value=v)
                                                         for k, v in defaults.items()])


@pytest.fixture(autouse=True)
def _needs(pulse_server):
    require_audio_msgs()
    require('sounddevice', 'pip install "gesture_synth[speaker]"')


def test_chunks_play_in_order_with_silence_between_and_late_ones_are_dropped(pulse_server):
    with ros_context() as ctx:
        player, probe = _player(ctx), Probe(ctx)
        with Spinner(ctx, player, probe.node) as spin, SinkRecorder(pulse_server) as rec:
            assert spin.wait_for(lambda: probe.audio.get_subscription_count() > 0
                                 and probe.info.get_subscription_count() > 0, 30.0)
            probe.info.publish(probe.info_msg)
            assert spin.wait_for(lambda: len(probe.diagnostics) > 1, 30.0)
            time.sleep(0.3)
            now = time.time()
            n = probe.send(_pcm(440.0, 0.2), now)
            n += probe.send(_pcm(880.0, 0.2), now + 0.6)
            probe.send(_pcm(1320.0, 0.2), now - 5.0)          # its time passed long ago
            probe.audio.publish(_odd())
            assert spin.wait_for(lambda: probe.values().get('chunks_played') == str(n)
                                 and probe.values().get('dropped_late') == '10', 30.0), \
                probe.values()
        status = probe.diagnostics[-1].status[0]
    found = onsets(rec.samples, SINK_RATE)
    assert len(found) == 2, found
    m = int(0.1 * SINK_RATE)
    heard = [_pitch(rec.samples[k + 500:k + 500 + m]) for k in found]
    np.testing.assert_allclose(heard, [440.0, 880.0], rtol=0.03)
    gap = rec.samples[found[0] + int(0.22 * SINK_RATE):found[1] - int(0.02 * SINK_RATE)]
    assert np.abs(gap).max() < 1e-3
    values = {kv.key: kv.value for kv in status.values}
    assert status.message == '10 late chunk(s) dropped'
    assert float(values['output_latency_s']) >= 0.0            # measured and published
    assert float(values['playout_delay_s']) == 0.3


def _odd():
    """Return a chunk of 3 bytes: not a whole S16LE frame (warned about, dropped)."""
    from audio_common_msgs.msg import AudioDataStamped
    msg = AudioDataStamped()
    msg.audio.data = b'\x01\x02\x03'
    return msg


def test_plain_audio_data_plays_on_arrival(pulse_server):
    with ros_context() as ctx:
        player, probe = _player(ctx, stamped=False), Probe(ctx, stamped=False)
        with Spinner(ctx, player, probe.node) as spin, SinkRecorder(pulse_server) as rec:
            assert spin.wait_for(lambda: probe.audio.get_subscription_count() > 0, 30.0)
            probe.info.publish(probe.info_msg)
            assert spin.wait_for(lambda: len(probe.diagnostics) > 1, 30.0)
            n = probe.send(_pcm(660.0, 0.2), 0.0)
            assert spin.wait_for(lambda: probe.values().get('chunks_played') == str(n), 30.0)
            time.sleep(0.1)
    found = onsets(rec.samples, SINK_RATE)
    assert len(found) == 1
    assert _pitch(rec.samples[found[0] + 500:found[0] + 500 + 4800]) == pytest.approx(
        660.0, rel=0.03)


def test_without_an_output_device_it_says_so_once_and_runs_on(tmp_path, monkeypatch):
    monkeypatch.setenv('PULSE_SERVER', f'unix:{tmp_path}/no_server')    # nothing there
    log = tmp_path / 'audio_player.log'
    proc = spawn_node('audio_player', {'diagnostics_period_s': 0.2}, log, '/no_device')
    try:
        with ros_context() as ctx:
            from diagnostic_msgs.msg import DiagnosticArray
            import rclpy
            probe = rclpy.create_node('diag_probe', namespace='/no_device', context=ctx)
            heard = []
            probe.create_subscription(DiagnosticArray, 'diagnostics', heard.append, 10)
            with Spinner(ctx, probe) as spin:
                assert spin.wait_for(lambda: len(heard) >= 2, 60.0), log.read_text()
            assert proc.poll() is None                              # it runs on
    finally:
        codes = stop_nodes([proc])
    assert codes == [0]
    status = heard[-1].status[0]
    assert status.level == status.ERROR and 'no audio output device' in status.message
    lines = [ln for ln in log.read_text().splitlines() if 'no audio output device' in ln]
    assert len(lines) == 1 and 'the rest of the chain runs on' in lines[0]


def test_parameters_of_the_yaml_are_accepted(pulse_server):
    from rosutil import yaml_parameters
    params, overrides = yaml_parameters('audio_player')
    with ros_context() as ctx:
        from gesture_synth.nodes.audio_player import AudioPlayer
        node = AudioPlayer(context=ctx, parameter_overrides=overrides)
        try:
            for key, value in params.items():
                assert node.get_parameter(key).value == value, key
            assert node.delay_s == params['playout_delay_s'] + params['lag_s']
        finally:
            node.destroy_node()


def test_a_buffer_deeper_than_the_delay_is_refused_with_a_reason():
    from gesture_synth.errors import ParameterError
    with ros_context() as ctx:
        with pytest.raises(ParameterError, match='output_latency_s=0.3 must be under '
                                                 'playout_delay_s=0.2'):
            _player(ctx, playout_delay_s=0.2, output_latency_s=0.3)
