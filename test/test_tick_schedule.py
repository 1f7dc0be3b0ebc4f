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

"""The player's joint_states schedule, without rclpy: regular stamps from irregular callbacks."""

import numpy as np
import pytest

from gesture_synth.robot.tick_schedule import TickSchedule

RATE = 50.0
P = 1.0 / RATE


def stamps(schedule, calls):
    """Return [(call time, stamp)] of the calls that published."""
    return [(now, t) for now in calls if (t := schedule.tick(float(now))) is not None]


@pytest.mark.parametrize('seed', range(5))
def test_jittery_stalled_and_bursty_callbacks_give_grid_stamps_that_increase(seed):
    rng = np.random.default_rng(seed)
    gaps = np.where(rng.random(3000) < 0.02, rng.uniform(0.05, 0.5, 3000),   # stalls
                    np.where(rng.random(3000) < 0.1, 1e-4, P * rng.uniform(0.6, 1.4, 3000)))
    calls = 100.0 + np.cumsum(gaps)
    got = stamps(TickSchedule(RATE), calls)
    now, t = (np.array(v) for v in zip(*got))
    t0 = t[0]
    assert t0 == calls[0]
    assert np.all(np.diff(t) > 0)                                     # strictly increasing
    k = (t - t0) / P
    assert np.allclose(k, np.round(k), atol=1e-6)                     # on the grid, phase kept
    assert np.all(t <= now + 0.5 * P + 1e-9) and np.all(t > now - P)  # the latest due tick
    # the rule on the grid: the latest tick at or before now if not given yet, else the
    # next one once now is within half a period of it, else nothing
    last, expected = None, []
    for c in calls:
        g = t0 + P * np.floor((c - t0) / P + 1e-9)
        if last is None or g > last + 1e-9:
            last = g
        elif g + P > last + 1e-9 and c >= g + 0.5 * P - 1e-9:
            last = g + P
        else:
            continue
        expected.append((c, last))
    assert len(expected) == len(got)
    assert np.allclose(np.array(expected), np.array(got), rtol=0, atol=1e-7)


def test_a_rate_change_and_a_clock_going_back_keep_the_stamps_increasing():
    s = TickSchedule(RATE)
    first = [s.tick(10.0 + k * P) for k in range(10)]
    s.set_rate(10.0)
    after = s.tick(10.0 + 9 * P)                   # the same instant as the last tick
    assert after > first[-1] and s.period == pytest.approx(0.1)
    back = s.tick(5.0)                             # the clock went back by > 1 s
    assert back > after                            # the stamps still increase


def timer_calls(rng, n, first_late_s, stalls=0.0, bursts=0.0):
    """Return the callback times of a timer of period P on a virtual clock [s].

    Its first callback comes ``first_late_s`` late (a node's start), the others a little
    late each (load), some much later (``stalls``: share), some twice (``bursts``: share).
    """
    k = np.arange(n)
    late = rng.exponential(2e-4, n) + np.where(rng.random(n) < stalls,
                                               rng.uniform(0.02, 0.3, n), 0.0)
    late[0] = first_late_s
    calls = 500.0 + P * k + late
    twice = calls[rng.random(n) < bursts] + 1e-4
    return np.sort(np.concatenate([calls, twice]))


@pytest.mark.parametrize('first_late_s', [0.0, 0.004, 0.0093, 0.0107, 0.016, 0.0195])
def test_a_locked_schedule_follows_its_timers_phase_not_its_first_callbacks(first_late_s):
    rng = np.random.default_rng(int(first_late_s * 1e4))
    calls = timer_calls(rng, 400, first_late_s)
    kept = stamps(TickSchedule(RATE), calls)
    schedule = TickSchedule(RATE, lock_window_s=1.0)
    locked = stamps(schedule, calls)
    off_kept = np.array([now - t for now, t in kept[100:]])
    off_locked = np.array([now - t for now, t in locked[100:]])
    # kept: the first callback's lateness, wrapped into a tick, for the whole stream
    wrapped = -((first_late_s + 0.5 * P) % P - 0.5 * P)
    assert np.median(off_kept) == pytest.approx(wrapped, abs=1e-3)
    # locked: after a window, within the tolerance of the timer's own phase
    assert np.all(np.abs(off_locked) < 1e-3 + 2e-3)
    assert np.median(np.abs(off_locked)) < 1e-3
    assert schedule.phase_moves == (abs(wrapped) > 1e-3)          # once, then it holds


@pytest.mark.parametrize('seed', range(6))
def test_a_locked_schedule_keeps_the_guarantees_and_the_velocity_limit(seed):
    from gesture_synth.robot.playback import TrajectoryPlayer
    rng = np.random.default_rng(seed)
    calls = timer_calls(rng, 1500, rng.uniform(0, 0.03), stalls=0.02, bursts=0.1)
    calls = np.sort(calls + np.where(calls > 510.0, rng.uniform(0.0, P), 0.0))  # a re-phase
    calls += np.where(calls > 515.0, 0.37 * P, 0.0)
    schedule = TickSchedule(RATE, lock_window_s=0.5)
    got = stamps(schedule, calls)
    now, t = (np.array(v) for v in zip(*got))
    assert schedule.phase_moves > 0
    assert np.all(np.diff(t) >= 0.5 * P - 1e-9)                       # never closer than P/2
    assert np.all(t <= now + 0.5 * P + 1e-9) and np.all(t > now - P)  # the latest due tick
    # a player stepped on those stamps never moves faster than its limit
    player = TrajectoryPlayer(['a'], [0.0], [-10.0], [10.0], blend_s=0.0, velocity=[1.0])
    q = np.array([player.step(s, P)[0] for s in t])
    assert np.all(np.abs(np.diff(q)) <= 1.0 * np.diff(t) + 1e-12)


def test_a_locked_schedule_across_a_rate_change_and_a_clock_going_back():
    s = TickSchedule(RATE, lock_window_s=0.1)
    first = [s.tick(10.0 + 0.007 * (k == 0) + k * P) for k in range(30)]   # a late start
    assert s.phase_moves >= 1 and first[-1] == pytest.approx(10.0 + 29 * P)
    s.set_rate(10.0)
    after = s.tick(10.0 + 29 * P)                   # the same instant as the last tick
    assert after > first[-1]
    back = s.tick(5.0)                              # the clock went back by > 1 s
    assert back > after


def test_the_offsets_of_the_ticks_are_taken_once():
    s = TickSchedule(RATE)
    for now in (10.0, 10.0 + P + 0.003, 10.0 + 2 * P - 0.002):
        s.tick(now)
    np.testing.assert_allclose(s.take_offsets(), [0.0, 0.003, -0.002], atol=1e-9)
    assert len(s.take_offsets()) == 0


def test_the_report_gives_the_phase_moves_and_the_offsets_since_the_last():
    s = TickSchedule(RATE, lock_window_s=0.1)
    assert s.report() == {'phase_moves': 0}                       # no tick yet
    for now in (10.0, 10.0 + P + 0.003, 10.0 + 2 * P + 0.001):
        s.tick(now)
    assert s.report() == {'phase_moves': 0, 'tick_offset_median_ms': '1.00',
                          'tick_offset_max_ms': '3.00'}
    assert s.report() == {'phase_moves': 0}
