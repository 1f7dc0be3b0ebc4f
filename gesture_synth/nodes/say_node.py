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

"""speech_gestures: say a text (or another TTS's audio) with arm gestures (utterance timing).

Interfaces:

- action ``say`` (``gesture_synth_interfaces/action/Say``): goal = a text for the TTS or the
  PCM audio of an utterance, and whether it interrupts; feedback = state and progress; result
  = done or cancelled, with the start stamp. Goals queue behind each other; cancelling one
  stops its audio and blends the arms to rest.
- topics: ``say_text`` (``std_msgs/String``: queue a text), ``say_cancel`` (``std_msgs/Empty``:
  cancel everything).
- out: ``audio`` (``audio_common_msgs/AudioDataStamped``, S16LE mono chunks of ``chunk_ms``
  published at their stamps' wall time, so any audio player node plays them),
  ``audio_info`` (latched, repeated), and ``gesture_trajectory``
  (``trajectory_msgs/JointTrajectory`` in URDF joints, for player_node), whose header stamp
  is the stamp of the utterance's first audio chunk.

Everything that decides is the core's (:mod:`gesture_synth.audio.say_request`,
:mod:`gesture_synth.audio.tts`, :mod:`gesture_synth.synthesis.utterances`; what goes out
when: :mod:`gesture_synth.synthesis.audio_pacing`, :mod:`gesture_synth.synthesis.motion_pacing`);
this node converts goals and messages, keeps the clock and publishes. A goal is checked at once
(:func:`~gesture_synth.audio.say_request.check_request`: a bad one is answered in a line
without waiting); the TTS and the planning run as jobs on a thread of their own
(:class:`~gesture_synth.synthesis.jobs.JobWorker`: in arrival order, each with a cancel
event that kills its TTS process group); the audio is paced by a thread of
its own. Each goal waits for its utterance in an executor thread, looking at its cancel
request all the while, so run the node with a multi-threaded executor of more than
:data:`MAX_GOALS` threads (``main`` does); more goals at once are rejected, and more than
MAX_GOALS waiting say_text messages are dropped with a warning: a flood never takes the
threads that answer cancels. The action and the topics in are offered only once the chain
downstream has subscribed (``wait_for_subscribers``, default ``gesture_trajectory``; or
after ``wait_timeout_s``).
"""

from concurrent.futures import CancelledError, TimeoutError as FutureTimeout
import sys
import threading
import warnings

from audio_common_msgs.msg import AudioDataStamped
from gesture_synth_interfaces.action import Say
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty, String
from trajectory_msgs.msg import JointTrajectory

from gesture_synth.audio.io import float_to_pcm16, MAX_RATE_HZ, MIN_RATE_HZ, resample
from gesture_synth.audio.say_request import check_request, speak
from gesture_synth.audio.tts import (check_voice, ESPEAK_RATE_WPM, make_engine, Speech,
                                     TIMEOUT_S)
from gesture_synth.errors import Cancelled, GestureSynthError
from gesture_synth.robot.blend_defaults import BLEND_RANGE_S, BLEND_S
from gesture_synth.robot.rest_pose import load_rest_pose, rest_vector
from gesture_synth.synthesis.audio_pacing import AudioPacer
from gesture_synth.synthesis.jobs import Job, JobWorker
from gesture_synth.synthesis.motion_pacing import MotionPacer
from gesture_synth.audio.warm_up_sound import warm_up_sound
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.synthesis.utterance_defaults import GAP_RANGE_S, GAP_S, LEAD_S
from gesture_synth.synthesis.utterances import UtterancePlanner, UtteranceQueue
from gesture_synth.timing import WORKING_SR
from gesture_synth.nodes.bridge.action_server import WholeActionServer
from gesture_synth.nodes.bridge.audio_info import latched_audio_info
from gesture_synth.nodes.bridge.chain_gate import ChainGate
from gesture_synth.nodes.bridge.conversions import to_time_msg, trajectory_to_msg
from gesture_synth.nodes.bridge.parameters import (declare_context, declare_retargeting,
                                                   declare_rule_parameters, describe)
