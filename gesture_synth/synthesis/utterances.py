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

"""A speaking robot's utterances: plan each one whole, queue them on one clock (no ROS).

The utterance timing of DESIGN.md. :class:`UtterancePlanner` turns one utterance of speech
(:class:`gesture_synth.audio.tts.Speech`) into arm motion in the robot's joints
(:meth:`Synthesizer.plan <gesture_synth.synthesis.synthesizer.Synthesizer.plan>`: exact decoding,
then
retargeting), sampled on a uniform grid from the first audio sample (time 0) to the last.
:class:`UtteranceQueue` puts utterances on an absolute clock [s], one shared start time for
the audio and the motion of each:

- say A, then B: B starts ``gap_s`` after A's motion ends; the arms are at rest between
  utterances (each utterance's motion rises from rest over ``blend_s`` and returns to it);
- interrupt: a new utterance starts at once (``lead_s`` from now); its motion blends from
  the pose the arms have at that instant instead of jumping to its own;
- cancel: the audio stops at the cancel time and the motion blends from its pose there to
  rest over ``blend_s``; utterances still waiting move up behind it.

:meth:`UtteranceQueue.pose` is the pose at any time, :meth:`~UtteranceQueue.render` and
:meth:`~UtteranceQueue.mix` the whole timeline as motion and sound (the command line writes a
video of them); a node publishes each :class:`Item` as audio chunks and one trajectory with
the same start stamp.
"""

from dataclasses import dataclass, field
import itertools
import logging

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.robot.blend_defaults import BLEND_RANGE_S, BLEND_S
from gesture_synth.robot.playback import smoothstep, smoothstep_s
from gesture_synth.synthesis.speech_context import plan_in_context, SpeechContext
from gesture_synth.synthesis.utterance_defaults import (CONTEXT_S, GAP_RANGE_S, GAP_S,
                                                        LEAD_RANGE_S, LEAD_S)
from gesture_synth.motion.trajectory import Trajectory

log = logging.getLogger(__name__)


@dataclass
class Utterance:
    """One planned utterance: its speech and the motion that goes with it.

    Attributes
    ----------
    speech : gesture_synth.audio.tts.Speech
    motion : Trajectory
        Robot joint angles [rad]; time 0 is the first audio sample, the last sample is at
        the end of the speech; uniform steps.
    segments : list of (state, start_frame, n_frames)
        The decoded gesture phrases (25 ms frames), for display.
    planned : Trajectory, optional
        The plan in the model's own channels (BVH Euler angles), before retargeting.
    """

    speech: object
    motion: Trajectory
    segments: list = field(default_factory=list)
    planned: Trajectory = None

    @property
    def duration_s(self) -> float:
        """Length of the speech [s]."""
        return self.speech.duration_s


