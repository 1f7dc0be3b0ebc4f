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

"""The live nodes' output without rclpy: chunks joined on the wall clock, phrases once."""

import numpy as np
import pytest

from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.synthesis.gesture_stream import ChunkJoiner, JOIN_S, PhraseLog
from gesture_synth.timing import HOP_S

JOINTS = ['a', 'b']


def _chunk(t0: float, n: int, level: float, step: float = 0.02) -> Trajectory:
    times = t0 + step * np.arange(n)
    return Trajectory(JOINTS, times, np.full((n, 2), level))


def test_a_chunk_that_follows_the_last_begins_with_its_last_point():
    joiner = ChunkJoiner()
    start, first = joiner.join(_chunk(0.0, 5, 1.0), 100.0)
    assert start == 100.0 and np.allclose(first.times, 0.02 * np.arange(5))
    start, second = joiner.join(_chunk(0.1, 3, 2.0), 100.0)   # 0.02 s after 100.08
    assert start == pytest.approx(100.08)
    assert np.allclose(second.times, [0.0, 0.02, 0.04, 0.06])
    assert np.allclose(second.positions[:, 0], [1.0, 2.0, 2.0, 2.0])


@pytest.mark.parametrize('gap_s', [JOIN_S + 0.01, 0.0, -0.05])
def test_a_chunk_far_after_at_or_before_the_last_end_stands_alone(gap_s):
    joiner = ChunkJoiner()
    joiner.join(_chunk(0.0, 5, 1.0), 10.0)                   # ends at 10.08
    start, chunk = joiner.join(_chunk(0.08 + gap_s, 3, 2.0), 10.0)
    assert start == pytest.approx(10.08 + gap_s) and len(chunk) == 3
    assert np.allclose(chunk.positions, 2.0) and chunk.times[0] == 0.0


def test_each_phrase_goes_out_once_with_its_class_and_times():
    log = PhraseLog(['calm', 'beat'])
    out = log.new([(0, 0, 10), (1, 10, 20)])
    assert out == [{'class': 'calm', 'state': 0, 'start_s': 0.0, 'duration_s': 10 * HOP_S},
                   {'class': 'beat', 'state': 1, 'start_s': pytest.approx(10 * HOP_S),
                    'duration_s': pytest.approx(20 * HOP_S)}]
    out = log.new([(1, 10, 20), (5, 30, 4)])                 # a window: one repeated
    assert [p['state'] for p in out] == [5] and out[0]['class'] == '5'   # beyond the names
    assert log.count == 3


def test_a_new_segment_counts_its_phrases_from_its_first_frame():
    log = PhraseLog(['calm'])
    log.new([(0, 0, 10), (0, 50, 10)])
    log.restart(40)                                          # the decoder restarted there
    out = log.new([(0, 0, 5), (0, 20, 5)], offset_frames=40)
    assert [p['start_s'] for p in out] == pytest.approx([40 * HOP_S, 60 * HOP_S])
    log.restart()
    assert len(log.new([(0, 0, 5)])) == 1 and log.count == 5
