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

"""How the live timing turns messages that arrive into streams: gaps, restarts, idle ends.

The nodes only convert messages and call these (no ROS here, so the policies are unit-tested
without rclpy):

- :class:`AudioStreamPolicy`: audio chunks by their stamps. The stream's samples are its
  clock (frame i is at the start stamp + i hops), so a chunk stamped later than the samples
  so far reach by more than ``gap_tolerance_s`` is a gap, filled with silence so that frame
  indices keep matching the stamps. The lead is measured against the samples, not against
  the last chunk's stamp: gaps under the tolerance (a lost 20 ms chunk) add up until they
  are filled, so the motion never drifts from the sound by more than the tolerance, while
  stamp jitter, which does not add up, fills nothing; a jump of more than
  ``new_stream_gap_s`` (either way) or a change of format starts a new stream; no audio for
  ``end_idle_s`` of wall time ends the stream, so that the labels held back for the lag come
  out while their motion is still due (an utterance's tail is not kept until the next one).
- :func:`clean_samples`: non-finite samples are a dropout (zeroed), beyond full scale clipped.
- :class:`FormatWait`: the first chunks wait a little for the audio_info a publisher offers.
- :class:`LabelStreamPolicy`: prosody labels by frame index. Frame gaps up to
  ``max_gap_frames`` are filled with the last label, longer ones commit the decoder and
  restart it at the new frame; repeated frames are dropped; a new stream start commits the
  old stream; labels after an idle end (or an end marker) start a new decoder segment.
- :class:`EnvelopeFeed`: rhythm envelope samples realigned by index (gaps zero-filled,
  repeats dropped, bounded fills).
- :func:`info_subscription`: the audio_info QoS that matches every publisher on the topic.
- :func:`warm_up`: the core run once, so the first chunk of the first stream is not slowed
  by loading compiled code; :func:`warm_up_resampling` likewise for audio of another rate.
"""

from dataclasses import dataclass

import numpy as np

from gesture_synth.audio.warm_up_sound import warm_up_sound
from gesture_synth.timing import D_MAX_S, ENVELOPE_RATE, frames_to_seconds, WORKING_SR

#: Longest gap of the envelope [samples] filled with zeros (D_max); longer ones resync.
MAX_FILL = int(D_MAX_S * ENVELOPE_RATE)


@dataclass
class ChunkPlacement:
    """Where an audio chunk goes.

    ``new_stream`` ends the open stream before it (why: ``reason``); ``fill`` zero samples
    (native rate) go in front of it; ``gap_s`` is the stamp gap seen (0 if none).
    """

    new_stream: bool = False
    fill: int = 0
    gap_s: float = 0.0
    reason: str = ''


class AudioStreamPolicy:
    """The audio stamp-gap and stream policy (see the module doc); times in seconds.

    Stamps of 0 mean unstamped audio: it is timed by its sample count, its gaps unseen.
    """

    def __init__(self, gap_tolerance_s: float, new_stream_gap_s: float, end_idle_s: float):
        self.gap_tolerance_s = float(gap_tolerance_s)
        self.new_stream_gap_s = float(new_stream_gap_s)
        self.end_idle_s = float(end_idle_s)
        self.start_s = None           # stream start stamp; None: no stream
        self.format = None            # (rate, channels, sample_format) of the stream
        self.prev_end_s = 0.0         # where the stream's samples so far end [stamp clock]
        self.last_rx_s = 0.0          # wall time of the last chunk

    @property
    def open(self) -> bool:
        """Whether a stream is open."""
        return self.start_s is not None

    def place(self, stamp_s: float, fmt: tuple) -> ChunkPlacement:
        """Decide where a chunk stamped ``stamp_s`` of format (rate, channels, fmt) goes."""
        if not self.open:
            return ChunkPlacement()
        if fmt != self.format:
            return ChunkPlacement(new_stream=True, reason=f'the format changed to {fmt}')
        if stamp_s <= 0.0:
            return ChunkPlacement()
        gap = stamp_s - self.prev_end_s            # the stamps' lead over the samples
        if abs(gap) > self.new_stream_gap_s:
            return ChunkPlacement(new_stream=True, gap_s=gap,
                                  reason=f'audio stamps jump by {gap:+.3f} s')
        if gap > self.gap_tolerance_s:
            return ChunkPlacement(fill=int(round(gap * fmt[0])), gap_s=gap)
        return ChunkPlacement()

    def begin(self, stamp_s: float, fmt: tuple) -> None:
        """Open a stream whose first sample is at ``stamp_s`` (the wall time if unstamped)."""
        self.start_s, self.prev_end_s, self.format = float(stamp_s), float(stamp_s), fmt

    def advance(self, n_native: int, now_s: float) -> None:
        """Record a chunk of ``n_native`` samples (fill included), received at ``now_s``."""
        self.prev_end_s += n_native / self.format[0]
        self.last_rx_s = float(now_s)

    def idle(self, now_s: float) -> bool:
        """Return True if a stream is open and no chunk came for ``end_idle_s`` of wall time."""
        return self.open and now_s - self.last_rx_s > self.end_idle_s

    def end(self) -> float:
        """Close the stream; return its start stamp."""
        start, self.start_s = self.start_s, None
        return start


