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

"""The loudspeaker's core without ROS: the DAC clock and the queue of timed chunks.

The queue is checked against a brute-force reference: one long timeline on which every
chunk that was not late when it came is written at the frame of its time, silence elsewhere;
the rendered blocks, concatenated, must be that timeline.
"""

import numpy as np
import pytest

from gesture_synth.audio.dac_clock import DacClock, JUMP_RUN
from gesture_synth.audio.playout import DropReport, PlayoutQueue, PlayoutStats, TOLERANCE_S

RATE = 1000


def exact_clock(anchor_s: float, rate: int = RATE) -> DacClock:
    """Return a clock whose only estimate is ``anchor_s`` (a device with exact times)."""
    clock = DacClock(rate)
    clock.observe(0, anchor_s, anchor_s, anchor_s, 0.0)
    return clock


def render_all(queue: PlayoutQueue, sizes) -> np.ndarray:
    """Render blocks of the given sizes from frame 0 on; return them concatenated."""
    out, frame = [], 0
    for n in sizes:
        block = np.full((n, 1), np.nan, np.float32)
        queue.render(block, frame)
        out.append(block[:, 0])
        frame += n
    return np.concatenate(out)


def test_known_answer_chunk_lands_on_its_frame_with_silence_around():
    clock = DacClock(10)
    clock.observe(0, 100.0, 100.0, 100.0, 0.0)            # frame 0 heard at t = 100 s
    queue = PlayoutQueue(clock)
    assert queue.push(100.5, [1, 2, 3], now_s=100.0) == ''
    np.testing.assert_array_equal(render_all(queue, [4, 4, 4]),
                                  [0, 0, 0, 0, 0, 1, 2, 3, 0, 0, 0, 0])
    assert queue.stats.played == 1 and queue.stats.sound_frames == 3


def test_contiguous_chunks_play_sample_for_sample():
    queue = PlayoutQueue(exact_clock(0.0))
    x = np.arange(1, 301, dtype=np.float32)
    for k in range(3):
        queue.push(0.0371 + 0.1 * k, x[100 * k:100 * (k + 1)], now_s=0.0)
    y = render_all(queue, [7] * 60)
    first = int(np.argmax(y != 0))
    np.testing.assert_array_equal(y[first:first + 300], x)
    assert first == 37 and not y[first + 300:].any()


def test_a_late_chunk_is_dropped_whole_and_counted():
    queue = PlayoutQueue(exact_clock(0.0))
    render_all(queue, [50])                                  # frames 0..49 are out
    assert queue.push(0.030, np.ones(40), now_s=0.05) == ''  # first frame 30 is past ...
    y = np.zeros((20, 1), np.float32)
    queue.render(y, 50)
    assert not y.any() and queue.stats.dropped['late'] == 1  # ... so none of it plays
    assert queue.push(0.010, np.ones(10), now_s=0.07) == 'late'  # wholly past: refused
    assert queue.stats.dropped['late'] == 2


def test_slightly_late_within_tolerance_plays_from_the_head():
    queue = PlayoutQueue(exact_clock(0.0))
    render_all(queue, [50])
    late = TOLERANCE_S * 0.5
    queue.push(0.050 - late, np.ones(10), now_s=0.05)
    y = np.zeros((20, 1), np.float32)
    queue.render(y, 50)
    assert y[:10, 0].all() and not y[10:].any()


@pytest.mark.parametrize('start, length, reason', [(0.020, 10, 'overlap'),
                                                   (40.0, 10, 'ahead'),
                                                   (1.0, 70_000, 'full')])
def test_refused_chunks_say_why(start, length, reason):
    queue = PlayoutQueue(exact_clock(0.0))
    assert queue.push(0.015, np.ones(10), now_s=0.0) == ''
    assert queue.push(start, np.ones(length), now_s=0.0) == reason
    assert queue.stats.dropped[reason] == 1


def test_no_clock_estimate_means_silence_and_nothing_is_lost_in_it():
    queue = PlayoutQueue(DacClock(RATE))                      # no callback times yet
    assert queue.push(0.5, np.ones(10), now_s=0.0) == ''
    y = np.full((10, 1), np.nan, np.float32)
    queue.render(y, 0)
    assert not y.any() and queue.stats.dropped['late'] == 1  # it could not be placed


def _reference(pushes, sizes, tol_frames: int) -> np.ndarray:
    """Return the timeline a correct player writes; pushes = (before block, start, x)."""
    total = sum(sizes)
    timeline = np.zeros(total + 10_000, np.float32)
    starts = np.concatenate([[0], np.cumsum(sizes)])
    busy = np.zeros(len(timeline), bool)
    for block, start_s, x in pushes:
        first = int(round(start_s * RATE))
        head = starts[block]
        if first < head - tol_frames:
            continue                                     # late when it came
        first = max(first, head)
        if busy[first:first + len(x)].any():
            continue                                     # overlaps one already taken
        timeline[first:first + len(x)] = x
        busy[first:first + len(x)] = True
    return timeline[:total]


