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

"""The core's Speaker on a real sound server (PulseAudio's null sink), without ROS.

Tone bursts of distinct pitches are queued for given times; the sink's monitor is recorded.
Checked: every burst arrives, in order, with its pitch; the frames between them are
silence; a late burst is dropped and counted, and never heard. No time is asserted (how
close to its time each burst lands is benchmarks/bench_audio_sync.py's).
"""

import time

import numpy as np
import pytest

from conftest import require
from soundserver import onsets, SINK_RATE, SinkRecorder

RATE = 22050


def tone(freq_hz: float, length_s: float = 0.1) -> np.ndarray:
    """Return a burst of a sine at freq_hz, half full scale [shape=(n,), float32]."""
    t = np.arange(int(length_s * RATE)) / RATE
    return (0.5 * np.sin(2 * np.pi * freq_hz * t)).astype(np.float32)


def pitch(x: np.ndarray) -> float:
    """Return the strongest frequency of x [Hz] (x at the sink's rate)."""
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    return float(np.fft.rfftfreq(len(x), 1 / SINK_RATE)[np.argmax(spectrum)])


@pytest.fixture
def speaker(pulse_server):
    require('sounddevice', 'pip install "gesture_synth[speaker]"')
    from gesture_synth.audio.speaker import Speaker
    out = Speaker('', RATE, time.time)
    yield out
    out.close()


def test_bursts_arrive_in_order_with_silence_between_and_a_late_one_is_dropped(
        pulse_server, speaker):
    freqs = [440.0, 660.0, 880.0]
    with SinkRecorder(pulse_server) as rec:
        time.sleep(0.5)
        start = time.time() + 0.5
        for k, f in enumerate(freqs):
            assert speaker.queue.push(start + 0.4 * k, tone(f), time.time()) == ''
        late = speaker.queue.push(time.time() - 1.0, tone(1320.0), time.time())
        assert speaker.queue.push(time.time() - 0.01, tone(1320.0, 0.5), time.time()) == ''
        assert speaker.queue.queued_s() > 0
        time.sleep(0.5 + 0.4 * len(freqs) + 0.5)
    assert late == 'late'
    stats = speaker.queue.stats
    assert stats.played == 3 and stats.dropped['late'] == 2    # refused, and too late
    found = onsets(rec.samples, SINK_RATE)
    assert len(found) == len(freqs), found
    n = int(0.08 * SINK_RATE)
    heard = [pitch(rec.samples[k + 200:k + 200 + n]) for k in found]
    np.testing.assert_allclose(heard, freqs, rtol=0.03)   # in order, each its pitch; no 1320
    for a, b in zip(found, found[1:]):
        gap = rec.samples[a + int(0.12 * SINK_RATE):b - int(0.02 * SINK_RATE)]
        assert np.abs(gap).max() < 1e-3                          # silence between


def test_no_output_device_is_one_clear_error(monkeypatch):
    require('sounddevice', 'pip install "gesture_synth[speaker]"')
    from gesture_synth.audio.speaker import NoOutput, Speaker
    with pytest.raises(NoOutput, match='no audio output device could be opened'):
        Speaker('no such device', RATE, time.time)
