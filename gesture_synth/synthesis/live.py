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


"""The live timing of DESIGN.md: gestures while the speech is still arriving.

Audio chunks of any size go through the streaming prosody extractor (running
normalisation), a fixed-lag Viterbi over the prosody clusterer (one label per frame, paired
with its frame's level bin if the model has a level stream), the incremental HSMM decoder
(eq. 17 over a sliding window) and causal unit selection. The motion is streamed within
the lag from the decoder's best current knowledge (committed phrases, then the best path's
uncommitted ones), while the phrase decisions themselves keep a lag of at least D_max
frames, so that a short lag does not cut long phrases into pieces (see
:class:`LiveDecoder`). Nothing already returned is ever revised. Every stage keeps a
bounded window, so memory and per-frame cost do not grow with the length of the stream.

The lag budget ``lag_s`` bounds the delay from a speech sample to the joint samples at its
time being returned: the analysis window and the delta lookahead, the prosody labeller's
lag, and the motion's lag behind the labels. A player that also plays the speech delays it
by ``lag_s``. The committed phrases (``segments``) come later, at most D_max frames
after their speech.

A new stream may go on with what the last one learned of the voice (:class:`VoiceMemory`:
the running normalisation and the level stream's reference), as the utterance timing plans
an utterance after the speech before it (:mod:`gesture_synth.synthesis.speech_context`);
the nodes carry it from one stream to the next with ``remember_voice:=true``.
"""

from collections import deque
from dataclasses import dataclass
import math

import numpy as np

from gesture_synth.model.clustering_online import OnlineLabeller
from gesture_synth.model.hsmm_incremental import IncrementalDecoder
from gesture_synth.audio.prosody import NormStats
from gesture_synth.audio.streaming import RunningNorm, StreamingProsody
from gesture_synth.audio.rhythm import ENVELOPE_RATE, rhythm_vector, rhythm_vectors
from gesture_synth.audio.speech_activity import SPEECH_RANGE_DB
from gesture_synth.audio.speech_level import FrameLevels, span_levels
from gesture_synth.audio.warm_up_sound import warm_up_sound
from gesture_synth.errors import DecodingError
from gesture_synth.timing import FRAME_LENGTH_S, HOP_LENGTH, HOP_S, WORKING_SR
from gesture_synth.motion.trajectory import join_trajectories, Trajectory
from gesture_synth.synthesis.beat_alignment import hold_s, MAX_SHIFT_S, StrokeAligner
from gesture_synth.synthesis.unit_selection import PhraseRequest

#: Share of the lag budget given to the prosody labeller (the rest goes to the decoder).
LABELLER_SHARE = 0.25
#: How many labels and phrases the live objects remember for inspection (bounded memory).
HISTORY = 100_000
#: Frames of look-ahead of the regression delta of eq. 4.
DELTA_FRAMES = 2


def split_lag(lag_s: float) -> tuple:
    """Split a lag budget [s] into (labeller, motion) lags in 25 ms frames.

    The second one is :class:`LiveDecoder`'s ``decode_lag``: how far the motion trails the
    prosody labels (the phrase decisions have a longer lag of their own).
    """
    total = int(np.floor((lag_s - FRAME_LENGTH_S) / HOP_S)) - DELTA_FRAMES
    total = max(total, 1)
    labeller = max(1, int(round(LABELLER_SHARE * total)))
    return labeller, max(0, total - labeller)


