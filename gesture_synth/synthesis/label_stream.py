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

"""Label messages in, committed motion out: the live decoder of decoder_node (no ROS).

:class:`LabelStreamDecoder` takes the chunks of ``prosody_labels`` and ``rhythm_envelope``
(:mod:`gesture_synth.nodes.messages` unpacks them) and runs a
:class:`~gesture_synth.synthesis.live.LiveDecoder` over segments of a stream:
:class:`~gesture_synth.synthesis.stream_policy.LabelStreamPolicy` decides where a segment
ends and the next begins (a new stream, the end marker, a gap too long to fill) and fills
the short gaps; the envelope is realigned to each segment's first frame
(:class:`~gesture_synth.synthesis.stream_policy.EnvelopeFeed`). A segment that gets no labels
for ``end_idle_s`` (its end marker was lost) is committed too. The motion to publish goes to
the caller's ``emit`` as it is made, as :class:`Emission` s with the stamp that plays it
``lag_s`` after its speech (so that what was committed before an error is out); frames,
gaps, streams and idle ends are counted.
"""

from dataclasses import dataclass
from typing import Callable

from gesture_synth.errors import ParameterError
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.synthesis.live import LiveDecoder
from gesture_synth.synthesis.stream_policy import (envelope_index, EnvelopeFeed,
                                                   LabelStreamPolicy)
from gesture_synth.timing import frames_to_seconds

#: Labels made for a lag_s further than this from the decoder's [s] are warned about.
LAG_TOLERANCE_S = 5e-4


@dataclass
class Emission:
    """Motion the decoder committed, and its phrases.

    Attributes
    ----------
    trajectory : Trajectory
        Model channels; times [s] from the stream start.
    stamp_s : float
        Wall time at which trajectory time 0 plays [s]: the stream start + lag_s.
    segments : list of (state, start_frame, n_frames)
        The decoder's recent committed phrases (a window), frames from ``origin``.
    origin : int
        The segment's first frame (from the stream start).
    begins : bool
        The first emission of its segment: phrases count from ``origin`` on.
    """

    trajectory: Trajectory
    stamp_s: float
    segments: list
    origin: int
    begins: bool = False