def clean_samples(x: np.ndarray) -> tuple:
    """Return (samples, number of non-finite ones, clipped?): NaN/inf zeroed, beyond ±1 clipped.

    NaN or inf would poison the running normalisation and the decoder for the rest of the
    stream; a float sample beyond ±1 is clipped as a converter would.
    """
    bad = ~np.isfinite(x)
    n_bad = int(bad.sum())
    if n_bad:
        x = np.where(bad, 0.0, x).astype(np.float32)
    clipped = bool(np.abs(x).max(initial=0.0) > 1.0)
    if clipped:
        x = np.clip(x, -1.0, 1.0).astype(np.float32)
    return x, n_bad, clipped


#: Longest wait of the first audio chunks for the audio_info a publisher offers [s]: over
#: the period at which the sources repeat it (bridge.audio_info.INFO_PERIOD_S, 0.5 s).
FORMAT_WAIT_S = 0.75


class FormatWait:
    """Whether an audio subscriber's first chunks wait for their format (times in seconds).

    A subscriber may get the first chunks before the first ``audio_info`` (it subscribed
    both at once, and a latched sample can come a heartbeat later). Decoded with the
    parameters' format, 22.05 kHz speech read as 16 kHz, and when the audio_info came the
    format changed under the stream: a new stream, the first 0.2-0.3 s of labels lost
    (test_ros_ready, 3 runs in 4 here). So while the format is unknown and ``audio_info``
    has a publisher, chunks are held, for at most ``wait_s`` from the first one; without a
    publisher, or once the format is known or the wait is over, nothing is held again.
    """

    def __init__(self, wait_s: float = FORMAT_WAIT_S):
        self.wait_s = float(wait_s)
        self.since = None             # arrival of the first held chunk; None: none held
        self.over = False             # the wait is over for good

    def hold(self, now_s: float, known: bool, offered: bool) -> bool:
        """Return True if a chunk arriving at ``now_s`` waits (``known``: the format is)."""
        if self.over or known or not (offered or self.since is not None):
            self.over = True
            return False
        if self.since is None:
            self.since = float(now_s)
        return not self.expired(now_s)

    def end(self) -> None:
        """End the wait: the format came, nothing waits from now on."""
        self.over = True

    def expired(self, now_s: float) -> bool:
        """Return True once, when the wait for a format that did not come runs out."""
        if self.over or self.since is None or now_s - self.since < self.wait_s:
            return False
        self.over = True
        return True


@dataclass
class LabelStep:
    """What the decoder does with one label message.

    In this order: commit its segment (``finish``), start one at frame ``begin`` (None: no),
    push ``labels``. ``filled`` frames of them repeat the last label over a gap;
    ``restart_gap`` > 0 is a gap too long to fill.
    """

    finish: bool
    begin: int
    labels: np.ndarray
    filled: int = 0
    restart_gap: int = 0