def split_lag_aligned(lag_s: float, fps: float, lead_s: float = 0.0) -> tuple:
    """Split a lag budget [s] into (labeller, motion, stroke-alignment hold) and a radius.

    The live stroke retiming (:class:`~gesture_synth.synthesis.beat_alignment.StrokeAligner`)
    holds samples back until the anchors that can bend them are final; that hold is taken
    out of :func:`split_lag`'s motion lag, so a returned sample still trails its speech by
    at most ``lag_s``. The search radius is the largest up to ``MAX_SHIFT_S`` whose hold
    takes at most half of the motion lag (in 5 ms steps): the HSMM decoder keeps at least
    half its lookahead (with the whole of it, at lag 1 s, the decoder was left no lag and r
    fell from 0.51 to 0.47 in bench_streaming). Under one trajectory sample the retiming is
    off (radius 0). ``lead_s`` is the largest lead of a stroke's target before its peak (the
    speaker's, :attr:`SpeakerOffsets.max_lead_s`): the aligner holds that much longer.

    Returns
    -------
    (labeller, motion, hold, max_shift_s) : tuple
        Lags in 25 ms frames (motion + hold = split_lag's motion lag) and the radius [s].
    """
    labeller, motion = split_lag(lag_s)
    for shift in np.arange(MAX_SHIFT_S, 1.0 / fps - 1e-9, -0.005):
        h_m, h_p = hold_s(float(shift), fps)
        hold = int(np.ceil((max(h_m, h_p - (DELTA_FRAMES + labeller) * HOP_S) + lead_s)
                           / HOP_S - 1e-9))
        if hold <= motion // 2:
            return labeller, motion - hold, hold, float(shift)
    return labeller, motion, 0, 0.0


def live_lags(synth, lag_s: float) -> tuple:
    """Return the live timing's (labeller, motion, hold, retiming radius) at ``lag_s``.

    :func:`split_lag_aligned` where the synthesizer retimes strokes, else :func:`split_lag`
    with no hold and radius 0 (the live timing then does not retime).
    """
    if synth.align_beats:
        return split_lag_aligned(lag_s, synth.fps, synth.stroke_offsets.max_lead_s)
    return (*split_lag(lag_s), 0, 0.0)


def model_prior(model) -> NormStats:
    """Return the training speech's raw prosody statistics (live normalisation warm-up)."""
    if model.prior and 'mean' in model.prior:
        return NormStats(mean=np.asarray(model.prior['mean'], dtype=float),
                         std=np.asarray(model.prior['std'], dtype=float))
    return None


class RhythmBuffer:
    """The most recent stretch of the rhythm envelope, indexed by absolute time."""

    def __init__(self, rate: float, keep_s: float):
        self.rate = float(rate)
        self.keep = int(np.ceil(keep_s * rate))
        self.data = np.zeros(0)
        self.start = 0                    # absolute index of data[0]

    def append(self, samples: np.ndarray) -> None:
        """Add new envelope samples, dropping what is older than the window."""
        self.data = np.concatenate([self.data, samples])
        drop = len(self.data) - self.keep
        if drop > 0:
            self.data = self.data[drop:]
            self.start += drop

    def vectors(self, starts_s, ends_s) -> np.ndarray:
        """Eq. 8 rhythm vectors of spans given in absolute seconds."""
        offset = self.start / self.rate
        return rhythm_vectors(self.data, self.rate, np.asarray(starts_s) - offset,
                              np.asarray(ends_s) - offset)

    def vector(self, start_s: float, end_s: float) -> np.ndarray:
        """Eq. 8 rhythm vector of one span in absolute seconds (:meth:`vectors`' row)."""
        offset = self.start / self.rate
        return rhythm_vector(self.data, self.rate, start_s - offset, end_s - offset)

    def levels(self, starts_s, ends_s) -> np.ndarray:
        """Levels of spans in absolute seconds [dB] against the speech kept so far."""
        offset = self.start / self.rate      # the reference: that of the data (the default)
        return span_levels(self.data, self.rate, np.asarray(starts_s) - offset,
                           np.asarray(ends_s) - offset)


def hop_pieces(pushed: int, n: int) -> list:
    """Return the (start, end) of a chunk's pieces cut at the stream's hop grid.

    ``pushed`` samples came before the chunk of ``n``; each piece ends on a multiple of
    HOP_LENGTH from the stream start (the last one at the chunk's end). An empty chunk
    is one empty piece.
    """
    cuts = list(range(HOP_LENGTH - pushed % HOP_LENGTH, n, HOP_LENGTH))
    edges = [0] + cuts + [n]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a] or [(0, 0)]


