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

"""The say node's audio pacing, without rclpy: chunks at their stamps, whole, never early."""

from dataclasses import dataclass

import numpy as np
import pytest

from gesture_synth.synthesis.audio_pacing import AudioPacer


@dataclass
class Queued:
    """The fields of an utterances.Item that the pacer reads."""

    id: int
    start_s: float
    audio_end_s: float
    dropped: bool = False


RATE, CHUNK = 16000, 320


def drain(pacer, items, t0, t1, step_s):
    """Ask the pacer every step_s from t0 to t1; return [(asked at, chunk)]."""
    out = []
    for now in np.arange(t0, t1, step_s):
        out += [(now, c) for c in pacer.due(items, float(now))]
    return out


@pytest.mark.parametrize('step_s', [0.003, 0.01, 0.05])
def test_chunks_tile_the_speech_at_their_stamps_and_never_early(step_s, rng):
    pcm = rng.integers(-30000, 30000, 16000 + 123).astype(np.int16)   # 1.0077 s
    item = Queued(1, 2.0, 2.0 + len(pcm) / RATE)
    pacer = AudioPacer(RATE, CHUNK)
    pacer.add(item.id, pcm)
    got = drain(pacer, [item], 0.0, 4.0, step_s)
    assert np.array_equal(np.concatenate([c.pcm for _, c in got]), pcm)
    stamps = np.array([c.stamp_s for _, c in got])
    assert np.allclose(stamps, item.start_s + np.arange(len(got)) * CHUNK / RATE)
    assert all(asked >= c.stamp_s - 1e-4 for asked, c in got)        # never before its stamp
    assert all(asked < c.stamp_s + step_s + 1e-9 for asked, c in got)  # at the first ask after


def test_audio_stops_at_the_cancel_time_and_cancel_waits_for_the_chunk_out(rng):
    pcm = rng.integers(-30000, 30000, 32000).astype(np.int16)
    item = Queued(7, 1.0, 3.0)
    pacer = AudioPacer(RATE, CHUNK)
    pacer.add(item.id, pcm)
    pacer.due([item], 1.5)                                 # out up to the chunk at 1.5 s
    out_s = pacer.out_until_s(item)
    assert out_s == pytest.approx(1.5 + CHUNK / RATE, abs=CHUNK / RATE)
    assert pacer.cancel_time([item], 1.5) == out_s         # the chunk out plays to its end
    assert pacer.cancel_time([item], 2.5) == 2.5
    assert pacer.cancel_time([Queued(8, 5.0, 6.0)], 1.5) == 1.5   # not started: now
    item.audio_end_s = out_s                               # the queue cut it there
    assert pacer.due([item], 10.0) == []


def test_dropped_and_forgotten_items_send_nothing(rng):
    pacer = AudioPacer(RATE, CHUNK)
    a, b = Queued(1, 0.0, 1.0, dropped=True), Queued(2, 0.0, 1.0)
    for q in (a, b):
        pacer.add(q.id, rng.integers(-100, 100, RATE).astype(np.int16))
    assert {round(c.stamp_s, 6) for c in pacer.due([a], 2.0)} == set()
    pacer.forget([1])
    assert pacer.due([b], 2.0) == [] and len(pacer.due([a], 2.0)) == 0