class LabelStreamDecoder:
    """Segments of label streams through a live decoder (see the module doc).

    Parameters
    ----------
    synth : Synthesizer
        Its model, realiser and ``rest_in_pauses`` decode.
    decode_lag : int
        The decoder's lag [frames] (:func:`~gesture_synth.synthesis.live.split_lag`).
    lag_s : float
        The chain's lag [s]: motion plays this long after its speech's stamps.
    max_gap_frames : int
        The longest gap filled with the last label.
    end_idle_s : float
        A segment without labels for this long is committed [s].
    remember_voice : bool
        Each segment goes on with the level reference of the one before (the voice heard
        so far, :class:`~gesture_synth.synthesis.live.VoiceMemory`), not a new one.

    ``stats`` counts ``frames`` decoded, ``gaps``, ``streams`` (segments begun),
    ``idle_ends`` and ``bad_messages``: the caller's count of messages it could not use.
    """

    def __init__(self, synth, decode_lag: int, lag_s: float, max_gap_frames: int,
                 end_idle_s: float, *, remember_voice: bool = False):
        self.synth, self.decode_lag, self.lag_s = synth, int(decode_lag), float(lag_s)
        self.remember_voice = bool(remember_voice)
        self._levels = None             # the level meter the next segment goes on with
        self.end_idle_s = float(end_idle_s)
        self.policy = LabelStreamPolicy(max_gap_frames)
        self.feed, self.live, self.last_rx = EnvelopeFeed(), None, 0.0
        self.segment_s, self.origin, self.next_frame = None, 0, 0
        self._fresh = False             # the open segment has emitted nothing yet
        self.stats = {'frames': 0, 'gaps': 0, 'bad_messages': 0, 'streams': 0,
                      'idle_ends': 0}

    @property
    def start_s(self) -> float:
        """Start stamp of the segment being decoded [s]; None once it is committed."""
        return self.segment_s if self.live is not None else None

    # -- checks ------------------------------------------------------------------------------
    def check(self, chunk) -> str:
        """Check a label chunk against the model; return a warning about its lag ('' if none).

        ParameterError for a label the model does not have.
        """
        n_labels = int(self.synth.model.hsmm.n_labels)
        if len(chunk.labels) and chunk.labels.max() >= n_labels:
            raise ParameterError(f'prosody_labels data[3:] has the label {chunk.labels.max()}; '
                                 f'the model has labels 0..{n_labels - 1}')
        lag_s = chunk.lag_s
        if lag_s is not None and abs(lag_s - self.lag_s) > LAG_TOLERANCE_S:
            return (f'prosody_labels were made for lag_s={lag_s:g} s, this decoder has '
                    f'lag_s={self.lag_s:g} s: set both to one value (the motion is '
                    f'{self.lag_s - lag_s:+.3f} s off its budget)')
        return ''

    # -- the streams -------------------------------------------------------------------------
    def take(self, chunk, now_s: float) -> tuple:
        """Plan a checked label chunk arriving at ``now_s`` (any clock: the one of idle).

        Returns (its :class:`~gesture_synth.synthesis.stream_policy.LabelStep`, for
        :meth:`apply`; a warning about a gap in the labels, or '').
        """
        self.last_rx = float(now_s)
        step = self.policy.take(chunk.first, chunk.start_s, chunk.labels)
        warning = ''
        if step.restart_gap:
            warning = (f'{step.restart_gap} frames of prosody labels are missing: '
                       f'restarting the decoder at frame {chunk.first}')
        elif step.filled:
            warning = (f'{step.filled} frames of prosody labels are missing (frames '
                       f'{chunk.first - step.filled}..{chunk.first - 1}): filled with the '
                       'last label')
        self.stats['gaps'] += bool(warning)
        return step, warning

    def apply(self, step, chunk, emit: Callable) -> None:
        """Do what :meth:`take` planned for ``chunk``; ``emit`` each :class:`Emission` made.

        In order: commit the open segment, begin the next one, decode the labels.
        """
        if step.finish:
            self._finish(emit)
        if step.begin is not None:
            self._begin(chunk.start_s, step.begin)
        if len(step.labels):
            self.next_frame += len(step.labels)
            self.stats['frames'] += len(step.labels)
            emit(self._emission(self.live.push(step.labels, self.feed.take())))

    def envelope(self, chunk) -> None:
        """Take an envelope chunk (a new stream's starts its feed afresh)."""
        if not self.policy.same_stream(chunk.start_s, self.feed.start_s):
            self.feed = EnvelopeFeed(chunk.start_s, chunk.first)
        self.feed.add(chunk)

    def idle(self, now_s: float, emit: Callable) -> bool:
        """Commit the open segment if no labels came for end_idle_s before ``now_s``.

        ``emit`` gets its last :class:`Emission`; returns True if it was committed.
        """
        if self.live is None or now_s - self.last_rx <= self.end_idle_s:
            return False
        self.stats['idle_ends'] += 1
        self.policy.close()
        self._finish(emit)
        return True

    def abandon(self) -> None:
        """Drop the segment after an unexpected error: the next stream starts afresh."""
        self.live = None
        self.policy.close()
        self.feed = EnvelopeFeed()

    # -- internals ---------------------------------------------------------------------------
    def _begin(self, start_s: float, frame: int) -> None:
        """Start a decoder segment at absolute frame ``frame`` of the stream start_s."""
        self.segment_s, self.origin, self.next_frame = start_s, frame, frame
        origin = envelope_index(frame)
        if self.policy.same_stream(start_s, self.feed.start_s):
            self.feed.restart(origin)
        else:
            self.feed = EnvelopeFeed(start_s, origin)
        self.live = LiveDecoder(self.synth.model, self.synth.realiser, self.decode_lag,
                                keep_s=self.lag_s, rest_in_pauses=self.synth.rest_in_pauses,
                                levels=self._levels)
        if self.remember_voice:
            self._levels = self.live.levels.meter
        self._fresh = True
        self.stats['streams'] += 1

    def _emission(self, traj: Trajectory) -> Emission:
        offset = frames_to_seconds(self.origin)
        begins, self._fresh = self._fresh, False
        return Emission(Trajectory(traj.joint_names, traj.times + offset, traj.positions,
                                   traj.labels), self.segment_s + self.lag_s,
                        list(self.live.segments), self.origin, begins)

    def _finish(self, emit: Callable) -> None:
        """Commit what the decoder holds; end the segment."""
        if self.live is not None:
            emit(self._emission(self.live.flush(
                end_s=frames_to_seconds(self.next_frame - self.origin))))
        self.live = None