class LiveProsody:
    """First half of the live chain: speech chunks in, prosody labels and rhythm out.

    This is what the prosody node runs: streaming features (eq. 1–4, running
    normalisation) and the fixed-lag Viterbi labeller over Λ^p (eq. 5). ``norm`` is a
    running normalisation to go on with (the last stream's :attr:`norm`), else one started
    from the training speech's statistics.
    """

    def __init__(self, model, label_lag: int, *, norm: RunningNorm = None):
        self.stream = StreamingProsody(prior=model_prior(model), norm=norm)
        self.labeller = OnlineLabeller(model.prosody_hmm, label_lag)
        self.n_samples = 0
        self.last_intensity = np.zeros(0)   # eq. 1 of the frames the last push completed

    def push(self, samples: np.ndarray) -> tuple:
        """Feed speech at the working rate; return (new labels, new rhythm envelope samples).

        Labels come in frame order without gaps, the first one being frame
        ``labels_emitted`` before the call.
        """
        x = np.asarray(samples, dtype=np.float64).reshape(-1)
        self.n_samples += len(x)
        frames = self.stream.push(x)
        self.last_intensity = np.asarray(frames.intensity, dtype=float)
        envelope = self.stream.take_envelope()
        labels = [lab for row in self.stream.features(frames)
                  for _, lab in self.labeller.push(row)]
        return labels, envelope

    def push_by_hop(self, samples: np.ndarray) -> list:
        """Feed speech one hop of the stream at a time (:func:`hop_pieces`).

        Returns one (labels, envelope, intensity) per piece: what a 25 ms feed gives, so
        that the decoder can take each hop's labels with that hop's envelope whatever the
        chunking (:meth:`LiveSynthesizer.push`, the prosody node's messages).
        """
        x = np.asarray(samples)
        out = []
        for a, b in hop_pieces(self.n_samples, len(x)):
            labels, envelope = self.push(x[a:b])
            out.append((labels, envelope, self.last_intensity))
        return out

    @property
    def norm(self) -> RunningNorm:
        """The running normalisation: what this stream learned of the voice's prosody."""
        return self.stream.norm

    def flush(self) -> list:
        """End the stream: return the labels that were still held back."""
        labels = [lab for row in self.stream.flush_features()
                  for _, lab in self.labeller.push(row)]
        return labels + [lab for _, lab in self.labeller.flush()]


def median_durations(D: np.ndarray) -> np.ndarray:
    """median[d | d >= n] of every class, for n = 1..d_max [frames] (eq. 11's pmf D).

    The length the live timing aims an open phrase at once it is ``n`` frames long. Its
    unit is played to that end and re-warped when the real end comes, so what a wrong aim
    costs is the change of the unit's rate, by the ratio of the two lengths; the median
    minimises the expected |log| of that ratio (the median of log d is the log of the
    median of d), where the mean E[d | d >= n], aimed at before, sits in the pmf's long
    tail. ZEGGS, 3 folds x training seeds 0-4, live at lag 1 s: interior r 0.345 / 0.301 /
    0.395 -> 0.349 / 0.319 / 0.405 (README, "Decisions worth knowing").

    Parameters
    ----------
    D : np.ndarray [shape=(M, d_max)]
        Duration pmfs, ``D[j, n-1]`` = P(n frames).

    Returns
    -------
    np.ndarray [shape=(M, d_max)]
        Entry ``[j, n-1]``: the smallest length m >= n with P(d <= m | d >= n) >= 1/2, of
        a class-j phrase already ``n`` frames long (``n`` itself where the pmf has no mass
        left).
    """
    M, d_max = D.shape
    survival = np.cumsum(D[:, ::-1], axis=1)[:, ::-1]          # P(d >= n), n = 1..d_max
    beyond = np.concatenate([survival[:, 1:], np.zeros((M, 1))], axis=1)   # P(d > m)
    out = np.arange(1, d_max + 1, dtype=float)[None, :].repeat(M, axis=0)
    for j in range(M):
        has = survival[j] > 1e-300
        # first m >= n with P(d > m) <= P(d >= n) / 2 (beyond is non-increasing)
        m = np.searchsorted(-beyond[j], -0.5 * survival[j][has], side='left')
        out[j, has] = m + 1.0
    return out