def test_queue_matches_the_reference_timeline(rng):
    for trial in range(20):
        sizes = list(rng.integers(1, 40, size=120))
        pushes, t = [], float(rng.uniform(0, 0.05))
        for _ in range(40):
            n = int(rng.integers(1, 60))
            kind = rng.random()
            if kind < 0.5:
                start = t                                 # contiguous with the previous
            elif kind < 0.8:
                start = t + rng.integers(1, 80) / RATE    # a gap
            else:
                start = t - rng.integers(1, 80) / RATE    # overlapping / in the past
            x = rng.uniform(0.1, 1.0, n).astype(np.float32)
            pushes.append((int(rng.integers(0, len(sizes))), start, x))
            t = start + n / RATE
        pushes.sort(key=lambda p: p[0])                   # pushed in block order
        queue = PlayoutQueue(exact_clock(0.0), tolerance_s=0.0)
        out, frame, k = [], 0, 0
        for b, n in enumerate(sizes):
            while k < len(pushes) and pushes[k][0] == b:
                queue.push(pushes[k][1], pushes[k][2], now_s=frame / RATE)
                k += 1
            block = np.full((n, 1), np.nan, np.float32)
            queue.render(block, frame)
            out.append(block[:, 0])
            frame += n
        y = np.concatenate(out)
        # of overlapping chunks the first pushed plays, as in the reference
        ref = _reference(pushes, sizes, 0)
        np.testing.assert_array_equal(y, ref, err_msg=f'trial {trial}')
        st = queue.stats
        assert st.pushed == len(pushes) == st.played + sum(st.dropped.values()) + \
            len(queue._chunks)


def test_clock_anchor_is_the_median_of_noisy_estimates(rng):
    clock = DacClock(RATE)
    anchor, offset = 1000.0, 3.0                # stream clock = wall clock - 3 s
    for k in range(40):
        frame = 10 * k
        dac_wall = anchor + frame / RATE + rng.uniform(-0.002, 0.002)    # the device's steps
        wall = dac_wall - 0.04 + rng.exponential(0.001)                  # GIL: read late
        current = wall - offset - (wall - (dac_wall - 0.04))             # when PortAudio took it
        clock.observe(frame, wall, current, dac_wall - offset, 0.0)
    assert abs(clock.anchor - anchor) < 0.0015
    assert abs(clock.latency_s - 0.04) < 0.003
    assert clock.frame_time(RATE) == pytest.approx(clock.anchor + 1.0)
    assert clock.frame_at(clock.anchor + 0.5) == pytest.approx(0.5 * RATE)


def test_clock_restarts_after_a_run_of_disagreeing_estimates():
    clock = DacClock(RATE)
    for k in range(10):
        clock.observe(k, 10.0, 10.0, 10.0 + k / RATE, 0.0)       # anchor 10 s
    clock.observe(10, 11.0, 11.0, 11.0, 0.0)                     # one outlier: ignored
    assert clock.anchor == pytest.approx(10.0)
    for k in range(JUMP_RUN):                                     # the stream stalled 1.4 s
        clock.observe(20 + k, 11.4, 11.4, 11.4 + k / RATE, 0.0)
    assert clock.anchor == pytest.approx(11.4 - 20 / RATE)


def test_clock_is_stable_only_once_callbacks_agree_over_time():
    clock = DacClock(RATE)
    for k in range(5):                                            # the buffer filled at once
        clock.observe(10 * k, 1.0, 1.0, 1.0 + 0.01 * k, 0.0)
    assert clock.stable_s == 0.0
    for k in range(20):                                           # then it runs, 1.4 s later
        clock.observe(50 + 10 * k, 2.4 + 0.01 * k, 2.4 + 0.01 * k, 2.44 + 0.01 * k, 0.0)
    assert clock.stable_s == pytest.approx(0.19)              # from the first of the new run
    clock.reset()
    assert clock.stable_s == 0.0 and clock.anchor is None


def test_clock_without_device_times_uses_the_reported_latency():
    clock = DacClock(RATE)
    clock.observe(0, 5.0, 0.0, 0.0, 0.05)
    assert clock.anchor == pytest.approx(5.05) and clock.latency_s == pytest.approx(0.05)
    with pytest.raises(ValueError, match='sample_rate'):
        DacClock(0)


def test_unstamped_chunks_arriving_in_a_burst_play_back_to_back():
    from gesture_synth.audio.playout import ArrivalStamper
    stamper = ArrivalStamper(RATE)
    starts = [stamper.stamp(10.0 + 0.001 * k, 20) for k in range(12)]  # a burst of 20 ms
    np.testing.assert_allclose(starts, 10.0 + 0.02 * np.arange(12))
    assert stamper.stamp(10.24 + 0.09, 20) == pytest.approx(10.24)       # within join_s
    assert stamper.stamp(11.0, 20) == 11.0                               # later: a new stream


def test_drops_are_warned_about_once_each_with_their_reasons():
    report, stats = DropReport(), PlayoutStats()
    assert report.check(stats, 0.25, None, 0.1) == ''
    stats.dropped['late'] = 2
    warning = report.check(stats, 0.25, None, 0.1)             # no measurement: the device's
    assert warning.startswith('dropped audio chunks (2 late so far)')
    assert 'playout_delay_s=0.25 s' in warning and '100 ms' in warning
    assert report.check(stats, 0.25, 0.03, 0.1) == ''            # nothing new
    stats.dropped['overlap'] = 1
    warning = report.check(stats, 0.25, 0.03, 0.1)
    assert '(2 late, 1 overlap so far)' in warning and '30 ms' in warning


def test_an_output_buffer_as_long_as_the_playout_delay_is_refused():
    from gesture_synth.audio.speaker import check_latency
    from gesture_synth.errors import ParameterError
    check_latency(0.1, 0.25)
    with pytest.raises(ParameterError, match=r'output_latency_s=0.25 must be under '
                                             r'playout_delay_s=0.25: every chunk'):
        check_latency(0.25, 0.25)
