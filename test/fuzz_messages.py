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

"""Seeded adversarial ROS messages for every subscriber node: the one generator of them.

Shared by the quick fuzz in CI (``test/test_ros_fuzz.py``) and the long fuzz benchmark
(``benchmarks/bench_fuzz.py``, which puts this folder on ``sys.path``), so both send the
same kinds of junk: indices of 1e12, 1e15, 1e300 and 2**31 - 6, stamps of
2147483647.999999999, NaN and inf samples, bogus audio formats, 25,000-point trajectories,
servo commands with unknown names, NaN and mismatched lengths. It imports neither pytest
nor anything of the tests, only the message types (rclpy must be importable).
"""

from typing import Callable, Iterator, Sequence, Tuple

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import (Float64MultiArray, Int32MultiArray, MultiArrayDimension,
                          MultiArrayLayout)
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

INT32 = (-2 ** 31, 2 ** 31 - 1)


def pick(rng: np.random.Generator, values: Sequence):
    """Return one of values, uniformly (values may mix types, which rng.choice would not)."""
    return values[int(rng.integers(len(values)))]


def int32_array(values: Sequence[int], offset: int = 3) -> Int32MultiArray:
    """Return an Int32MultiArray of values (clipped to int32) with a header offset."""
    values = [int(min(max(v, INT32[0]), INT32[1])) for v in values]
    return Int32MultiArray(layout=MultiArrayLayout(
        dim=[MultiArrayDimension(label='frame', size=len(values), stride=len(values))],
        data_offset=offset), data=values)


def envelope_array(values: Sequence[float]) -> Float64MultiArray:
    """Return a Float64MultiArray [first, rate, start, samples...] with data_offset 3."""
    n = max(len(values) - 3, 0)
    return Float64MultiArray(layout=MultiArrayLayout(
        dim=[MultiArrayDimension(label='sample', size=n, stride=n)], data_offset=3),
        data=[float(v) for v in values])


# -- decoder_node: prosody_labels and rhythm_envelope ----------------------------------------
def bad_labels(rng: np.random.Generator, n_labels: int) -> Int32MultiArray:
    """Return a prosody_labels message with a hostile header, labels or length."""
    first = pick(rng, [0, 5, 400, 2 ** 31 - 6, 2 ** 31 - 1, -1, 3_456_000,
                       int(rng.integers(0, 10_000))])
    sec = pick(rng, [2000, 2000, 0, 2 ** 31 - 1, -5])
    nsec = pick(rng, [0, 999_999_999, -1, 2 ** 31 - 1])
    labels = rng.integers(-2, n_labels + 3, size=pick(rng, [0, 1, 5, 50]))
    data = [first, sec, nsec] + [int(v) for v in labels]
    if rng.random() < 0.1:
        data = data[:2]
    return int32_array(data, pick(rng, [3, 3, 3, 0, 5]))


def bad_envelope(rng: np.random.Generator) -> Float64MultiArray:
    """Return a rhythm_envelope message with a hostile header or samples."""
    first = pick(rng, [0.0, 1e12, 1e15, 1e300, -1.0, float('nan'), float('inf'), 6.9e6,
                       float(rng.integers(0, 20_000))])
    rate = pick(rng, [80.0, 80.0, 0.0, -80.0, 81.0, float('nan')])
    start = pick(rng, [2000.0, 2000.0, 1e300, -1.0, float('nan'), 2147483647.999999999])
    samples = rng.normal(0.0, 1.0, size=pick(rng, [0, 1, 10, 200]))
    if rng.random() < 0.1 and len(samples):
        samples[0] = float('nan')
    return envelope_array([first, rate, start] + list(samples))


def decoder_crash_cases() -> Iterator[Tuple[str, object]]:
    """Yield (topic, message) of the decoder's crash cases in issue 12, in their order."""
    from gesture_synth.nodes.messages import envelope_to_msg
    for first in (1e12, 1e15, 1e300):
        yield 'rhythm_envelope', envelope_to_msg(0, 80.0, 2000.0, [0.5])
        yield 'rhythm_envelope', Float64MultiArray(layout=MultiArrayLayout(data_offset=3),
                                                   data=[first, 80.0, 2000.0, 0.5])
    yield 'prosody_labels', int32_array([2 ** 31 - 6, 2000, 0, 1, 2, 3])
    yield 'prosody_labels', int32_array([0, 2000, 0, 1, 2, 3])


def decoder_fuzz(rng: np.random.Generator, n_labels: int) -> Tuple[str, object]:
    """Return one (topic, message) for decoder_node: labels or envelope, half and half."""
    if rng.random() < 0.5:
        return 'prosody_labels', bad_labels(rng, n_labels)
    return 'rhythm_envelope', bad_envelope(rng)