class LabelStreamPolicy:
    """The label-gap fill/restart policy of the decoder (see the module doc)."""

    SAME_START_S = 1e-6           # two stream starts closer than this are one stream

    def __init__(self, max_gap_frames: int):
        self.max_gap_frames = int(max_gap_frames)
        self.start_s = None           # stream of the open segment; None: no segment
        self.next_frame = 0           # next frame index the segment expects
        self.last_label = 0

    @property
    def open(self) -> bool:
        """Whether a decoder segment is open."""
        return self.start_s is not None

    def same_stream(self, start_s: float, other_s: float) -> bool:
        """Return True if two stream start stamps name one stream."""
        return other_s is not None and abs(start_s - other_s) < self.SAME_START_S

    def take(self, first: int, start_s: float, labels) -> LabelStep:
        """Plan one message: labels of frames first.. of the stream start_s (none = end)."""
        labels = np.asarray(labels, dtype=int)
        finish = self.open and not self.same_stream(start_s, self.start_s)
        if not len(labels):
            return self._close(LabelStep(self.open, None, labels))
        begin = None
        if finish or not self.open:
            begin = self._open(start_s, first)
        gap, step = first - self.next_frame, LabelStep(finish, begin, labels)
        if gap < 0:
            step.labels = labels[-gap:]                       # repeated frames
        elif gap > self.max_gap_frames:
            step.finish, step.begin, step.restart_gap = True, self._open(start_s, first), gap
        elif gap > 0:
            step.labels, step.filled = np.concatenate([np.full(gap, self.last_label),
                                                       labels]), gap
        if len(step.labels):
            self.next_frame += len(step.labels)
            self.last_label = int(step.labels[-1])
        return step

    def close(self) -> bool:
        """End the open segment (idle, error); return True if one was open."""
        was = self.open
        self.start_s = None
        return was

    def _close(self, step: LabelStep) -> LabelStep:
        self.start_s = None
        return step

    def _open(self, start_s: float, frame: int) -> int:
        self.start_s, self.next_frame, self.last_label = float(start_s), int(frame), 0
        return int(frame)


class EnvelopeFeed:
    """Envelope samples of one stream, realigned by index: gaps zero-filled, repeats dropped.

    ``take()`` returns the samples since the last call, contiguous from ``origin`` (the
    envelope index where the current decoder segment starts). Zero fills are at most
    :data:`MAX_FILL` samples: a longer jump starts the feed again at the new index, so that
    no index a message carries sizes an allocation.
    """

    def __init__(self, start_s: float = None, origin: int = 0):
        self.start_s = start_s
        self.next = int(origin)          # index of the next sample to hand out
        self._pending = []

    def add(self, chunk) -> int:
        """Add a chunk (``.first``, ``.samples``) of the stream; return the zero-filled count."""
        samples, gap = np.asarray(chunk.samples, dtype=float), 0
        if chunk.first - self.next > MAX_FILL:
            self._pending, self.next = [], int(chunk.first)      # a jump: resync
        if chunk.first > self.next:
            gap = chunk.first - self.next
            self._pending.append(np.zeros(gap))
        elif chunk.first < self.next:
            samples = samples[self.next - chunk.first:]
        self._pending.append(samples)
        self.next += gap + len(samples)
        return gap

    def take(self) -> np.ndarray:
        """Return and forget the samples added since the last call."""
        out = np.concatenate(self._pending) if self._pending else np.zeros(0)
        self._pending = []
        return out

    def restart(self, origin: int) -> None:
        """Start a new segment at envelope index ``origin`` (keep what is at or after it)."""
        data = self.take()
        first = self.next - len(data)
        if origin >= self.next:
            self.next = int(origin)
        elif origin >= first:
            self._pending = [data[origin - first:]]
        elif first - origin <= MAX_FILL:
            self._pending = [np.zeros(first - origin), data]
        else:                                       # nothing near origin: start afresh there
            self.next = int(origin)