class LevelPairing:
    """Pairs each frame's prosody label with its level bin: what the live HSMM observes.

    A model without a level stream observes the labels as they come. With one, each
    frame's level comes from :class:`~gesture_synth.audio.speech_level.FrameLevels` fed the
    envelope as it arrives (causal, chunk-invariant), and a label waits until its frame's
    level is known (the envelope runs ahead of the labels, so only at the end of the
    stream); :meth:`flush` gives the last, partial frame its level and any frame beyond the
    envelope the floor, as :func:`~gesture_synth.audio.speech_level.frame_levels` does.
    ``meter`` is a level meter to go on with (the last stream's: its reference is the voice
    heard so far), else a new one.
    """

    def __init__(self, model, meter: FrameLevels = None):
        self.model = model
        if model.level is None:
            self.meter = None
        else:
            self.meter = (meter.next_stream() if meter is not None
                          else FrameLevels(ENVELOPE_RATE))
        self._labels, self._levels = deque(), deque()

    def push(self, labels, envelope=()) -> list:
        """Take new labels and envelope samples; return the observations now complete."""
        if self.meter is None:
            return [int(v) for v in labels]
        self._labels.extend(int(v) for v in labels)
        self._levels.extend(self.meter.push(np.asarray(envelope, dtype=float)))
        return self._pairs()

    def flush(self) -> list:
        """End the stream: the observations of every label still waiting."""
        if self.meter is None:
            return []
        self._levels.extend(self.meter.finish())
        self._levels.extend([-SPEECH_RANGE_DB] * max(0, len(self._labels) - len(self._levels)))
        return self._pairs()

    def _pairs(self) -> list:
        n = min(len(self._labels), len(self._levels))
        if n == 1:                   # a stream's usual frame: its joint label as scalars
            return [self.model.level.joint_label(self._labels.popleft(),
                                                 float(self._levels.popleft()))]
        labels = [self._labels.popleft() for _ in range(n)]
        levels = [self._levels.popleft() for _ in range(n)]
        return [int(v) for v in self.model.observations(np.array(labels, dtype=np.int64),
                                                        np.array(levels, dtype=float))]


