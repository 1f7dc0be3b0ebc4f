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

"""A seeded fuzz of the say surface of speech_gestures: the one driver of it (issue 24).

Shared by the quick fuzz in CI (``test/test_ros_say_fuzz.py``: the node in the test's
process) and the long run (``benchmarks/bench_say_fuzz.py``: the node a process of its own).
:class:`SayFuzzer` owns a probe's action client, the raw cancel service (to cancel a goal
before its acceptance is heard, or every goal at once), the say_text and say_cancel
publishers, and recorders of audio and joint_states. Its families of attack:

- ``variants``: goals of every kind of text, voice and PCM header, one at a time;
- ``flood``: goals sent without waiting (more than the node takes at once), then cancel all;
- ``cancel_before_accept``: each goal cancelled by its id in the same instant it is sent;
- ``interrupts``: short PCM goals that each interrupt the one before;
- ``text_flood``, ``cancel_flood``: say_text and say_cancel as fast as they publish.

Then :meth:`SayFuzzer.normal_goal` checks that a plain goal is said whole, and the checks
below judge what was heard. It imports only rclpy and message types, and nothing of pytest.
"""

import time
from typing import Callable, Dict, List
import uuid as uuid_lib

from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
import numpy as np
from unique_identifier_msgs.msg import UUID

from fuzz_messages import pick

TEXTS = ['Hello.', '-f/etc/hostname', '--help', '-w /tmp/owned.wav', '-v../../../../tmp/x',
         '$(reboot)', '; rm -rf /', '`id`', '{text.__class__}', '{voice}', '\n-f/etc/passwd',
         'Grüße, 你好, привет', 'x' * 6000, '', '   ', 'Nice to meet you.', 'a']
VOICES = ['', '', '', 'en-us', 'de', 'en-gb+f3', '../../../../tmp/x/evil', '/etc/passwd',
          '-f/etc/hostname', 'xx-nope', 'a' * 200, '..', 'en us']
RATES = [0, 3, 7, 3999, 4000, 8000, 16000, 22050, 44101, 384000, 384001, 2 ** 32 - 1]
CHANNELS = [0, 1, 1, 2, 8, 9, 255]
FORMATS = ['S16LE', 'S16LE', 'F32LE', 'U8', 'S24LE', 'f32le', 'bogus', '']
SIZES = [0, 1, 3, 640, 8000, 40_000]
#: Longest wait for one answer (a liveness bound, not a measure) [s].
BOUND_S = 60.0


def tone(rate: int, seconds: float) -> bytes:
    """Return S16LE PCM of a syllable-like 140 Hz sound, speech enough for the planner."""
    t = np.arange(int(rate * seconds)) / rate
    y = 0.3 * np.sin(2 * np.pi * 140 * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 4 * t)) ** 2
    return (y * 32767).astype('<i2').tobytes()