from gesture_synth.nodes.bridge.qos import AUDIO_QOS, TRAJECTORY_QOS
from gesture_synth.nodes.bridge.ros_logging import LoggingBridge
from gesture_synth.nodes.bridge.runner import run

#: Topics whose subscribers mean the chain is up, by default: the player's.
CHAIN_TOPICS = ['gesture_trajectory']
#: How often a goal's feedback is sent [s].
FEEDBACK_PERIOD_S = 0.1
#: Goals accepted at once (each waits in an executor thread until its utterance ends);
#: ``main`` runs this many threads plus a few for everything else.
MAX_GOALS = 16
#: Jobs on the worker at once, cancelled ones included (a goal cancelled while a plan runs
#: ends at once, its job when the worker reaches it): more are refused.
MAX_JOBS = 2 * MAX_GOALS
#: The action's goal, cancel and result services: reliable and deep. rclpy's default keeps
#: the last 10 requests, so a burst beyond them may drop some, whose senders then get no
#: answer at all, not even a rejection; 1000 holds 10 s of a 100 goals/s flood.
SERVICE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)


class SpeechGestures(LoggingBridge, Node):
    """The ``say`` action and topics in; audio and gesture_trajectory out, one start stamp."""

    def __init__(self, **kwargs):
        super().__init__('speech_gestures', **kwargs)
        d = self.declare_parameter
        d('model', '', describe("Model file ('' = the shipped model); read-only.",
                                read_only=True))
        d('tts', 'espeak-ng', describe(
            "TTS engine: 'espeak-ng' or 'command:<command line with {wav} {text} {voice}>'; "
            'read-only.', read_only=True))
        d('voice', 'en-us', describe('Voice of the TTS when a goal names none (a name).'))
        d('tts_timeout_s', TIMEOUT_S, describe(
            'Longest one TTS call may take [s]; then the engine and everything it started '
            'are killed; read-only.', lo=0.1, hi=600.0, read_only=True))
        d('max_utterance_s', 60.0, describe(
            'Longest utterance [s]: longer PCM goals are refused from their header, longer '
            'TTS speech before it is planned.', lo=1.0, hi=600.0))
        d('rate_wpm', 160, describe('Speaking rate of espeak-ng [words/min].',
                                    lo=ESPEAK_RATE_WPM[0], hi=ESPEAK_RATE_WPM[1]))
        d('sample_rate', 22050, describe('Rate of the published audio [Hz]; read-only.',
                                         lo=MIN_RATE_HZ, hi=MAX_RATE_HZ, read_only=True))
        d('chunk_ms', 20.0, describe('Length of one audio chunk [ms]; read-only.', lo=5.0,
                                     hi=200.0, read_only=True))
        d('blend_s', BLEND_S, describe('Rise from / return to rest, blend after cancel [s]; '
                                       'read-only.', lo=BLEND_RANGE_S[0], hi=BLEND_RANGE_S[1],
                                       read_only=True))
        d('gap_s', GAP_S, describe('Rest between queued utterances [s]; read-only.',
                                   lo=GAP_RANGE_S[0], hi=GAP_RANGE_S[1], read_only=True))
        # (at least 20 ms: the audio and the trajectory need time to reach their subscribers)
        d('lead_s', LEAD_S, describe('An utterance that can start at once starts this long '
                                     'after it is planned [s]; read-only.', lo=0.02, hi=5.0,
                                     read_only=True))
        d('rest_pose', '', describe("The arms' rest pose file, shared with player_node and "
                                    "dynamixel_arms ('' = config/rest_pose.yaml); read-only.",
                                    read_only=True))
        d('frame_id', '', describe('header.frame_id of audio and gesture_trajectory.'))
        get = self.get_parameter
        retarget = declare_retargeting(self)
        rules = declare_rule_parameters(self)
        self.planner = UtterancePlanner(Synthesizer.load(get('model').value or None, **rules),
                                        retarget, context_s=declare_context(self))
        names = self.planner.joint_names
        self.queue = UtteranceQueue(names, rest_vector(names, load_rest_pose(
                                        get('rest_pose').value)),
                                    blend_s=get('blend_s').value, gap_s=get('gap_s').value,
                                    lead_s=get('lead_s').value,
                                    velocity=self.planner.velocity_limits())
        self.engine = make_engine(get('tts').value, voice=get('voice').value,
                                  rate_wpm=int(get('rate_wpm').value),
                                  timeout_s=get('tts_timeout_s').value)
        self.rate = int(get('sample_rate').value)
        self.chunk = max(1, int(round(get('chunk_ms').value * 1e-3 * self.rate)))
        self._lock = threading.RLock()
        self.pacer = AudioPacer(self.rate, self.chunk)   # each item's speech, and what is out
        self.trajectories = MotionPacer(self.queue.lead_s)   # which are out
        self._closing = False
        self._goals = 0          # accepted goals not finished
        self._texts = 0          # say_text jobs on the worker
        self.jobs = JobWorker(self._make, max_jobs=MAX_JOBS, name='say_plan')
        self._warm_up()
        self._audio_pub = self.create_publisher(AudioDataStamped, 'audio', AUDIO_QOS)
        latched_audio_info(self, self.rate, 1)
        self._traj_pub = self.create_publisher(JointTrajectory, 'gesture_trajectory',
                                               TRAJECTORY_QOS)
        self._gate = ChainGate(self, CHAIN_TOPICS, {'audio': self._audio_pub,
                                                    'gesture_trajectory': self._traj_pub})
        self._action = None
        self._gate_timer = self.create_timer(0.05, self._offer_when_ready)
        self._stop = threading.Event()
        self._pacer = threading.Thread(target=self._pace, name='say_audio', daemon=True)
        self._pacer.start()
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(f'speech_gestures: action say, topics say_text/say_cancel; '
                               f'{len(names)} joints, audio {self.rate} Hz')

    def _offer_when_ready(self) -> None:
        """Offer the say action and topics once the chain is ready (:class:`ChainGate`).

        A goal before the player has subscribed would play its audio to arms that never
        move; until then ``say`` is not offered, so a client's wait_for_server waits.
        """
        if self._action is not None or not self._gate.ready():
            return
        self.destroy_timer(self._gate_timer)
        calls = ReentrantCallbackGroup()
        self.create_subscription(String, 'say_text', self._on_text, TRAJECTORY_QOS,
                                 callback_group=calls)
        self.create_subscription(Empty, 'say_cancel', self._on_cancel_all, TRAJECTORY_QOS,
                                 callback_group=calls)
        self._action = WholeActionServer(
            self, Say, 'say', execute_callback=self._execute, goal_callback=self._on_goal,
            cancel_callback=lambda handle: CancelResponse.ACCEPT, callback_group=calls,
            goal_service_qos_profile=SERVICE_QOS, result_service_qos_profile=SERVICE_QOS,
            cancel_service_qos_profile=SERVICE_QOS)

    # -- the core, called ------------------------------------------------------------------
    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _warm_up(self) -> None:
        """Plan the chain's warm-up sound once (loads the compiled code)."""
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            try:
                self.planner.plan(Speech(warm_up_sound(), WORKING_SR))
            except GestureSynthError:
                pass

    def _max_s(self) -> float:
        return float(self.get_parameter('max_utterance_s').value)

    def _make(self, job: Job, request, interrupt: bool):
        """Speak, plan and queue a request (the jobs' thread); return its item.

        Cancelled when its cancel event is set on the way: the TTS is killed, a plan in
        progress is finished and thrown away, nothing is queued.
        """
        with warnings.catch_warnings(record=True) as caught:    # (clipped audio, ...): logged
            warnings.simplefilter('always')
            speech = speak(request, self.engine, rate=self.rate,
                           max_duration_s=self._max_s(), cancel=job.cancel)
            if job.cancel.is_set():
                raise Cancelled('cancelled before it started.')
            utterance = self.planner.plan(speech)
            pcm = float_to_pcm16(resample(speech.samples, speech.sample_rate, self.rate))
        for w in caught:
            self.get_logger().warning(f'say: {w.message}', throttle_duration_sec=1.0)
        with self._lock:
            if job.cancel.is_set():
                raise Cancelled('cancelled before it started.')
            item = self.queue.say(utterance, self._now_s(), interrupt=interrupt)
            self.planner.said(speech)
            self.pacer.add(item.id, pcm)
            job.item = item
            self._publish_due(self._now_s())
        return item

    def _cancel(self, item_id=None) -> None:
        """Cancel one item (None: all) now: its audio stops, the arms blend to rest.

        At :meth:`AudioPacer.cancel_time`: the sound stops where the blend to rest begins.
        """
        with self._lock:
            now = self.pacer.cancel_time(self.queue.items, self._now_s(), item_id)
            for motion in self.trajectories.cut(self.queue.cancel(now, item_id), now):
                self._publish_motion(motion)
            self._publish_due(now)

    # -- publishing -------------------------------------------------------------------------
    def _publish_motion(self, motion) -> None:
        self._traj_pub.publish(trajectory_to_msg(motion.trajectory, motion.start_s,
                                                 self.get_parameter('frame_id').value))

    def _publish_due(self, now: float) -> None:
        """Publish what is due: trajectories lead_s ahead, audio chunks at their stamps."""
        frame_id = self.get_parameter('frame_id').value
        for motion in self.trajectories.due(self.queue.items, now):
            self._publish_motion(motion)
        for chunk in self.pacer.due(self.queue.items, now):
            msg = AudioDataStamped()
            msg.header.stamp = to_time_msg(chunk.stamp_s)
            msg.header.frame_id = frame_id
            msg.audio.data = chunk.pcm.tobytes()
            self._audio_pub.publish(msg)

    def _pace(self) -> None:
        """Publish what is due every half chunk until the node is destroyed (own thread)."""
        period = self.chunk / self.rate / 2
        while not self._stop.wait(period):
            try:
                self._tick()
            except Exception as exc:  # the pacer must not die
                self.get_logger().error(f'audio pacing: {type(exc).__name__}: {exc}',
                                        throttle_duration_sec=2.0)

    def _tick(self) -> None:
        with self._lock:
            now = self._now_s()
            self._publish_due(now)
            self.queue.prune(now)
            kept = [i.id for i in self.queue.items]
            self.pacer.forget(kept)
            self.trajectories.forget(kept)

    # -- callbacks --------------------------------------------------------------------------
    def _on_text(self, msg: String) -> None:
        """Queue a text; never wait for it (a flood must not hold the executor)."""
        log = self.get_logger()
        try:
            request = check_request(msg.data, max_duration_s=self._max_s())
        except GestureSynthError as exc:
            log.warning(f'say_text ignored: {exc}', throttle_duration_sec=1.0)
            return
        with self._lock:
            if self._texts >= MAX_GOALS:
                log.warning(f'say_text ignored: {MAX_GOALS} texts are waiting to be said',
                            throttle_duration_sec=1.0)
                return
            try:
                job = self.jobs.submit(request, False)
            except GestureSynthError as exc:
                log.warning(f'say_text ignored: {exc}', throttle_duration_sec=1.0)
                return
            self._texts += 1
        job.future.add_done_callback(self._text_done)

    def _text_done(self, future) -> None:
        with self._lock:
            self._texts -= 1
        exc = future.exception() if not future.cancelled() else None
        if isinstance(exc, GestureSynthError) and not isinstance(exc, Cancelled):
            self.get_logger().warning(f'say_text ignored: {exc}', throttle_duration_sec=1.0)
        elif exc is not None and not isinstance(exc, Cancelled):
            self.get_logger().error(f'say_text failed: {type(exc).__name__}: {exc}',
                                    throttle_duration_sec=1.0)

    def _on_cancel_all(self, _msg: Empty) -> None:
        with self._lock:
            self.jobs.cancel_all()
            self._cancel(None)

    def _on_goal(self, _goal) -> GoalResponse:
        with self._lock:
            if self._goals >= MAX_GOALS:
                self.get_logger().warning(f'say: {MAX_GOALS} goals are pending; goal rejected')
                return GoalResponse.REJECT
            self._goals += 1
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle):
        try:
            return self._follow(goal_handle)
        finally:
            with self._lock:
                self._goals -= 1

    def _follow(self, goal_handle):
        """Plan and queue a goal's utterance, send feedback until it ends, return its result."""
        goal = goal_handle.request
        try:
            request = check_request(goal.text, goal.voice, goal.audio, goal.sample_rate,
                                    goal.channels, goal.sample_format,
                                    max_duration_s=self._max_s())
            job = self.jobs.submit(request, goal.interrupt)
        except GestureSynthError as exc:
            goal_handle.abort()
            return Say.Result(message=str(exc))
        item = self._wait_for_item(goal_handle, job)
        if isinstance(item, Say.Result):
            return item
        start = to_time_msg(item.start_s)
        wake = threading.Event()
        while True:
            with self._lock:
                now = self._now_s()
                state = self.queue.state(item.id, now)
                progress = self.queue.progress(item.id, now)
            if state == 'done':
                goal_handle.succeed()
                return Say.Result(done=True, start=start, duration_s=item.duration_s,
                                  message='said')
            if goal_handle.is_cancel_requested and state != 'cancelled':
                self._cancel(item.id)
                continue
            if state == 'cancelled' or self._closing:
                result = Say.Result(cancelled=True, start=start, duration_s=item.duration_s,
                                    message=f'cancelled at {progress:.0%}')
                if goal_handle.is_cancel_requested:
                    goal_handle.canceled()
                else:
                    result.message = f'interrupted at {progress:.0%}'
                    goal_handle.abort()
                return result
            goal_handle.publish_feedback(Say.Feedback(state=state, progress=float(progress),
                                                      start=start))
            wake.wait(FEEDBACK_PERIOD_S)

    def _wait_for_item(self, goal_handle, job: Job):
        """Return the goal's queued item, or its result if it ends before it is queued.

        A cancel request (or the node closing) stops the job at once: its TTS is killed and
        the goal answered without waiting for the worker.
        """
        while True:
            if goal_handle.is_cancel_requested or self._closing:
                with self._lock:
                    job.cancel.set()
                    item = job.item
                if item is not None:            # (queued just before the cancel)
                    return item
                return self._end_early(goal_handle, 'cancelled before it started')
            try:
                return job.future.result(timeout=FEEDBACK_PERIOD_S)
            except FutureTimeout:
                continue
            except (Cancelled, CancelledError):    # (CancelledError: the node closes)
                return self._end_early(goal_handle, 'cancelled before it started')
            except GestureSynthError as exc:
                goal_handle.abort()
                return Say.Result(message=str(exc))
            except Exception as exc:  # (MemoryError, OSError: the goal still gets a line)
                self.get_logger().error(f'say: {type(exc).__name__}: {exc}')
                goal_handle.abort()
                return Say.Result(message=f'the utterance could not be made: '
                                          f'{type(exc).__name__}: {exc}'.splitlines()[0])

    @staticmethod
    def _end_early(goal_handle, message: str):
        """End a goal cancelled before its utterance was queued (by itself or say_cancel)."""
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        return Say.Result(cancelled=True, message=message)

    def _on_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == 'voice':
                try:
                    check_voice(str(p.value))
                except GestureSynthError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        for p in params:
            if p.name == 'voice':
                self.engine.voice = str(p.value)
            elif p.name == 'rate_wpm':
                self.engine.set_rate(int(p.value))      # (a command: engine has its own)
        return SetParametersResult(successful=True)

    def destroy_node(self):
        """Stop the planning worker and the logging bridge, then destroy the node."""
        self._closing = True
        self.jobs.close()
        self._stop.set()
        self._pacer.join(timeout=2.0)
        if self._action is not None:
            self._action.destroy()
        return super().destroy_node()


def main(args=None) -> int:
    """Run speech_gestures with a multi-threaded executor until Ctrl-C or SIGTERM."""
    return run(SpeechGestures, 'speech_gestures', args, threads=MAX_GOALS + 4)


if __name__ == '__main__':
    sys.exit(main())