# -- prosody_node: audio and audio_info ------------------------------------------------------
def bad_audio(rng: np.random.Generator, msgs):
    """Return an AudioDataStamped (of module msgs) with a hostile stamp, length or samples."""
    m = msgs.AudioDataStamped()
    m.header.stamp.sec = pick(rng, [0, 1, 3000, 3000, 2 ** 31 - 1, -1])
    m.header.stamp.nanosec = pick(rng, [0, 0, 999_999_999, 1_000_000_000, 2 ** 32 - 1])
    n = pick(rng, [0, 1, 3, 320, 640, 1023, 1024])
    data = rng.integers(0, 256, size=n, dtype=np.uint8).tobytes()
    if rng.random() < 0.3:                                   # F32 with NaN, inf, huge
        x = rng.normal(0.0, 0.1, size=n // 4).astype('<f4')
        if len(x):
            x[int(rng.integers(len(x)))] = pick(rng, [np.nan, np.inf, -np.inf, 1e30])
        data = x.tobytes()
    m.audio.data = data
    return m


def bad_info(rng: np.random.Generator, msgs):
    """Return an AudioInfo (of module msgs) with a hostile rate, channels or format."""
    return msgs.AudioInfo(
        sample_rate=pick(rng, [0, 1, 999, 1000, 8000, 16000, 384000, 384001, 2 ** 32 - 1]),
        channels=pick(rng, [0, 1, 1, 2, 64, 65]),
        sample_format=pick(rng, ['S16LE', 'F32LE', 'F32LE', 'U8', 'S24LE', 'bogus', '']),
        coding_format=pick(rng, ['wave', 'wave', '', 'mp3']))


def prosody_crash_cases(rng: np.random.Generator, msgs) -> Iterator[Tuple[str, object]]:
    """Yield (topic, message) of the prosody node's cases in issue 12, in their order.

    The last stamp of int32 seconds, an audio_info of 1 kHz (refused since issue 24: under
    the 4 kHz of speech) and a 64 KB chunk after one of 4 kHz, one NaN in F32LE audio.
    """
    from gesture_synth.nodes.bridge.conversions import to_time_msg
    m = msgs.AudioDataStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = 2 ** 31 - 1, 999_999_999
    m.audio.data = bytes(640)
    yield 'audio', m
    for rate in (1000, 4000):
        yield 'audio_info', msgs.AudioInfo(sample_rate=rate, channels=1, sample_format='S16LE',
                                           coding_format='wave')
    m = msgs.AudioDataStamped()
    m.audio.data = rng.integers(-3000, 3000, 32_000).astype('<i2').tobytes()
    yield 'audio', m                                         # 8 s at 4 kHz
    yield 'audio_info', msgs.AudioInfo(sample_rate=16000, channels=1, sample_format='F32LE',
                                       coding_format='wave')
    x = (0.1 * rng.standard_normal(3200)).astype('<f4')
    x[100] = np.nan
    m = msgs.AudioDataStamped()
    m.header.stamp = to_time_msg(100.0)
    m.audio.data = x.tobytes()
    yield 'audio', m


def prosody_fuzz(rng: np.random.Generator, msgs) -> Tuple[str, object]:
    """Return one (topic, message) for prosody_node: 1 in 10 an audio_info, else audio."""
    if rng.random() < 0.1:
        return 'audio_info', bad_info(rng, msgs)
    return 'audio', bad_audio(rng, msgs)


# -- player_node: gesture_trajectory ---------------------------------------------------------
def _point(positions, t: float) -> JointTrajectoryPoint:
    p = JointTrajectoryPoint(positions=[float(v) for v in positions])
    p.time_from_start.sec = int(np.floor(t))
    p.time_from_start.nanosec = int((t - np.floor(t)) * 1e9)
    return p


def bad_trajectory(rng: np.random.Generator, names: Sequence[str],
                   now: float) -> JointTrajectory:
    """Return a gesture_trajectory with hostile stamps, names, times or positions.

    ``now`` is the player's clock [s]: stamps fall around it (late, due, far ahead, 0).
    """
    from gesture_synth.nodes.bridge.conversions import to_time_msg
    msg = JointTrajectory()
    r = rng.random()
    msg.header.stamp = to_time_msg(pick(rng, [now + 0.1, now + 1.0, now - 5.0, now + 100.0,
                                              now + 1e6, 0.0]))
    if r < 0.05:
        msg.header.stamp.sec = pick(rng, [2 ** 31 - 1, -1])
    elif r < 0.1:
        msg.header.stamp.nanosec = 1_000_000_000
    chosen = list(rng.choice(names, size=int(rng.integers(1, len(names) + 1)), replace=False))
    if rng.random() < 0.1:
        chosen.append('tail')
    if rng.random() < 0.05:
        chosen.append(chosen[0])
    msg.joint_names = chosen
    n = pick(rng, [0, 1, 2, 10, 100])
    if rng.random() < 0.01:
        n = 25_000
    dt = pick(rng, [0.025, 0.025, 0.0, -0.025, 1e-6])
    pos = rng.normal(0.0, 3.0, size=(n, len(chosen)))
    if n and rng.random() < 0.2:
        pos[int(rng.integers(n)), 0] = pick(rng, [np.nan, np.inf, 1e300])
    for k in range(n):
        p = _point(pos[k], max(k * dt, 0.0) if dt >= 0 else k * dt)
        if rng.random() < 0.01:
            p.positions = p.positions[:-1]
        msg.points.append(p)
    return msg


def player_fuzz(rng: np.random.Generator, names: Sequence[str],
                now: Callable[[], float]) -> Tuple[str, object]:
    """Return one (topic, message) for player_node; ``now()`` is the player's clock [s]."""
    return 'gesture_trajectory', bad_trajectory(rng, names, now())


# -- dynamixel_arms: joint_states commands ---------------------------------------------------
def bad_command(rng: np.random.Generator, names: Sequence[str]) -> JointState:
    """Return a joint command with unknown or empty names, non-finite or huge positions."""
    chosen = list(rng.choice(list(names) + ['tail', ''], size=int(rng.integers(0, 6))))
    pos = [float(v) for v in rng.normal(0.0, 3.0, size=len(chosen))]
    for i in range(len(pos)):
        if rng.random() < 0.2:
            pos[i] = pick(rng, [np.nan, np.inf, -np.inf, 1e300, -1e9])
    if rng.random() < 0.1:
        pos = pos[:-1]                                       # names and positions differ
    return JointState(name=chosen, position=pos,
                      velocity=[float('nan')] * int(rng.integers(0, 3)))


def dynamixel_fuzz(rng: np.random.Generator, names: Sequence[str]) -> Tuple[str, object]:
    """Return one (topic, message) for dynamixel_arms."""
    return 'joint_states', bad_command(rng, names)