def goal_fields(rng: np.random.Generator) -> Dict:
    """Return the fields of one hostile Say goal: a text with a voice, or PCM."""
    fields = {'interrupt': bool(rng.random() < 0.2)}
    if rng.random() < 0.5:
        fields.update(text=pick(rng, TEXTS), voice=pick(rng, VOICES))
        return fields
    n = pick(rng, SIZES)
    data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
    if rng.random() < 0.3:
        data = tone(16000, n / 32000.0)
    elif rng.random() < 0.2 and n >= 4:
        x = rng.normal(0, 0.1, n // 4).astype('<f4')
        x[0] = pick(rng, [np.nan, np.inf, 1e30])
        data = x.tobytes()
    fields.update(audio=data, sample_rate=pick(rng, RATES), channels=pick(rng, CHANNELS),
                  sample_format=pick(rng, FORMATS))
    return fields


class SayFuzzer:
    """A probe that attacks the say surface and records what comes back."""

    def __init__(self, node, say_type, wait: Callable[[Callable[[], bool], float], bool]):
        from audio_common_msgs.msg import AudioDataStamped
        from rclpy.action import ActionClient
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Empty, String
        from gesture_synth.nodes.bridge.qos import AUDIO_QOS, JOINT_STATE_QOS, TRAJECTORY_QOS
        from gesture_synth.nodes.say_node import SERVICE_QOS
        self.node, self.Say, self.wait = node, say_type, wait
        self.client = ActionClient(node, say_type, 'say', goal_service_qos_profile=SERVICE_QOS,
                                   result_service_qos_profile=SERVICE_QOS,
                                   cancel_service_qos_profile=SERVICE_QOS)
        self.cancel_srv = node.create_client(CancelGoal, 'say/_action/cancel_goal',
                                             qos_profile=SERVICE_QOS)
        self.text_pub = node.create_publisher(String, 'say_text', TRAJECTORY_QOS)
        self.cancel_pub = node.create_publisher(Empty, 'say_cancel', TRAJECTORY_QOS)
        self.String, self.Empty = String, Empty
        self.audio, self.states = [], []
        node.create_subscription(AudioDataStamped, 'audio', lambda m: self.audio.append(
            (m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec, len(m.audio.data))),
            AUDIO_QOS)
        deep = QoSProfile(depth=1000, reliability=JOINT_STATE_QOS.reliability,
                          history=JOINT_STATE_QOS.history)
        node.create_subscription(JointState, 'joint_states', lambda m: self.states.append(
            (m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec, tuple(m.name),
             tuple(m.position))), deep)
        self.pending: List = []                # (goal fields kind, send future)
        self.counts = {'goals': 0, 'accepted': 0, 'rejected': 0, 'texts': 0, 'cancels': 0,
                       'unanswered': 0, 'bad_messages': 0}
        self.status: Dict[int, int] = {}

    def destroy(self) -> None:
        """Destroy the action client (rclpy leaves it to the garbage collector otherwise)."""
        self.client.destroy()

    def ready(self) -> bool:
        """Whether the server and both topics are matched."""
        return (self.client.server_is_ready() and self.cancel_srv.service_is_ready()
                and self.text_pub.get_subscription_count() > 0
                and self.cancel_pub.get_subscription_count() > 0)

    # -- sending -------------------------------------------------------------------------
    def send(self, fields: Dict, goal_id: UUID = None):
        """Send one goal; return the future of its goal handle."""
        self.counts['goals'] += 1
        fut = self.client.send_goal_async(self.Say.Goal(**fields), goal_uuid=goal_id)
        self.pending.append(fut)
        return fut

    def cancel_all(self) -> None:
        """Cancel every goal of the server (a zero goal id and stamp)."""
        self.counts['cancels'] += 1
        self.cancel_srv.call_async(CancelGoal.Request())

    def cancel_id(self, goal_id: UUID) -> None:
        """Cancel one goal by its id (whether or not its acceptance has been heard)."""
        req = CancelGoal.Request()
        req.goal_info.goal_id = goal_id
        self.counts['cancels'] += 1
        self.cancel_srv.call_async(req)

    # -- the families --------------------------------------------------------------------
    def variants(self, rng: np.random.Generator, n: int) -> None:
        """Send n hostile goals one at a time (each answered), then cancel what still runs."""
        for _ in range(n):
            fut = self.send(goal_fields(rng))
            self.wait(fut.done, BOUND_S)
        self.cancel_all()
        self.settle()

    def flood(self, rng: np.random.Generator, n: int) -> None:
        """Send n goals without waiting (2 in 3 valid texts, which stay), then cancel all."""
        for _ in range(n):
            valid = {'text': pick(rng, ['Hello.', 'Nice to meet you.'])}
            self.send(valid if rng.random() < 2 / 3 else goal_fields(rng))
        self.wait(lambda: all(f.done() for f in self.pending), BOUND_S)
        self.cancel_all()
        self.settle()

    def cancel_before_accept(self, rng: np.random.Generator, n: int) -> None:
        """Send n valid goals, each cancelled by its id as soon as it is sent."""
        for _ in range(n):
            goal_id = UUID(uuid=list(uuid_lib.UUID(bytes=rng.bytes(16)).bytes))
            self.send({'text': pick(rng, TEXTS[:2] + ['Nice to meet you.'])}, goal_id)
            self.cancel_id(goal_id)
        self.wait(lambda: all(f.done() for f in self.pending), BOUND_S)
        self.cancel_all()                       # (a cancel that came first found no goal)
        self.settle()

    def interrupts(self, rng: np.random.Generator, n: int) -> None:
        """Send n short PCM goals, each interrupting the one before (20-200 ms apart)."""
        for _ in range(n):
            self.send({'audio': tone(16000, 0.6), 'sample_rate': 16000, 'interrupt': True})
            time.sleep(float(rng.uniform(0.02, 0.2)))
        self.settle()

    def text_flood(self, rng: np.random.Generator, n: int) -> None:
        """Publish n say_text (hostile texts), then one say_cancel."""
        for _ in range(n):
            self.text_pub.publish(self.String(data=pick(rng, TEXTS)))
            self.counts['texts'] += 1
        self.cancel_flood(1)

    def cancel_flood(self, n: int) -> None:
        """Publish n say_cancel as fast as they go."""
        for _ in range(n):
            self.cancel_pub.publish(self.Empty())
            self.counts['cancels'] += 1

    def settle(self) -> None:
        """Wait for every goal sent to be answered and to end; count how each ended."""
        self.wait(lambda: all(f.done() for f in self.pending), BOUND_S)
        results = []
        for fut in self.pending:
            if not fut.done():
                self.counts['unanswered'] += 1
                continue
            handle = fut.result()
            if not handle.accepted:
                self.counts['rejected'] += 1
                continue
            self.counts['accepted'] += 1
            results.append(handle.get_result_async())
        if not self.wait(lambda: all(r.done() for r in results), BOUND_S):
            self.cancel_all()
            self.wait(lambda: all(r.done() for r in results), BOUND_S)
        for r in results:
            if not r.done():
                self.counts['unanswered'] += 1
                continue
            res = r.result()
            self.status[res.status] = self.status.get(res.status, 0) + 1
            msg = res.result.message
            if not msg or len(msg.splitlines()) != 1:       # every end says why, in a line
                self.counts['bad_messages'] += 1
        self.pending = []

    # -- after the attack ----------------------------------------------------------------
    def normal_goal(self, rate: int, tries: int = 3) -> str:
        """Say a plain text; return '' if it is said whole from its start, else what failed.

        A say_cancel of the flood still in flight may cancel it (topics and the action are
        not ordered): then it is sent again, up to ``tries`` times.
        """
        for _ in range(tries):
            why = self._say_plain(rate)
            if why != 'cancelled':
                return why
        return why

    def _say_plain(self, rate: int) -> str:
        fut = self.client.send_goal_async(self.Say.Goal(text='Hello, I am your robot.'))
        if not self.wait(fut.done, BOUND_S) or not fut.result().accepted:
            return 'not accepted'
        res = fut.result().get_result_async()
        if not self.wait(res.done, BOUND_S):
            return 'no result'
        out = res.result()
        if out.result.cancelled:
            return 'cancelled'
        if out.status != GoalStatus.STATUS_SUCCEEDED or not out.result.done:
            return f'status {out.status}: {out.result.message}'
        start = out.result.start.sec * 10 ** 9 + out.result.start.nanosec
        end = start + int(round(out.result.duration_s * 1e9))
        want = int(round(out.result.duration_s * rate))

        def chunks():
            return [c for c in list(self.audio) if start <= c[0] < end]
        self.wait(lambda: sum(n for _, n in chunks()) // 2 >= want, BOUND_S)
        got = chunks()
        if not got or got[0][0] != start:
            return 'its first audio chunk is not at its start stamp'
        if abs(sum(n for _, n in got) // 2 - want) > 1:
            return f'{sum(n for _, n in got) // 2} of its {want} samples heard'
        return ''


def audio_stamps_increase(audio: List) -> bool:
    """Whether the audio chunks' stamps, in the order heard, strictly increase."""
    stamps = np.array([s for s, _ in audio], dtype=np.int64)
    return bool(np.all(np.diff(stamps) > 0))


def joint_state_faults(states: List, limits: Dict, rate_hz: float) -> Dict[str, int]:
    """Count joint_states out of the URDF limits, or stepping over vmax x the tick.

    Steps are judged between ticks heard one period apart (as bench_fuzz: a tick not heard
    leaves the step across it unknown).
    """
    names = tuple(limits)
    states = [s for s in states if s[1] == names]
    if len(states) < 2:
        return {'ticks': len(states), 'out': 0, 'over': 0}
    ns = np.array([s[0] for s in states], dtype=np.int64)
    pos = np.array([s[2] for s in states], dtype=float)
    lo, hi, vmax = (np.array([limits[n][i] for n in names]) for i in range(3))
    gap = np.diff(ns) * 1e-9
    consecutive = gap <= 1.5 / rate_hz
    step = np.abs(np.diff(pos, axis=0))
    over = (step > vmax * (np.minimum(gap, 1.0 / rate_hz)[:, None] + 2e-9) + 1e-12).any(axis=1)
    return {'ticks': len(states), 'out': int(np.sum((pos < lo - 1e-9) | (pos > hi + 1e-9))),
            'over': int(np.sum(over & consecutive)), 'repeated': int(np.sum(np.diff(ns) <= 0))}
