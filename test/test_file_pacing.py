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

"""audio_source's pacing without rclpy: regular stamps, catching up, resync, loop, end."""

import numpy as np
import pytest

from gesture_synth.audio.file_pacing import FilePacer, RESYNC_S

RATE = 16000


def _sound(rng, seconds=1.0, channels=1):
    return rng.integers(-3000, 3000, (int(seconds * RATE), channels)).astype(np.int16)


@pytest.mark.parametrize('step_s', [0.005, 0.02, 0.3])
def test_the_chunks_tile_the_sound_at_regular_stamps_whenever_asked(step_s, rng):
    sound = _sound(rng, 1.003)
    pacer = FilePacer(sound, RATE, 0.02)
    got = []
    for now in 100.0 + np.arange(0.0, 1.5, step_s):
        got += [(float(now), s, c) for s, c in pacer.due(float(now))]
    assert np.array_equal(np.concatenate([c for _, _, c in got]), sound)
    stamps = np.array([s for _, s, _ in got])
    np.testing.assert_allclose(stamps, 100.0 + 0.02 * np.arange(len(got)), rtol=0, atol=1e-9)
    assert all(asked >= s - 1e-4 for asked, s, _ in got)             # never early
    assert len(got[-1][2]) == len(sound) % 320 and pacer.chunk_frames == 320
    assert pacer.due(102.0) == [] and pacer.ended                    # asked after the end


def test_faster_playback_and_a_stall_restamp_at_now(rng):
    pacer = FilePacer(_sound(rng), RATE, 0.02, rate_factor=2.0)
    assert pacer.period_s == pytest.approx(0.01)
    assert [s for s, _ in pacer.due(10.0)] == [10.0]
    assert len(pacer.due(10.03)) == 3                                # caught up: 10.01..10.03
    stalled = 10.04 + RESYNC_S + 0.01
    (first, *rest) = pacer.due(stalled)
    assert first[0] == stalled and rest == []                        # not a burst of 50


def test_a_loop_starts_again_and_a_new_chunk_length_applies(rng):
    sound = _sound(rng, 0.05)
    pacer = FilePacer(sound, RATE, 0.02)
    out = pacer.due(1.0) + pacer.due(1.05)
    assert sum(len(c) for _, c in out) == len(sound)
    pacer.chunk_s = 0.01
    again = pacer.due(1.06, loop=True)
    assert not pacer.ended and np.array_equal(again[0][1], sound[:160])
    assert again[0][0] == pytest.approx(1.05)                         # stamps run on


def test_stereo_chunks_keep_their_channels(rng):
    sound = _sound(rng, 0.1, channels=2)
    (stamp, chunk), *_ = FilePacer(sound, RATE, 0.02).due(0.0)
    assert chunk.shape == (320, 2) and np.array_equal(chunk, sound[:320])