class UtterancePlanner:
    """Speech in, an :class:`Utterance` in robot joints out.

    Parameters
    ----------
    synth : gesture_synth.synthesis.synthesizer.Synthesizer
    retarget : gesture_synth.robot.retarget.Retargeter, optional
        Maps the model's arm angles to the robot's joints; None keeps the model's channels.
    context_s : float
        How much of the speech said before (:meth:`said`) each utterance is planned after
        [s] (:mod:`gesture_synth.synthesis.speech_context`); 0 plans each on its own.
    """

    def __init__(self, synth, retarget=None, *, context_s: float = CONTEXT_S):
        self.synth, self.retarget = synth, retarget
        self.context = SpeechContext(context_s)

    @classmethod
    def load(cls, model_path=None, *, urdf=None, retarget_config=None,
             context_s: float = CONTEXT_S, **synth_kwargs):
        """Load a model (None: the shipped one) and a retargeting (None: the shipped avatar)."""
        from gesture_synth.robot.retarget import avatar_retargeter
        from gesture_synth.synthesis.synthesizer import Synthesizer
        synth = Synthesizer.load(model_path, **synth_kwargs)
        retarget, _ = avatar_retargeter(urdf, retarget_config)
        return cls(synth, retarget, context_s=context_s)

    @property
    def joint_names(self) -> list:
        """The joints of every planned motion."""
        if self.retarget is not None:
            return self.retarget.joint_names
        return list(self.synth.model.channel_names)

    def velocity_limits(self) -> np.ndarray:
        """Return the URDF velocity limit of every joint [rad/s] (inf where there is none)."""
        if self.retarget is None:
            return np.full(len(self.joint_names), np.inf)
        from gesture_synth.robot.kinematics import joint_limits
        limits = joint_limits(self.retarget.urdf)
        v = np.array([limits[n][2] for n in self.joint_names], dtype=float)
        return np.where(np.isfinite(v) & (v > 0), v, np.inf)

    def plan(self, speech) -> Utterance:
        """Plan the motion of a whole utterance after the speech said before it (exact, no lag).

        Planning does not add the utterance to that speech: :meth:`said` does, once it is
        said (a plan thrown away, or the warm-up's, is not).
        """
        planned, segments = plan_in_context(self.synth, speech.samples, speech.sample_rate,
                                            self.context)
        traj = planned if self.retarget is None else self.retarget.apply(planned)
        return Utterance(speech, on_grid(traj, speech.duration_s, self.synth.fps),
                         segments, planned)

    def said(self, speech) -> None:
        """Remember an utterance as said: the next ones are planned after it."""
        self.context.add(speech.samples, speech.sample_rate)


def on_grid(traj: Trajectory, duration_s: float, fps: float) -> Trajectory:
    """Resample ``traj`` at ``fps`` from 0 to exactly ``duration_s`` (ends held)."""
    n = max(2, int(np.floor(duration_s * fps + 1e-9)) + 1)
    times = np.arange(n) / fps
    if duration_s - times[-1] > 1e-6:
        times = np.append(times, duration_s)
    else:
        times[-1] = duration_s
    if len(traj) == 0:
        raise ParameterError('The planned motion is empty; the speech is too short to plan.')
    pos = traj.sample(times) if len(traj) > 1 else np.tile(traj.positions[0], (len(times), 1))
    idx = np.clip(np.searchsorted(traj.times, times, side='right') - 1, 0, len(traj) - 1)
    return Trajectory(list(traj.joint_names), times, pos, traj.labels[idx])


@dataclass
class Item:
    """One utterance on the queue's clock.

    Attributes
    ----------
    id : int
    utterance : Utterance
    start_s : float
        When its first audio sample and its first motion sample play [s, queue clock].
    motion : Trajectory
        What the arms do, times from start_s: rest (or the pose it took over from) at the
        start, rest at the end.
    audio_end_s : float
        When its audio stops [s]: the end of the speech, or the cancel time.
    cancelled : bool
    interrupts : bool
        It took over from a playing utterance (its motion starts from that pose).
    """

    id: int
    utterance: Utterance
    start_s: float
    motion: Trajectory
    audio_end_s: float
    cancelled: bool = False
    interrupts: bool = False

    @property
    def end_s(self) -> float:
        """When its motion ends (at rest) [s]."""
        return self.start_s + self.motion.duration_s

    @property
    def duration_s(self) -> float:
        """Length of its speech [s]."""
        return self.utterance.duration_s

    @property
    def dropped(self) -> bool:
        """It was cancelled before it started: nothing of it plays."""
        return self.cancelled and self.audio_end_s <= self.start_s


#: States of an item, see :meth:`UtteranceQueue.state`.
STATES = ('queued', 'playing', 'done', 'cancelled')