class LiveDecoder:
    """Second half of the live chain: prosody labels in, trajectory samples out.

    This is what the decoder node runs: the incremental HSMM decoder (eq. 17 over a
    sliding window), causal unit selection (eq. 18–21) and smoothing. ``push`` takes the
    labels of consecutive frames and the rhythm envelope that goes with them.

    The motion and the phrase decisions have separate lags. The HSMM decoder commits with a
    lag of at least D_max frames, so a long phrase is never cut to meet a short lag (every
    survivor path inside one open phrase). The motion is streamed from the best current
    knowledge up to ``decode_lag`` frames behind the newest label: committed phrases are
    played as the motion reaches them; beyond them the best path's uncommitted
    phrases are played, the open one aimed at its median length median[d | d >= elapsed]
    (from D). Each phrase is cut into units of its class as the utterance timing cuts it
    (:meth:`Synthesizer.unit_spans`), and a unit is chosen (causally) when its span first
    covers the playback cursor. When the decoder later gives the phrase another end, the
    span under the cursor gets another end too and the unit's rest is re-warped from where
    it is (:meth:`TrajectoryBuilder.rewarp`); when the span under the cursor turns out to
    be another one, its unit starts from the cursor, time-aligned with the span, and the
    boundary blend joins it. Samples already returned are never revised;
    ``segments`` holds the committed (final) phrases.

    Parameters
    ----------
    model : GestureModel
        Its decoding HSMM (eq. 17, with the level stream if it has one).
    realiser : Realiser
        The post-decoding steps both timings share (units, weights, builder, rest stage):
        the synthesizer's :attr:`~gesture_synth.synthesis.synthesizer.Synthesizer.realiser`.
    decode_lag : int
        Lag of the motion behind the newest label [25 ms frames]: every sample before
        frame ``n_pushed - decode_lag`` has been returned by the time that label is pushed.
    keep_s : float
        Extra rhythm-envelope history to keep [s] (at least the lag budget).
    rest_in_pauses : bool
        Hold the arms still in the speech's pauses (the realiser's rest stage).
    align_shift_s : float
        Search radius of the live stroke retiming [s]; 0 (the default) leaves the strokes
        where the units put them. Its hold (:func:`split_lag_aligned`) comes on top of
        ``decode_lag``, and :meth:`push` then needs the intensity of the frames.
    decisions : optional
        Where the phrases come from: anything with the
        :class:`~gesture_synth.model.hsmm_incremental.IncrementalDecoder` interface used
        here (``push``, ``n_pushed``, ``tentative_since``, ``flush``). The default is that
        decoder on the model's decoding HSMM; the evaluation's live ablations give scripted
        phrases, so that they pass through these same post-decoding rules.
    levels : FrameLevels, optional
        The level meter of the stream before, to go on with (:class:`LevelPairing`).
    """

    def __init__(self, model, realiser, decode_lag: int, *, keep_s: float,
                 rest_in_pauses: bool, align_shift_s: float = 0.0, decisions=None,
                 levels: FrameLevels = None):
        self.model, self.realiser = model, realiser
        self.motion_lag = int(decode_lag)
        hsmm = model.decoding_hsmm
        commit_lag = max(self.motion_lag, hsmm.d_max)      # the HSMM decoder's lag bound
        self.decoder = decisions if decisions is not None else IncrementalDecoder(
            hsmm, commit_lag)
        self.levels = LevelPairing(model, levels)
        self.selector = realiser.selector()
        self.builder = realiser.new_builder()
        keep = max(keep_s, commit_lag * HOP_S) + hsmm.d_max * HOP_S + 2.0
        self.rhythm = RhythmBuffer(ENVELOPE_RATE, keep)
        self.rest = realiser.rest_stage(ENVELOPE_RATE) if rest_in_pauses else None
        self.aligner = (StrokeAligner(realiser.fps, max_shift_s=align_shift_s,
                                      offsets=realiser.stroke_offsets)
                        if align_shift_s > 0 else None)
        self._last = None                          # last returned sample (slew limit)
        self.segments = deque(maxlen=HISTORY)      # recent committed gesture phrases
        self._aim = median_durations(hsmm.D)
        self._reset_play()

    def _reset_play(self) -> None:
        self._piece = None       # (state, start_frame, unit j) of the unit being played
        self._piece_end = None   # its end the warp aims at [s]
        self._units = {}         # (state, start_frame, j) -> unit, of phrases not yet done
        self._final = deque()    # committed phrases not yet played to their end

    @property
    def channel_names(self) -> list:
        """Angle channels of the returned samples."""
        return self.model.channel_names

    def push(self, labels, envelope=(), intensity=()) -> Trajectory:
        """Take the next frames' prosody labels (rhythm, intensity); return the new samples.

        ``intensity`` is eq. 1 of the newly completed analysis frames (any chunking), which
        the stroke retiming needs; it runs ahead of the labels by the labeller's lag.
        """
        if self.aligner is not None:
            self.aligner.push_intensity(intensity)
        self.rhythm.append(np.asarray(envelope, dtype=float))
        if self.rest is not None:
            self.rest.push_envelope(np.asarray(envelope, dtype=float))
        return self._follow_speech(join_trajectories(
            self._decode(self.levels.push(labels, envelope)), self.channel_names))

    def _decode(self, observations) -> list:
        """Push observations (labels, or joint labels) into the HSMM decoder; play on."""
        parts = []
        for lab in observations:
            self.realise(self.decoder.push(int(lab)))
            parts += self._stream()
        return parts

    def flush(self, end_s: float = None) -> Trajectory:
        """End the stream: commit the rest; the last phrase reaches ``end_s`` if given."""
        head = self._decode(self.levels.flush())
        parts = head + self.realise(self.decoder.flush(), end_s=end_s)
        self._reset_play()
        return self._follow_speech(join_trajectories(parts, self.channel_names), final=True)

    def _follow_speech(self, traj: Trajectory, final: bool = False) -> Trajectory:
        """Strokes onto the peaks, rest in the pauses (as the utterance timing), then bound.

        Bounded (slew limit from the last sample returned, the pool's joint ranges) with the
        rest stage off too, as :meth:`Synthesizer.follow_speech` bounds the utterance.

        The stroke retiming holds samples back until they are final (see
        :class:`~gesture_synth.synthesis.beat_alignment.StrokeAligner`).
        """
        if self.aligner is not None:
            traj = self.aligner.push(traj)
            if final:
                traj = join_trajectories([traj, self.aligner.flush()], self.channel_names)
        if len(traj) == 0:
            return traj
        if self.rest is not None:
            traj = self.rest.apply(traj)
        pos = self.realiser.bound(traj.positions, self._last)
        self._last = pos[-1].copy()
        return Trajectory(traj.joint_names, traj.times, pos, traj.labels)

    def realise(self, phrases: list, *, end_s: float = None) -> list:
        """Queue newly committed phrases; at the end (``end_s`` given) play them all.

        Committed phrases are played when the motion reaches them (not all at once when a
        burst of them commits), so the per-frame cost stays flat.
        """
        self.segments.extend(tuple(int(v) for v in p) for p in phrases)
        for k, (state, start, n) in enumerate(phrases):
            stop = (int(start) + int(n)) * HOP_S
            if end_s is not None and k == len(phrases) - 1:
                stop = max(stop, end_s)
            self._final.append((int(state), int(start), int(n), stop))
        return self._drain(np.inf) if end_s is not None else []

    def _drain(self, until: float) -> list:
        """Play the queued committed phrases to their final ends, up to ``until`` [s]."""
        parts = []
        while self._final and self._reaches(until):
            state, start, n, stop = self._final[0]
            parts += self._advance(state, start, stop, stop, until, committed=True)
            if self._reaches(stop):               # ``until`` came first: not done yet
                break
            self._final.popleft()
            self._units = {k: u for k, u in self._units.items() if k[1] >= start + n}
        return parts

    def _stream(self) -> list:
        """Play up to the motion's lag behind the labels: committed, then best-path phrases."""
        t = self.decoder.n_pushed
        until = (t - self.motion_lag) * HOP_S
        parts = self._drain(until)
        if self._final or not self._reaches(until):
            return parts
        cursor = self.builder.next_index / self.realiser.fps
        path = self.decoder.tentative_since(int(cursor / HOP_S) - 1)
        for k, (state, start, n) in enumerate(path):
            if k == len(path) - 1:                 # the open phrase: its median end
                stop = (start + self._aim[state, n - 1]) * HOP_S
            else:
                stop = (start + n) * HOP_S
            if not self._reaches(stop):
                continue
            parts += self._advance(int(state), int(start), stop, t * HOP_S, until)
            if not self._reaches(until):
                break
        return parts

    def _reaches(self, until_s: float) -> bool:
        """Whether the builder still has samples to emit before ``until_s`` [s]."""
        return until_s == math.inf or math.ceil(until_s * self.realiser.fps - 1e-9) > \
            self.builder.next_index

    def _advance(self, state: int, start: int, stop_s: float, known_s: float, until: float,
                 *, committed: bool = False) -> list:
        """Play phrase (state, start) towards ``stop_s``, unit by unit, up to ``until`` [s].

        The phrase is cut into units as the utterance timing cuts it
        (:meth:`Synthesizer.unit_spans` of its current end), so a phrase whose expected end
        grows gains units instead of slowing its one unit down. The rhythm of a unit's
        request is the speech's up to ``known_s``. A committed phrase's units that lie
        wholly behind the cursor are still chosen (nothing of them is played), so that
        causal selection sees every unit the utterance timing sees.
        """
        parts = []
        for j, (_, a, b) in enumerate(self.realiser.unit_spans(state, start * HOP_S, stop_s)):
            key = (state, start, j)
            if not self._reaches(b):
                if committed and key != self._piece and key not in self._units:
                    self._units[key] = self._select(state, a, b, b)
                continue
            self._play(key, a, b, min(b, known_s))
            parts.append(self.builder.extend(min(b, until)))
            if not self._reaches(until):
                break
        return parts

    def _select(self, state: int, a: float, stop_s: float, rhythm_stop_s: float) -> int:
        """Choose the unit of a span from ``a`` [s] (eq. 18–21) from the rhythm known so far.

        The speech's level is measured only when the selection weighs it (λ > 0): with
        λ = 0 (eq. 21 as printed) it cannot change the choice, and it was a third of the
        cost of a selection frame, the live chain's slowest (bench_streaming p99).
        """
        vec = self.rhythm.vector(a, max(rhythm_stop_s, a))
        level = np.nan
        if self.selector.level_share > 0:
            level = self.rhythm.levels(np.array([a]), np.array([max(rhythm_stop_s, a)]))[0]
        return self.selector.select(PhraseRequest(state, a, stop_s - a, vec, float(level)))

    def _play(self, key: tuple, a: float, stop_s: float, rhythm_stop_s: float) -> None:
        """Make unit ``key`` = (state, start, j) the piece being played, over [a, stop_s)."""
        if key == self._piece:
            if stop_s != self._piece_end:
                self.builder.rewarp(stop_s)
                self._piece_end = stop_s
            return
        unit = self._units.get(key)
        if unit is None:
            unit = self._units[key] = self._select(key[0], a, stop_s, rhythm_stop_s)
        pool = self.realiser.pool
        self.builder.begin(self.realiser.scaled(pool.phrase(unit)), a, stop_s - a, key[0])
        self._piece, self._piece_end = key, stop_s


