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

"""Stamps against arrival, without ROS: another clock re-stamped, a late chain catching up."""

import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.synthesis.arrival import (FOREIGN_CLOCK_S, LagGuard, MAX_AHEAD_S, Restamper,
                                             TrajectoryArrival)

NOW = 1.8e9                      # ROS time of the arrivals [s]
MONOTONIC = 2345.0               # a capture node's monotonic clock at the same moment [s]


def test_stamps_on_ros_time_are_kept():
    r = Restamper('header')
    for k in range(50):
        assert r.restamp(NOW + 0.02 * k - 0.3, NOW + 0.02 * k) == (NOW + 0.02 * k - 0.3, '')
    assert r.restamped == 0
    assert r.restamp(0.0, NOW) == (0.0, '')                 # unstamped: the node times it


def test_a_monotonic_clock_is_warned_about_once_and_keeps_its_spacing():
    r = Restamper('header', 'audio header.stamp')
    stamp, warning = r.restamp(MONOTONIC, NOW)
    assert stamp == NOW and 'another clock' in warning and '\n' not in warning
    assert 'audio header.stamp' in warning and 'stamp_source' in warning
    # arrivals jitter, the stamps keep the header's spacing (a 0.3 s gap stays 0.3 s)
    got = [r.restamp(MONOTONIC + t, NOW + t + jitter)
           for t, jitter in ((0.02, 0.004), (0.04, -0.003), (0.34, 0.01))]
    assert [w for _, w in got] == ['', '', '']
    assert [s - NOW for s, _ in got] == pytest.approx([0.02, 0.04, 0.34], abs=1e-6)
    assert r.restamped == 4
    # the clock jumps again (another source): a new offset, still no second warning
    stamp, warning = r.restamp(99.0, NOW + 10.0)
    assert stamp == NOW + 10.0 and warning == ''


def test_stamp_source_arrival_restamps_silently_and_a_bad_source_is_refused():
    r = Restamper('arrival')
    assert r.restamp(NOW - 0.5, NOW) == (NOW, '')           # near ROS time too
    assert r.restamp(NOW - 0.48, NOW + 0.03)[0] == pytest.approx(NOW + 0.02)
    assert r.restamp(MONOTONIC, NOW)[1] == ''
    with pytest.raises(ParameterError, match='header, arrival'):
        Restamper('monotonic')


def test_within_the_foreign_clock_bound_is_ros_time():
    r = Restamper('header')
    assert r.restamp(NOW - FOREIGN_CLOCK_S + 1.0, NOW)[1] == ''
    assert r.restamp(NOW - FOREIGN_CLOCK_S - 1.0, NOW)[1] != ''


def _feed(guard, ends, arrivals, chunk_s=0.02):
    """Feed chunks of chunk_s ending at stamps ``ends``, arriving at ``arrivals``."""
    return [guard.observe(end, chunk_s, t) for end, t in zip(ends, arrivals)]


def test_a_chain_within_its_lag_is_left_alone():
    guard = LagGuard(1.0)
    steps = _feed(guard, [0.02, 0.04, 0.06, 0.08], [0.03, 0.54, 1.05, 0.28])
    assert not any(s.skip or s.resume or s.warning for s in steps)
    assert guard.episodes == 0 and guard.skipped_s == 0.0
    assert guard.worst_s == pytest.approx(0.99)


def test_a_chain_behind_its_lag_skips_warns_once_and_catches_up():
    guard = LagGuard(1.0)
    # a stall of 1.5 s: the backlog arrives at once, is skipped, then fresh chunks again
    steps = _feed(guard, [0.02, 0.04, 0.06, 0.08, 1.0, 1.2, 1.3],
                  [0.03, 1.6, 1.6, 1.61, 1.62, 1.63, 1.64])
    assert [s.skip for s in steps] == [False, True, True, True, False, False, False]
    assert [s.resume for s in steps] == [False] * 4 + [True, False, False]
    warnings = [s.warning for s in steps if s.warning]
    assert len(warnings) == 1 and 'behind' in warnings[0] and 'lag_s=1' in warnings[0]
    assert guard.episodes == 1 and guard.skipped_s == pytest.approx(3 * 0.02)
    assert guard.longest_catch_up_s == pytest.approx(0.02)    # first skipped to resumed
    assert not guard.skipping
    # a second episode is warned about again, and counted
    more = [guard.observe(10.0, 0.02, 12.0), guard.observe(10.02, 0.02, 10.1)]
    assert more[0].skip and more[0].warning and more[1].resume
    assert guard.episodes == 2


def test_a_chain_a_little_behind_plays_late_and_warns_once_per_episode():
    guard = LagGuard(1.0)
    steps = _feed(guard, [0.02, 0.04, 0.06, 0.08], [1.22, 1.34, 0.56, 1.28])
    assert not any(s.skip or s.resume for s in steps)        # under 1.5 lags: no skip
    assert [bool(s.warning) for s in steps] == [True, False, False, True]
    assert 'comes late' in steps[0].warning and guard.late_episodes == 2
    assert guard.episodes == 0 and guard.skipped_s == 0.0


def test_data_on_another_clock_is_never_skipped():
    guard = LagGuard(1.0)
    step = guard.observe(2000.0, 0.02, NOW)
    assert not step.skip and not step.warning and guard.episodes == 0


def test_a_bad_lag_is_refused():
    with pytest.raises(ParameterError, match='lag_s'):
        LagGuard(0.0)


