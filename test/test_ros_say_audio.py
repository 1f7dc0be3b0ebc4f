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

"""The say action through the loudspeaker: speech_gestures -> audio_player -> a null sink.

Two queued goals (espeak-ng WAVs as goal audio) are said; the sink's monitor is recorded.
Each utterance's sound is found in the recording by the envelope of its WAV, anywhere in
it: both are heard, whole and in order, none of their chunks dropped, and the arms moved
for each. How close the sound is to the motion is
benchmarks/bench_audio_sync.py's, not asserted here.
"""

import numpy as np
import pytest
import soundfile

from conftest import espeak, require
from rosutil import require_audio_msgs, ros_context, spawn_node, stop_nodes  # needs rclpy
from soundserver import SINK_RATE, SinkRecorder
from test_ros_say import _ready, _t, Graph, MultiSpinner

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ENV_RATE = 1000                              # envelopes compared at 1 kHz
TEXTS = ['Hello, I am your robot.', 'Nice to meet you.']


def _envelope(x: np.ndarray, rate: int) -> np.ndarray:
    """Return the 2 ms moving RMS of x, sampled at ENV_RATE."""
    n = max(1, int(0.002 * rate))
    env = np.sqrt(np.convolve(x * x, np.ones(n) / n, mode='same'))
    return env[::max(1, rate // ENV_RATE)][:int(len(x) * ENV_RATE / rate)]


def _find(recorded: np.ndarray, said: np.ndarray) -> tuple:
    """Return (index, correlation) of where the envelope ``said`` best fits ``recorded``."""
    corr = np.correlate(recorded - recorded.mean(), said - said.mean(), mode='valid')
    k = int(np.argmax(corr))
    part = recorded[k:k + len(said)]
    if np.ptp(part) == 0.0:
        return k, 0.0                                   # silence there: not heard
    return k, float(np.corrcoef(part, said)[0, 1])


def test_both_utterances_are_heard_whole_and_in_order(pulse_server, tmp_path):
    # the loudspeaker in a process of its own, as launched: in this one the say node's
    # planning held the GIL and its callbacks underran (27 chunks late at a load of 30)
    require_audio_msgs()
    require('sounddevice', 'pip install "gesture_synth[speaker]"')
    from diagnostic_msgs.msg import DiagnosticArray
    log = tmp_path / 'audio_player.log'
    proc = spawn_node('audio_player', {'playout_delay_s': 1.0, 'sample_rate': 22050,
                                       'diagnostics_period_s': 0.2}, log, '/')
    diagnostics, said, results = [], [], []
    try:
        with ros_context() as ctx:
            g = Graph(ctx, gap_s=0.6)

            def on_diagnostics(msg) -> None:
                # the loudspeaker's own status; the player node in this graph reports there too
                values = {kv.key: kv.value for kv in msg.status[0].values}
                if 'chunks_pushed' in values:
                    diagnostics.append(values)
            g.probe.create_subscription(DiagnosticArray, 'diagnostics', on_diagnostics, 10)
            with MultiSpinner(ctx, *g.nodes) as spin, SinkRecorder(pulse_server) as rec:
                _ready(spin, g)
                assert spin.wait_for(lambda: diagnostics, 60.0), log.read_text()
                # the loudspeaker's audio subscription is matched too (the probe's is one)
                assert spin.wait_for(lambda: g.say._audio_pub.get_subscription_count() >= 2,
                                     60.0), log.read_text()
                for text in TEXTS:
                    y, rate = soundfile.read(str(espeak(tmp_path / 'say.wav', text)),
                                             dtype='int16')
                    said.append(_envelope(y / 32768.0, rate))
                    results.append(g.send(spin, audio=y.tobytes(), sample_rate=rate,
                                          channels=1, sample_format='S16LE')[1])
                res_a, res_b = results
                assert spin.wait_for(lambda: res_a.done() and res_b.done(), 60.0)
                b = res_b.result().result
                assert spin.wait_for(lambda: _t(g.states[-1].header.stamp) > _t(b.start)
                                     + b.duration_s + 1.5, 30.0)
                n = diagnostics[-1]['chunks_pushed']
                assert spin.wait_for(lambda: diagnostics[-1]['queued_s'] == '0'
                                     and diagnostics[-1]['chunks_pushed'] == n, 30.0)
    finally:
        assert stop_nodes([proc]) == [0], log.read_text()
    stats = diagnostics[-1]
    recorded = _envelope(rec.samples, SINK_RATE)
    found = []
    for r, envelope in zip((res_a.result().result, res_b.result().result), said):
        found.append(_find(recorded, envelope))
        stamps = np.array([_t(m.header.stamp) for m in g.states])
        pos = np.array([m.position for m in g.states])
        during = (stamps >= _t(r.start)) & (stamps < _t(r.start) + r.duration_s + 1.0)
        assert np.ptp(pos[during], axis=0).max() > 0                 # the arms moved
    (at_a, corr_a), (at_b, corr_b) = found
    assert corr_a > 0.8 and corr_b > 0.8, f"{found} {stats}"         # each heard, whole
    assert at_b > at_a                                               # in order
    assert int(stats['chunks_played']) == int(stats['chunks_pushed']) > 0, stats