#: Whether this process has run :func:`warm_up` (its kernels stay loaded once it has).
_WARM = False


def warm_up(model, realiser) -> None:
    """Run the warm-up sound through a throwaway live chain, once per process.

    Every numba kernel of the chain is loaded from its cache (or compiled) at its first call,
    which in a stream fell on its first frames, its first forced commit and its first
    retimed stroke: 7–34 ms each, above a 25 ms frame (bench_streaming, a first stream at
    lag 1 s). Here they fall before the speech does. The HSMM commits with lag 0, so that
    its forced commit runs too; nothing of the throwaway chain is kept.
    """
    global _WARM
    if _WARM:
        return
    _WARM = True
    y = warm_up_sound()
    prosody = LiveProsody(model, 1)
    decoder = LiveDecoder(model, realiser, 1, keep_s=1.0, rest_in_pauses=True,
                          align_shift_s=0.05,
                          decisions=IncrementalDecoder(model.decoding_hsmm, 0))
    try:
        for i in range(0, len(y), HOP_LENGTH):
            labels, envelope = prosody.push(y[i:i + HOP_LENGTH])
            decoder.push(labels, envelope, prosody.last_intensity)
        decoder.push(prosody.flush())
        decoder.flush(end_s=len(y) / WORKING_SR)
    except DecodingError:          # a model this voice cannot drive: warmed as far as it got
        pass