def test_a_trajectory_plays_its_delay_after_its_stamp_and_an_unstamped_one_at_once():
    arrival = TrajectoryArrival(0.25)
    start = arrival.arrive(NOW + 0.5, 2.0, NOW)
    assert (start.start_s, start.play, start.late, start.warning) == (NOW + 0.75, True, False,
                                                                      '')
    start = arrival.arrive(0.0, 2.0, NOW)                          # unstamped: no delay
    assert (start.start_s, start.play, start.late) == (NOW, True, False)
    assert arrival.stats == {'trajectories': 2, 'late': 0, 'expired': 0, 'bad': 0}


def test_late_and_expired_trajectories_are_told_apart_and_counted():
    arrival = TrajectoryArrival(0.25)
    late = arrival.arrive(NOW - 1.0, 2.0, NOW)                     # plays 0.75 .. 2.75 late
    assert (late.start_s, late.play, late.late) == (NOW - 0.75, True, True)
    gone = arrival.arrive(NOW - 3.0, 2.0, NOW)                     # ended 0.75 s ago
    assert (gone.play, gone.late) == (False, False)
    assert gone.ended_s == pytest.approx(0.75)
    empty = arrival.arrive(NOW - 0.25, 0.0, NOW)                   # one point, now: plays
    assert empty.play and not empty.late
    assert arrival.stats == {'trajectories': 3, 'late': 1, 'expired': 1, 'bad': 0}


def test_a_trajectory_too_far_ahead_is_refused_uncounted():
    arrival = TrajectoryArrival(1.0)
    arrival.arrive(NOW + MAX_AHEAD_S - 1.0, 1.0, NOW)              # just within, delay in
    with pytest.raises(ParameterError, match=r'61 s ahead of now; at most 60 s'):
        arrival.arrive(NOW + MAX_AHEAD_S, 1.0, NOW)
    assert arrival.stats['trajectories'] == 1


def test_a_trajectory_on_another_clock_is_restamped_with_one_warning():
    arrival = TrajectoryArrival(0.0, 'header', 'gesture_trajectory header.stamp')
    first = arrival.arrive(MONOTONIC - 3.0, 2.0, NOW)              # 3 s in the past, far
    assert first.start_s == NOW and first.play and not first.late
    assert 'gesture_trajectory header.stamp' in first.warning
    second = arrival.arrive(MONOTONIC - 2.0, 2.0, NOW + 1.0)
    assert second.start_s == pytest.approx(NOW + 1.0) and second.warning == ''
    assert arrival.restamper.restamped == 2


def test_a_report_says_what_came_late_since_the_last_one():
    arrival = TrajectoryArrival(0.0)
    assert arrival.report() == (False, 'on time')
    arrival.arrive(NOW - 1.0, 2.0, NOW)                          # late
    arrival.arrive(NOW - 3.0, 2.0, NOW)                          # expired
    arrival.arrive(NOW - 1.5, 2.0, NOW)                          # late
    assert arrival.report() == (True, '2 trajectories late, 1 too late to play')
    arrival.arrive(NOW + 1.0, 2.0, NOW)                          # on time
    assert arrival.report() == (False, 'on time')


def test_late_and_dropped_trajectories_are_warned_in_one_throttled_line():
    """A late or dropped trajectory is told in the log, not only on diagnostics.

    One line at most per warn_period_s (virtual times here): those held back are counted in
    the next one, which comes with the next late one or when asked once the period is over.
    """
    arrival = TrajectoryArrival(0.25, warn_period_s=2.0)
    assert arrival.arrive(NOW + 0.5, 2.0, NOW).late_warning == ''            # on time
    first = arrival.arrive(NOW - 0.30, 2.0, NOW)                             # 0.05 s late
    assert first.late and first.late_warning == (
        '1 trajectory late (up to 0.050 s after the start: played from arrival on): the chain '
        'is later than the playout delay delay_s=0.25 s (counted on diagnostics)')
    assert arrival.arrive(NOW + 0.5, 1.0, NOW + 1.0).late_warning == ''      # late, held
    assert arrival.arrive(NOW - 3.0, 2.0, NOW + 1.0).late_warning == ''      # dropped, held
    assert arrival.pending_warning(NOW + 1.9) == ''                          # not yet due
    told = arrival.pending_warning(NOW + 2.0)
    assert told == ('1 trajectory late (up to 0.250 s after the start: played from arrival '
                    'on) and 1 trajectory dropped (ended up to 1.750 s before arrival) since '
                    'the last warning: the chain is later than the playout delay '
                    'delay_s=0.25 s (counted on diagnostics)')
    assert arrival.pending_warning(NOW + 10.0) == ''                         # all told
    again = arrival.arrive(NOW + 1.0, 0.5, NOW + 4.0)                        # 2.75 s late
    assert again.play is False and again.late_warning.startswith('1 trajectory dropped')
    assert arrival.stats == {'trajectories': 5, 'late': 2, 'expired': 2, 'bad': 0}


def test_every_late_trajectory_is_warned_with_no_period_and_a_bad_period_is_refused():
    arrival = TrajectoryArrival(0.0, warn_period_s=0.0)
    assert all(arrival.arrive(NOW - 1.0, 2.0, NOW).late_warning for _ in range(3))
    with pytest.raises(ParameterError, match='warn_period_s'):
        TrajectoryArrival(0.0, warn_period_s=-1.0)