class UtteranceAudio:
    """A stream's speech held whole for the utterance timing, up to ``max_s`` of it.

    The pipeline node plans an utterance when its stream ends, or when this much audio has
    come (the stream is then ended early, so that a talker who never pauses still gets
    motion). The count is kept as chunks come, not summed again over every chunk held.
    """

    def __init__(self, max_s: float, rate: int = WORKING_SR):
        self.max_s, self.rate = float(max_s), int(rate)
        self._chunks, self._n = [], 0

    def append(self, samples: np.ndarray) -> bool:
        """Hold a chunk; return True once ``max_s`` of audio is held (plan now)."""
        self._chunks.append(samples)
        self._n += len(samples)
        return self._n >= self.max_s * self.rate

    def take(self) -> np.ndarray:
        """Return the audio held (float32, possibly empty) and forget it."""
        audio = np.concatenate(self._chunks) if self._chunks else np.zeros(0, np.float32)
        self.clear()
        return audio

    def clear(self) -> None:
        """Forget the audio held."""
        self._chunks, self._n = [], 0


def envelope_index(frame: int, rate: float = ENVELOPE_RATE) -> int:
    """Return the envelope sample index at the start of prosody frame ``frame``."""
    return int(round(frames_to_seconds(frame) * rate))


def warm_up(synth, label_lag: int, decode_lag: int = None, retarget=None) -> None:
    """Run the core once on 2 s of speech-like sound (loads the compiled numba code).

    Without it the first chunk of the first stream is slowed by loading, and the first
    gestures miss their lag. The sound is
    :func:`~gesture_synth.audio.warm_up_sound.warm_up_sound`. (The live timing is imported
    here, not at the top: the policies alone load no audio core, so that the nodes that
    only check messages start in a fraction of the time.)
    """
    from gesture_synth.synthesis.live import LiveDecoder, LiveProsody, warm_up as warm_chain
    x = warm_up_sound()
    prosody = LiveProsody(synth.model, label_lag)
    labels, envelope = prosody.push(x)
    labels += prosody.flush()
    if decode_lag is None:
        return
    warm_chain(synth.model, synth.realiser)        # the forced commit's and retiming's code
    decoder = LiveDecoder(synth.model, synth.realiser, decode_lag, keep_s=synth.lag_s,
                          rest_in_pauses=synth.rest_in_pauses)
    traj = decoder.push(labels, envelope)
    tail = decoder.flush(end_s=frames_to_seconds(len(labels)))
    if retarget is not None:
        for part in (traj, tail):
            if len(part):
                retarget.apply(part)


#: The rate :func:`warm_up_resampling` resamples from when the expected one needs no
#: resampling (any other rate loads the same code) [Hz].
WARM_UP_RATE = 48000


def warm_up_resampling(native_rate: int = WARM_UP_RATE) -> None:
    """Resample 0.1 s of sound from ``native_rate`` once (loads what a stream's first chunk needs).

    The first chunk of audio at another rate than the working one builds a
    :class:`gesture_synth.audio.io.StreamResampler`, which imports ``scipy.signal``: 1.2-1.5 s
    on an idle 2-core machine, several seconds under load or beside nodes compiling their
    kernels. An audio subscriber that did that on its first chunk held the chunks arriving
    meanwhile in its queue, and a queue that overflowed lost the first seconds of the
    speech (test_ros_ready's flake: gaps of 1.7-2.6 s after the first chunk). A rate equal
    to the working rate needs no filter: :data:`WARM_UP_RATE` is resampled then, since the
    rate may change with the first ``audio_info``.
    """
    from gesture_synth.audio.io import StreamResampler
    rate = int(native_rate) if int(native_rate) != WORKING_SR else WARM_UP_RATE
    resampler = StreamResampler(rate, WORKING_SR)
    resampler.push(np.zeros(rate // 10))
    resampler.flush()


def info_subscription(offers) -> tuple:
    """Return (reliable, transient_local) of the audio_info subscription that every offer matches.

    ``offers``: (reliable, transient_local) of each publisher on the topic. A subscription
    that asks for more than a publisher offers never receives from it and makes both ends
    warn "incompatible QoS" (an audio_capture-style publisher offers volatile durability;
    ours offer transient-local, so that a late subscriber gets the last format at once).
    So ask transient-local only if every publisher offers it, reliable likewise; None if
    there is no publisher.
    """
    offers = list(offers)
    if not offers:
        return None
    return all(r for r, _ in offers), all(t for _, t in offers)