@dataclass
class VoiceMemory:
    """What the live timing remembers of a voice from one stream to the next (not in the paper).

    ``norm``: the running normalisation of the prosody (eq. 4's statistics, forgetting with
    :data:`~gesture_synth.audio.streaming.HALFLIFE_S`); ``levels``: the level stream's
    reference (the percentile of all the speech heard). Both None: a fresh start from the
    training speech's statistics. The utterance timing's counterpart is its speech context
    (:mod:`gesture_synth.synthesis.speech_context`): streams fresh each time, the same
    ZEGGS utterances (3 folds x 5 seeds, lag 1 s) gave r(level, log KE) across utterances of
    −0.08; with the voice carried, +0.12 (the speaker's +0.69;
    ``benchmarks/bench_utterance_context.py``).
    """

    norm: RunningNorm = None
    levels: FrameLevels = None


class LiveSynthesizer:
    """Streaming synthesis with a bounded lag: ``push`` audio, get new trajectory samples.

    Parameters
    ----------
    model : GestureModel
        Its decoding HSMM (eq. 17, with the level stream if it has one).
    realiser : Realiser
        The post-decoding steps both timings share (units, weights, builder, rest stage):
        the synthesizer's :attr:`~gesture_synth.synthesis.synthesizer.Synthesizer.realiser`.
        Model, weights and bounds to use.
    lag_s : float
        Lag budget [s] (see the module docstring).
    decisions : optional
        The phrase decisions, passed to :class:`LiveDecoder` (default: the HSMM's).
    voice : VoiceMemory, optional
        What the stream before learned of the voice (its :attr:`voice`), to go on with;
        None starts from the training speech's statistics.
    """

    def __init__(self, synth, lag_s: float = None, *, decisions=None,
                 voice: 'VoiceMemory' = None):
        warm_up(synth.model, synth.realiser)
        self.synth = synth
        self.lag_s = synth.lag_s if lag_s is None else float(lag_s)
        self.label_lag, self.decode_lag, self.align_hold, self.align_shift_s = \
            live_lags(synth, self.lag_s)
        voice = voice or VoiceMemory()
        self.prosody = LiveProsody(synth.model, self.label_lag, norm=voice.norm)
        self.decoder = LiveDecoder(synth.model, synth.realiser, self.decode_lag,
                                   keep_s=self.lag_s, rest_in_pauses=synth.rest_in_pauses,
                                   align_shift_s=self.align_shift_s, decisions=decisions,
                                   levels=voice.levels)
        self.labels = deque(maxlen=HISTORY)        # recent prosody labels (for inspection)

    @property
    def channel_names(self) -> list:
        """Angle channels of the returned samples."""
        return self.synth.model.channel_names

    @property
    def segments(self) -> list:
        """Gesture phrases committed so far."""
        return self.decoder.segments

    @property
    def voice(self) -> 'VoiceMemory':
        """What this stream has learned of the voice, for the next stream to go on with."""
        return VoiceMemory(self.prosody.norm, self.decoder.levels.meter)

    def push(self, samples: np.ndarray) -> Trajectory:
        """Feed speech at the working rate [shape=(n,)]; return the newly committed samples.

        The chunk goes on one hop of the stream at a time (:func:`hop_pieces`), so that
        what comes out does not depend on how the speech was chunked: the decoder takes
        each hop's labels with that hop's envelope, as a 25 ms feed gives them. Pushed
        whole, a long chunk let the rest stage and unit selection see envelope beyond the
        labels' hop (examples/hello.wav: joint angles 0.18 rad apart between chunks of
        25 ms and 1 s).
        """
        parts = []
        for labels, envelope, intensity in self.prosody.push_by_hop(samples):
            self.labels.extend(labels)
            parts.append(self.decoder.push(labels, envelope, intensity))
        return parts[0] if len(parts) == 1 else join_trajectories(parts, self.channel_names)

    def flush(self) -> Trajectory:
        """End the stream: commit and realise everything that is left."""
        labels = self.prosody.flush()
        self.labels.extend(labels)
        head = self.decoder.push(labels)
        tail = self.decoder.flush(end_s=self.prosody.n_samples / WORKING_SR)
        return join_trajectories([head, tail], self.channel_names)


def stream_utterance(synth, audio: np.ndarray, *, chunk_s: float = HOP_S,
                     lag_s: float = None, decisions=None) -> tuple:
    """Synthesize an utterance with the live timing, fed ``chunk_s`` of speech at a time.

    ``audio`` is mono at the working rate. Returns (trajectory, committed gesture phrases):
    what a robot streaming this speech would play, for scoring beside :meth:`Synthesizer.plan`.
    ``decisions`` replaces the HSMM's phrase decisions (see :class:`LiveDecoder`).
    """
    live = LiveSynthesizer(synth, lag_s, decisions=decisions)
    step = max(1, int(round(chunk_s * WORKING_SR)))
    parts = [live.push(audio[i:i + step]) for i in range(0, len(audio), step)]
    parts.append(live.flush())
    return join_trajectories(parts, live.channel_names), list(live.segments)
