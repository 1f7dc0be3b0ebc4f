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
