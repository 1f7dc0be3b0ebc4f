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

"""The benchmarks' motion measure (motion_offset.py) on virtual streams: a shift, not ticks."""

import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'))
from motion_offset import stream_offset, utterance_motion  # noqa: E402

from gesture_synth.motion.trajectory import Trajectory  # noqa: E402
from gesture_synth.robot.playback import smoothstep, TrajectoryPlayer  # noqa: E402
from gesture_synth.robot.tick_schedule import TickSchedule  # noqa: E402

P = 0.02                 # a 50 Hz stream
ONSET = 1000.0           # the plan's first point: it leaves its first pose at once [s]


def plan():
    """Return a 30 fps plan: a rise from rest, then beats, on two joints [s], [rad]."""
    t = np.arange(0, 1.5, 1 / 30)
    rise = smoothstep(t / 0.4)
    beats = 0.1 * np.sin(2 * np.pi * 2.0 * t) * (t > 0.4)
    return ONSET + t, np.stack([0.3 * rise + beats, -0.2 * rise + 0.5 * beats], axis=1)


def sampled(times, positions, stamps):
    """Return the plan's poses at the stamps (linear, ends held)."""
    return np.stack([np.interp(stamps, times, positions[:, j])
                     for j in range(positions.shape[1])], axis=1)


def first_moving(stamps, poses):
    """Return the first stamp whose pose differs from the first pose - ONSET [s]."""
    moved = np.abs(poses - poses[0]).max(axis=1) > 0
    return stamps[np.argmax(moved)] - ONSET


@pytest.mark.parametrize('phase', [0.0, 0.001, 0.0057, 0.0143, 0.0199])
def test_a_stream_on_its_plan_is_not_late_wherever_its_ticks_fall(phase):
    times, positions = plan()
    stamps = ONSET - 0.2 + phase + P * np.arange(60)
    poses = sampled(times, positions, stamps)
    assert stream_offset(stamps, poses, times, positions, ONSET) == pytest.approx(0, abs=1e-9)
    first = first_moving(stamps, poses)        # the first moving tick: 0-20 ms, by chance
    assert 0 < first <= P + 1e-9
    if phase == 0.0:
        assert first == pytest.approx(P)        # a tick on the onset shows the unmoved pose


@pytest.mark.parametrize('late_s', [-0.012, 0.0034, 0.007, 0.031])
def test_a_stream_that_trails_or_leads_its_plan_is_measured_to_a_tenth_of_a_ms(late_s):
    times, positions = plan()
    stamps = ONSET - 0.2 + 0.0131 + P * np.arange(60)
    poses = sampled(times, positions, stamps - late_s)
    got = stream_offset(stamps, poses, times, positions, ONSET)
    assert got == pytest.approx(late_s, abs=0.6e-4)


def test_the_players_own_stream_is_on_its_plan():
    times, positions = plan()
    traj = Trajectory(['a', 'b'], times - ONSET, positions)
    player = TrajectoryPlayer(['a', 'b'], [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0],
                              velocity=[5.0, 5.0])
    player.enqueue(traj, ONSET, now_s=ONSET - 0.3)
    schedule = TickSchedule(1 / P)
    rng = np.random.default_rng(3)
    calls = ONSET - 0.2 + 0.0077 + np.cumsum(P * rng.uniform(0.7, 1.3, 80))
    out = [(t, player.step(t, P)) for c in calls if (t := schedule.tick(float(c))) is not None]
    stamps = np.array([t for t, _ in out])
    poses = np.array([q for _, q in out])
    assert stream_offset(stamps, poses, times, positions, ONSET) == pytest.approx(0, abs=1e-9)


def test_no_ticks_or_no_motion_in_the_window_tell_nothing():
    times, positions = plan()
    stamps = ONSET - 1.0 + P * np.arange(10)        # all before the onset
    assert np.isnan(stream_offset(stamps, sampled(times, positions, stamps), times,
                                  positions, ONSET))
    still = np.zeros_like(positions)
    stamps = ONSET + P * np.arange(20)
    assert np.isnan(stream_offset(stamps, np.zeros((20, 2)), times, still, ONSET))


def test_a_stream_far_off_its_plan_is_found_there_not_a_beat_away():
    times, positions = plan()
    stamps = ONSET - 0.6 + 0.0131 + P * np.arange(120)
    for late_s in (0.33, -0.26):
        poses = sampled(times, positions, stamps - late_s)
        got = stream_offset(stamps, poses, times, positions, ONSET)
        assert got == pytest.approx(late_s, abs=0.6e-4)


def test_an_utterance_is_measured_on_its_own_plan_its_joints_and_its_delay():
    """utterance_motion finds the utterance's trajectory by its start, its joints by name."""
    times, positions = plan()
    traj = Trajectory(['b', 'a'], times - ONSET, positions[:, ::-1])
    other = Trajectory(['a', 'b'], times - ONSET, -positions)          # another utterance
    delay, late_s = 0.25, 0.0047
    stamps = ONSET + delay - 0.2 + 0.0131 + P * np.arange(60)
    stream = sampled(times + delay, positions, stamps - late_s)        # a, b
    poses = np.concatenate([np.full((60, 1), 0.7), stream], axis=1)   # a still joint first
    trajs = [(other, ONSET - 3.0), (traj, ONSET)]
    motion, first = utterance_motion(stamps, poses, ['c', 'a', 'b'], trajs, ONSET, delay)
    assert motion == pytest.approx(late_s, abs=0.6e-4)
    assert late_s < first <= late_s + P + 1e-9                         # where a tick fell
    assert all(np.isnan(utterance_motion(stamps, poses, ['c', 'a', 'b'], trajs,
                                         ONSET + 1.0, delay)))        # no such utterance