class UtteranceQueue:
    """Utterances on one clock: queueing, interrupting, cancelling, rest in between.

    Parameters
    ----------
    joint_names : list of str
        The joints of the utterances' motion.
    rest : array_like [shape=(n_joints,), rad], optional
        The rest pose (default all zero: the URDF arms hang down).
    blend_s : float
        Time to rise from and return to rest, and to blend into an interrupting utterance or
        to rest after a cancel [s].
    gap_s : float
        Rest between two queued utterances [s].
    lead_s : float
        How far after "now" an utterance that can start at once is scheduled [s]: time for
        its audio and motion to reach the robot before they play.
    velocity : array_like [shape=(n_joints,), rad/s], optional
        Joint velocity limits (the URDF's). A rise, return or blend that would move a joint
        faster than :data:`~gesture_synth.robot.blend_defaults.BLEND_SPEED_SHARE` times its limit
        lasts longer than ``blend_s``, so
        that a velocity-limited player follows it without falling behind the audio.
    """

    def __init__(self, joint_names, rest=None, *, blend_s: float = BLEND_S,
                 gap_s: float = GAP_S, lead_s: float = LEAD_S, velocity=None):
        self.joint_names = list(joint_names)
        n = len(self.joint_names)
        self.rest = np.zeros(n) if rest is None else np.asarray(rest, dtype=float).reshape(n)
        self.velocity = np.full(n, np.inf) if velocity is None else np.asarray(
            velocity, dtype=float).reshape(n)
        if np.any(np.isnan(self.velocity)) or np.any(self.velocity <= 0):
            raise ParameterError(f'velocity={self.velocity} must be > 0 rad/s per joint '
                                 '(inf for no limit).')
        for name, v, (lo, hi) in (('blend_s', blend_s, BLEND_RANGE_S),
                                  ('gap_s', gap_s, GAP_RANGE_S), ('lead_s', lead_s, LEAD_RANGE_S)):
            if not (np.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f'{name}={v!r} must be in [{lo:g}, {hi:g}] s.')
        self.blend_s, self.gap_s, self.lead_s = float(blend_s), float(gap_s), float(lead_s)
        self.items = []
        self._ids = itertools.count(1)

    # -- what plays when ---------------------------------------------------------------------
    def get(self, item_id: int) -> Item:
        """Return the item with this id (ParameterError if there is none)."""
        for item in self.items:
            if item.id == item_id:
                return item
        raise ParameterError(f'No utterance {item_id} on the queue.')

    def state(self, item_id: int, now_s: float) -> str:
        """Return 'queued', 'playing', 'done' or 'cancelled' for an item at now_s."""
        item = self.get(item_id)
        if item.cancelled:
            return 'cancelled'
        if now_s < item.start_s:
            return 'queued'
        return 'playing' if now_s < item.end_s else 'done'

    def progress(self, item_id: int, now_s: float) -> float:
        """Return the part of an item's speech played at now_s, 0..1."""
        item = self.get(item_id)
        t = min(now_s, item.audio_end_s)
        return float(np.clip((t - item.start_s) / max(item.duration_s, 1e-9), 0.0, 1.0))

    def pending(self, now_s: float) -> list:
        """Items that are neither done nor cancelled at now_s, by start time."""
        return [i for i in self.items if not i.cancelled and i.end_s > now_s]

    def pose(self, t_s: float) -> np.ndarray:
        """Return the pose at time t_s [shape=(n_joints,), rad]: rest when nothing plays."""
        for item in sorted(self.items, key=lambda i: i.start_s, reverse=True):
            if not item.dropped and item.start_s <= t_s <= item.end_s:
                return item.motion.sample(t_s - item.start_s)[0]
        return self.rest.copy()

    # -- changing it -------------------------------------------------------------------------
    def say(self, utterance: Utterance, now_s: float, *, interrupt: bool = False) -> Item:
        """Put an utterance on the queue and return its item (with its start time).

        Queued (default): it starts ``gap_s`` after the last utterance's motion ends, or
        ``lead_s`` from now if nothing is pending. ``interrupt=True``: it starts ``lead_s``
        from now; what plays then is cut there, what waits is cancelled, and the new
        motion blends from the pose of that instant.
        """
        if list(utterance.motion.joint_names) != self.joint_names:
            raise ParameterError(f'The utterance moves {list(utterance.motion.joint_names)}; '
                                 f'the queue has {self.joint_names}.')
        start = now_s + self.lead_s
        from_pose = None
        if interrupt:
            from_pose = self.pose(start)
            for item in self.pending(now_s):
                self._cut(item, start)
        else:
            ends = [i.end_s for i in self.items if not i.dropped and i.end_s > now_s]
            if ends:
                start = max(start, max(ends) + self.gap_s)
        motion = self._shape(utterance.motion, from_pose)
        item = Item(next(self._ids), utterance, float(start), motion,
                    float(start + utterance.duration_s), interrupts=from_pose is not None)
        self.items.append(item)
        log.info('utterance %d: %.2f s at %.3f s%s', item.id, item.duration_s, start,
                 ' (interrupting)' if interrupt else '')
        return item

    def cancel(self, now_s: float, item_id: int = None):
        """Cancel one item (or every pending one) at now_s.

        Returns the motion that replaces the rest of the playing item, from its pose at now_s
        to rest over :meth:`ramp_s` (at least ``blend_s``; a Trajectory with times from
        now_s), or None when nothing that cancel touched was playing. Waiting items move up
        behind it.
        """
        targets = self.pending(now_s) if item_id is None else [self.get(item_id)]
        blend = None
        for item in targets:
            if item.cancelled or item.end_s <= now_s:
                continue
            if item.start_s <= now_s:
                blend = self._cut(item, now_s, to_rest=True)
            else:
                item.cancelled, item.audio_end_s = True, item.start_s
        self._close_up(now_s)
        return blend

    def prune(self, now_s: float, keep_s: float = 60.0) -> None:
        """Forget items that ended more than keep_s before now_s."""
        self.items = [i for i in self.items if i.end_s + keep_s >= now_s]

    # -- the timeline as motion and sound -----------------------------------------------------
    def render(self, t0_s: float, t1_s: float, fps: float) -> Trajectory:
        """Return the poses from t0_s to t1_s at fps (times from t0_s)."""
        times = np.arange(int(np.floor((t1_s - t0_s) * fps + 1e-9)) + 1) / fps
        pos = np.array([self.pose(t0_s + t) for t in times]).reshape(len(times), -1)
        labels = np.full(len(times), -1)
        for item in self.items:
            if item.dropped:
                continue
            inside = (times + t0_s >= item.start_s) & (times + t0_s <= item.end_s)
            if inside.any():
                lab = item.motion.labels
                idx = np.searchsorted(item.motion.times, times[inside] + t0_s - item.start_s)
                labels[inside] = lab[np.clip(idx, 0, len(lab) - 1)]
        return Trajectory(self.joint_names, times, pos, labels)

    def mix(self, t0_s: float, t1_s: float, sample_rate: int) -> np.ndarray:
        """Return the audio of every item from t0_s to t1_s at sample_rate, as one track."""
        from gesture_synth.audio.io import resample
        out = np.zeros(int(round((t1_s - t0_s) * sample_rate)), dtype=np.float32)
        for item in self.items:
            speech = item.utterance.speech
            y = resample(speech.samples, speech.sample_rate, int(sample_rate))
            y = y[:max(0, int(round((item.audio_end_s - item.start_s) * sample_rate)))]
            a = int(round((item.start_s - t0_s) * sample_rate))
            lo, hi = max(a, 0), min(a + len(y), len(out))
            if hi > lo:
                out[lo:hi] += y[lo - a:hi - a]
        return np.clip(out, -1.0, 1.0)

    def end_s(self) -> float:
        """When the last item's motion ends [s] (0 for an empty queue)."""
        return max([i.end_s for i in self.items if not i.dropped], default=0.0)

    # -- internals ---------------------------------------------------------------------------
    def ramp_s(self, distance) -> float:
        """Return how long a smoothstep over ``distance`` [rad per joint] must last [s].

        At least ``blend_s``; longer where a joint would exceed
        :data:`~gesture_synth.robot.blend_defaults.BLEND_SPEED_SHARE` times its velocity limit
        (:func:`~gesture_synth.robot.playback.smoothstep_s`).
        """
        return float(max(self.blend_s, smoothstep_s(distance, self.velocity)))

    def _shape(self, motion: Trajectory, from_pose=None) -> Trajectory:
        """Rise from rest (or from_pose) and return to rest inside the motion.

        Each ramp lasts :meth:`ramp_s` of the distance it covers (at least blend_s); both
        fit inside the utterance.
        """
        tau = motion.times - motion.times[0]
        dur = tau[-1] if len(tau) else 0.0
        dev = np.abs(motion.positions - self.rest)
        start = from_pose if from_pose is not None else self.rest
        window = max(2.0 * self.blend_s, 1.0)
        b_in = self.ramp_s(dev[tau <= window].max(axis=0) + np.abs(np.asarray(start) - self.rest))
        b_out = self.ramp_s(dev[tau >= dur - window].max(axis=0))
        if b_in + b_out > dur > 0:
            b_in, b_out = b_in * dur / (b_in + b_out), b_out * dur / (b_in + b_out)
        w_in = smoothstep(tau / max(b_in, 1e-9))[:, None]
        w_out = smoothstep((dur - tau) / max(b_out, 1e-9))[:, None]
        pos = self.rest + w_in * w_out * (motion.positions - self.rest)
        if from_pose is not None:
            pos = pos + (1.0 - w_in) * (np.asarray(from_pose) - self.rest)
        return Trajectory(self.joint_names, tau, pos, motion.labels)

    def _cut(self, item: Item, t_s: float, *, to_rest: bool = False):
        """End an item at t_s; with to_rest, blend from its pose there to rest.

        Returns the blend (times from t_s) or None.
        """
        rel = t_s - item.start_s
        item.audio_end_s = min(item.audio_end_s, max(t_s, item.start_s))
        if rel <= 0:
            item.cancelled = True
            return None
        pose = item.motion.sample(rel)[0]
        keep = item.motion.times < rel - 1e-9
        times, pos = item.motion.times[keep], item.motion.positions[keep]
        labels = item.motion.labels[keep]
        blend = None
        if to_rest:
            step = float(np.median(np.diff(item.motion.times))) if len(item.motion) > 1 \
                else 1.0 / 30.0
            b = self.ramp_s(pose - self.rest)
            n = max(1, int(np.ceil(b / step)))
            bt = np.linspace(0.0, b, n + 1) if b > 0 else np.zeros(1)
            bp = self.rest + (1.0 - smoothstep(bt / max(b, 1e-9)))[:, None] * (pose - self.rest)
            blend = Trajectory(self.joint_names, bt, bp)
            times = np.concatenate([times, rel + bt])
            pos = np.concatenate([pos, bp])
            labels = np.concatenate([labels, np.full(len(bt), -1)])
        else:
            times, pos = np.append(times, rel), np.vstack([pos, pose])
            labels = np.append(labels, -1)
        item.motion = Trajectory(self.joint_names, times, pos, labels)
        item.cancelled = True
        return blend

    def _close_up(self, now_s: float) -> None:
        """Chain waiting (not interrupting) items again behind what still plays."""
        started = [i for i in self.items
                   if not i.dropped and i.start_s <= now_s and i.end_s > now_s]
        prev_end = max([i.end_s for i in started], default=None)
        for item in sorted(self.pending(now_s), key=lambda i: i.start_s):
            if item.start_s <= now_s:
                continue
            start = now_s + self.lead_s
            if prev_end is not None:
                start = max(start, prev_end + self.gap_s)
            if not item.interrupts:            # earlier, or later when it would overlap
                shift = start - item.start_s
                item.start_s += shift
                item.audio_end_s += shift
            prev_end = item.end_s
