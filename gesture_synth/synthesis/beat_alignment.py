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

"""Strokes on the speech's beats: a constrained time warp after unit selection.

Goes beyond the paper, whose unit selection matches a phrase's *speech* rhythm (eq. 20) but
leaves where its strokes fall to chance. Here the kinematic beats of the synthesized motion
(peaks of the joint speed: the strokes) are moved onto the prosodic peaks of the speech
under them (peaks of eq. 1's intensity: the syllable nuclei), by a monotone piecewise-linear
retiming u(t) of the motion (output time t plays the planned motion at time u):

* beats and peaks are local: a sample is a peak if it is the highest within
  :data:`MIN_BEAT_GAP_S` on either side (the first of equal ones) and rises that far above
  the lower of the two minima there (its prominence); the strokes' prominence threshold is
  a quarter of the median joint speed over the trailing :data:`SPEED_WINDOW_S`;
* anchors pair each motion beat with the nearest prosodic peak within :data:`MAX_SHIFT_S`,
  one to one and in order;
* each pair is aimed at the training speaker's offset from the peak of the same rank
  among the planned offsets (:class:`OffsetRanks`): the strokes lead their peaks as the
  speaker's do;
* the warp reaches an anchor (s, m) (the stroke planned at m plays at s) from where it
  would be :func:`reach_s` before s, and returns to real time (u = t) over the reach after
  it; every segment plays at a rate within [1 / :data:`MAX_RATE`, :data:`MAX_RATE`] (an
  anchor that would need more is dropped), so a phrase keeps its shape and its speed
  changes by at most that factor;
* u is clipped to the planned motion's span, so the motion keeps its length: the first
  sample stays, and an anchor within the reach of the end may cut or hold the last poses.

Everything is local, so the live timing runs the same functions on a window of the stream
(:class:`StrokeAligner`, causal, with a hold of :func:`hold_s`) and gets the same samples as
the utterance timing's :func:`align_strokes` wherever its window saw what the whole signal
shows. The utterance rule used to be a global warp (straight between consecutive anchors
and to the motion's ends, the end anchors dropped when too steep): a stroke then stretched
the motion up to the next stroke, however far, which no bounded lag can reproduce.

Only the timing changes: every output pose is a pose of the planned motion, so joint ranges
are kept, and the speed is bounded by MAX_RATE times the planned speed (the synthesizer's
slew limit is applied after the warp).
"""

import bisect
from collections import deque

import numpy as np

from gesture_synth.motion.beats import (_smooth3, frame_times, joint_speed,  # noqa: F401
                                        local_peaks, MAX_SHIFT_S, MIN_BEAT_GAP_S, motion_beats,
                                        PEAK_PROMINENCE, prosodic_peak_frames, prosodic_peaks,
                                        SPEED_WINDOW_S, stroke_indices, STROKE_PROMINENCE)
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.timing import HOP_S

#: Largest speed-up (and, inverted, slow-down) of the motion between two anchors.
MAX_RATE = 1.5
#: How far back a planned offset is ranked among the earlier ones [s]; bounds the memory
#: of a long stream (longer than an utterance a robot says at once).
RANK_WINDOW_S = 60.0


def reach_s(max_shift_s: float = MAX_SHIFT_S, max_rate: float = MAX_RATE) -> float:
    """Return how long before and after an anchor the warp takes up its shift [s].

    The shortest time over which any shift up to ``max_shift_s`` can be taken up at a rate
    within [1 / max_rate, max_rate]: a delay d played in time R needs 1 − d / R ≥
    1 / max_rate, an advance 1 + d / R ≤ max_rate (0.75 s for 0.25 s and 1.5×).
    """
    return max(max_shift_s / (1.0 - 1.0 / max_rate), max_shift_s / (max_rate - 1.0))


def pair_beats(beats_s, peaks_s, *, max_shift_s: float = MAX_SHIFT_S) -> list:
    """Pair strokes with prosodic peaks: (peak, stroke) times in order, one to one.

    Each stroke goes to its nearest peak if that is within ``max_shift_s``; a peak claimed
    by several strokes keeps the closest (the earliest of equally close ones). The pair of
    a peak depends only on the strokes within max_shift_s of it and the peaks within twice
    that.
    """
    beats = np.asarray(beats_s, dtype=float)
    peaks = np.asarray(peaks_s, dtype=float)
    pairs = {}
    if peaks.size:
        for m in beats:
            i = int(np.argmin(np.abs(peaks - m)))
            if abs(peaks[i] - m) <= max_shift_s and (
                    i not in pairs or abs(peaks[i] - m) < abs(peaks[i] - pairs[i])):
                pairs[i] = m
    return [(float(peaks[i]), float(pairs[i])) for i in sorted(pairs)]


def _ramp(t0: float, u0: float, t, reach: float):
    """Return the warp after anchor (t0, u0) at times t >= t0: back to real time over ``reach``."""
    if t0 == u0:
        return t
    return np.where(t >= t0 + reach, t, u0 + (t - t0) * ((t0 + reach) - u0) / reach)


def _approach(last: tuple, s: float, reach: float) -> tuple:
    """Where the warp leaves the previous anchor's ramp to reach an anchor at ``s``."""
    t0, u0 = last
    p = max(t0, s - reach)
    return p, float(_ramp(t0, u0, p, reach))


def accept_anchors(pairs, last: tuple = (0.0, 0.0), *, reach: float,
                   max_rate: float = MAX_RATE) -> list:
    """Keep the pairs whose warp segments stay within the rate bounds, greedily in order.

    ``last`` is the previous kept anchor (the start (0, 0) is one, on real time). A pair's
    fate depends on the kept anchor before it only, so the live timing can decide pairs as
    they become final.
    """
    kept = []
    for s, m in pairs:
        p, q = _approach(last, s, reach)
        if s > p and m > q and 1.0 / max_rate <= (m - q) / (s - p) <= max_rate:
            last = (s, m)
            kept.append(last)
    return kept


def warp_points(anchors, start: tuple = (0.0, 0.0), *, reach: float) -> tuple:
    """Return the corners (out_s, src_s) of the warp through ``anchors`` (for inspection).

    Beyond the last corner the warp is real time (u = t).
    """
    out, src = [start[0]], [start[1]]
    last = start
    for s, m in anchors:
        p, q = _approach(last, s, reach)
        if last[0] != last[1] and last[0] + reach < p:       # back on real time between
            out.append(last[0] + reach)
            src.append(last[0] + reach)
        if p > last[0]:
            out.append(p)
            src.append(q)
        out.append(s)
        src.append(m)
        last = (s, m)
    if last[0] != last[1]:
        out.append(last[0] + reach)
        src.append(last[0] + reach)
    return np.array(out), np.array(src)


def warp_at(t: np.ndarray, anchors, start: tuple = (0.0, 0.0), *,
            reach: float) -> np.ndarray:
    """Evaluate the warp u(t) through ``anchors`` at times ``t`` >= start [s].

    Each t is on the ramp after the last anchor at or before it, or on the straight
    approach to the next one; either way it needs the two anchors around it only, and the
    same formula gives the same number whichever other anchors are known (the live timing
    knows fewer).
    """
    t = np.asarray(t, dtype=float)
    S = np.array([start[0]] + [a[0] for a in anchors], dtype=float)
    M = np.array([start[1]] + [a[1] for a in anchors], dtype=float)
    k = np.clip(np.searchsorted(S, t, side='right') - 1, 0, len(S) - 1)
    # every sample at once, with _ramp's and _approach's arithmetic (bit-identical to them)
    t0, u0 = S[k], M[k]
    u = np.where(t >= t0 + reach, t, u0 + (t - t0) * ((t0 + reach) - u0) / reach)
    u = np.where(t0 == u0, t, u)
    if len(S) > 1:
        lo = S[1:] - reach
        P = np.where(lo > S[:-1], lo, S[:-1])                  # Python's max(t0, s - reach)
        Q = np.where(P >= S[:-1] + reach, P, M[:-1] + (P - S[:-1]) * (
            (S[:-1] + reach) - M[:-1]) / reach)
        Q = np.where(S[:-1] == M[:-1], P, Q)
        on = np.flatnonzero(k + 1 < len(S))
        kk = k[on]
        on, kk = on[t[on] >= P[kk]], kk[t[on] >= P[kk]]
        u[on] = Q[kk] + (t[on] - P[kk]) * (M[kk + 1] - Q[kk]) / (S[kk + 1] - P[kk])
    return u


def sample_at(x: np.ndarray, first: int, u: np.ndarray, fps: float) -> np.ndarray:
    """Linear interpolation of samples ``x`` (x[0] is sample ``first``) at times ``u`` [s]."""
    pos = np.asarray(u, dtype=float) * fps
    j = np.clip(np.floor(pos).astype(int), first, first + len(x) - 2)
    w = (pos - j)[:, None]
    return x[j - first] * (1.0 - w) + x[j + 1 - first] * w


class SpeakerOffsets:
    """Where the training speaker puts a stroke relative to its peak, by rank (not in the paper).

    Built from the quantiles that training measured
    (:func:`gesture_synth.model.speaker_timing.speaker_timing`) of the offsets (stroke −
    nearest peak) of the speaker's strokes: the stroke of rank q among the planned ones is
    aimed at the speaker's offset of rank q (:class:`OffsetRanks` ranks them). Without
    quantiles (too few training strokes) every stroke is aimed at its peak.
    """

    def __init__(self, levels=(), offset_quantiles=()):
        self.levels = np.asarray(levels, dtype=float)
        self.offsets = np.asarray(offset_quantiles, dtype=float)
        if len(self.levels) != len(self.offsets):
            raise ValueError('levels and offset quantiles must have one length.')

    @classmethod
    def from_timing(cls, timing: dict) -> 'SpeakerOffsets':
        """Return the map of a model's ``timing`` component (peaks only if it has none)."""
        keys = ('levels', 'offset_quantiles')
        if not timing or not all(k in timing for k in keys):
            return cls()
        return cls(*(timing[k] for k in keys))

    @property
    def max_lead_s(self) -> float:
        """Largest lead of a target before its peak [s] (0 without quantiles)."""
        return float(max(0.0, -self.offsets.min())) if len(self.offsets) else 0.0

    def at(self, peak_s: float, rank: float) -> float:
        """Return where a stroke of ``rank`` (in (0, 1)) paired with ``peak_s`` is to play [s]."""
        if not len(self.offsets):
            return peak_s
        return peak_s + float(np.interp(rank, self.levels, self.offsets))


class OffsetRanks:
    """Aim the paired strokes of one stream at the speaker's offsets, by their running rank.

    Each pair's planned offset o (stroke − peak) joins those of the pairs before it whose
    peaks lie within ``window_s``; its mid-rank among them, (#{< o} + ½ #{= o}) / n, picks
    the speaker's offset of that rank (:meth:`SpeakerOffsets.at`). Over an utterance this
    is the order-keeping map from the utterance's own planned offsets to the speaker's
    distribution (1-D optimal transport), whatever the planned offsets are: the retimed
    strokes get the speaker's lead and spread instead of all sitting on the peaks.

    Why the utterance's own offsets and not chance measured at training (circularly shifted
    peaks, as this rule used before): unit selection places strokes at chance only on
    average. On the ZEGGS take's held-out thirds (3 folds × 5 training seeds) the planned
    offsets' median ran from −0.004 to +0.087 s over the 16–23 strokes of a third, and the
    chance map carried that into the output: its strokes sat at a median of −0.014 s where
    the speaker's (the target) is −0.035 s. Ranked among the utterance's own, −0.028 s
    (both measured with the peaks still timed half a hop early; with them at their frames'
    centres, −0.041 s against −0.047 s).

    Ranks use the past only, so the live timing computes the same targets as the utterance
    timing; ``window_s`` only bounds the memory of a long stream.
    """

    def __init__(self, offsets: SpeakerOffsets, *, window_s: float = RANK_WINDOW_S):
        self.offsets = offsets
        self.window_s = float(window_s)
        self.history = deque()                         # (peak [s], planned offset [s])
        self._sorted = []                              # the window's offsets, ascending

    def rank(self, peak_s: float, offset_s: float) -> float:
        """Add one planned offset; return its mid-rank among those in the window.

        The window's offsets are kept sorted (bisect), so a rank costs a few microseconds
        and an hour of strokes a few milliseconds (numpy comparisons over the window cost
        80 ms an hour, against the offline hour's 3 s budget; issue 22).
        """
        offset_s = float(offset_s)
        self.history.append((peak_s, offset_s))
        bisect.insort(self._sorted, offset_s)
        while self.history[0][0] < peak_s - self.window_s:
            _, old = self.history.popleft()
            del self._sorted[bisect.bisect_left(self._sorted, old)]
        below = bisect.bisect_left(self._sorted, offset_s)
        equal = bisect.bisect_right(self._sorted, offset_s) - below
        return (below + 0.5 * equal) / len(self._sorted)

    def aim(self, pairs: list) -> list:
        """Replace each (peak, stroke) pair's peak by its target, the pairs in peak order.

        Targets out of order are left to :func:`accept_anchors`, which keeps an anchor only
        after the last one kept.
        """
        return [(self.offsets.at(s, self.rank(s, m - s)), m) for s, m in pairs]


#: The retiming as it was: every stroke aimed at its peak.
AT_PEAKS = SpeakerOffsets()


def stroke_anchors(beats_s, peaks_s, duration_s: float, *, max_shift_s: float = MAX_SHIFT_S,
                   max_rate: float = MAX_RATE, offsets: SpeakerOffsets = AT_PEAKS) -> list:
    """Return the anchors (target, stroke) of the warp: pairs inside (0, duration_s) kept."""
    pairs = [(s, m) for s, m in OffsetRanks(offsets).aim(pair_beats(beats_s, peaks_s,
                                                                    max_shift_s=max_shift_s))
             if s < duration_s and m < duration_s]
    return accept_anchors(pairs, reach=reach_s(max_shift_s, max_rate), max_rate=max_rate)


def beat_anchors(beats_s: np.ndarray, peaks_s: np.ndarray, duration_s: float, *,
                 max_shift_s: float = MAX_SHIFT_S, max_rate: float = MAX_RATE) -> tuple:
    """Pair strokes with prosodic peaks; return the corners of the monotone time warp.

    Returns
    -------
    (out_s, src_s) : tuple of np.ndarray
        Output times and source times of the warp's corners, from (0, 0); both strictly
        increasing, every slope in [1 / max_rate, max_rate], real time after the last.
    """
    anchors = stroke_anchors(beats_s, peaks_s, duration_s, max_shift_s=max_shift_s,
                             max_rate=max_rate)
    return warp_points(anchors, reach=reach_s(max_shift_s, max_rate))


def retime(positions: np.ndarray, fps: float, anchors, *,
           reach: float = None) -> np.ndarray:
    """Resample a trajectory so that each anchor's stroke time m plays at its peak time s."""
    x = np.asarray(positions, dtype=float)
    reach = reach_s() if reach is None else reach
    t = np.arange(len(x)) / fps
    u = np.clip(warp_at(t, anchors, reach=reach), 0.0, (len(x) - 1) / fps)
    return sample_at(x, 0, u, fps)


def align_strokes(positions: np.ndarray, fps: float, intensity: np.ndarray, *,
                  hop_s: float = HOP_S, max_shift_s: float = MAX_SHIFT_S,
                  offsets: SpeakerOffsets = AT_PEAKS) -> np.ndarray:
    """Retime a planned trajectory so that its strokes fall where the speaker's fall.

    ``offsets`` (the speaker's, measured at training) says where relative to its prosodic
    peak a stroke is to play; the default puts each on its peak.
    """
    x = np.asarray(positions, dtype=float)
    if len(x) < 3:
        return x.copy()
    duration = (len(x) - 1) / fps
    anchors = stroke_anchors(motion_beats(x, fps), prosodic_peaks(intensity, hop_s=hop_s),
                             duration, max_shift_s=max_shift_s, offsets=offsets)
    return retime(x, fps, anchors, reach=reach_s(max_shift_s))


def _margins(fps: float, hop_s: float) -> tuple:
    """Return the samples (motion) and frames (intensity) past a beat or peak making it final."""
    return int(round(MIN_BEAT_GAP_S * fps)) + 4, int(round(MIN_BEAT_GAP_S / hop_s)) + 3


def hold_s(max_shift_s: float, fps: float, *, hop_s: float = HOP_S,
           max_rate: float = MAX_RATE) -> tuple:
    """Return how far (motion, intensity) must run ahead of a sample the aligner commits [s].

    A committed sample at t needs every anchor with s < t + reach decided; an anchor's pair
    needs the strokes up to s + max_shift and the peaks up to s + 2 max_shift, each final
    once the signal goes a beat gap (plus the smoothing's samples) beyond it.
    """
    margin_m, margin_p = _margins(fps, hop_s)
    reach = reach_s(max_shift_s, max_rate)
    return (reach + max_shift_s + margin_m / fps,
            reach + 2 * max_shift_s + margin_p * hop_s)


class StrokeAligner:
    """:func:`align_strokes` on a stream: planned samples in, retimed samples out, causally.

    Intensity frames (:meth:`push_intensity`) and planned trajectory samples (:meth:`push`,
    on the k / fps grid, in order) arrive in pieces of any size. A sample is returned once
    every anchor that can bend the warp at its time is final (see :func:`hold_s`): its value
    is then the one :func:`align_strokes` gives on the whole signal, whatever the pieces
    were, and it is never revised. Memory stays bounded (the last :data:`SPEED_WINDOW_S`
    and a few seconds more).

    Parameters
    ----------
    fps : float
        Trajectory sample rate [samples/s].
    max_shift_s : float
        Search radius of the anchors [s] (:data:`MAX_SHIFT_S` gives the utterance rule).
    hop_s : float
        Intensity frame hop [s].
    """

    def __init__(self, fps: float, *, max_shift_s: float = MAX_SHIFT_S, hop_s: float = HOP_S,
                 offsets: SpeakerOffsets = AT_PEAKS):
        self.fps, self.hop = float(fps), float(hop_s)
        self.max_shift = float(max_shift_s)
        self.offsets = offsets
        self.ranks = OffsetRanks(offsets)
        self.reach = reach_s(self.max_shift)
        self.margin_m, self.margin_p = _margins(self.fps, self.hop)
        self.gap_m = int(round(MIN_BEAT_GAP_S * self.fps))
        self.gap_p = int(round(MIN_BEAT_GAP_S / self.hop))
        self.keep_m = int(np.ceil((SPEED_WINDOW_S + 4.0 * self.reach + 2.0) * self.fps))
        self.keep_p = int(np.ceil((4.0 * self.reach + 2.0) / self.hop))
        self.names = None
        self.pos, self.labels = None, np.zeros(0, dtype=int)
        self.first = 0                     # absolute index of pos[0]
        self.n = 0                         # samples pushed
        self.k = 0                         # next sample to return
        self.intensity = np.zeros(0)
        self.f0 = 0                        # absolute frame of intensity[0]
        self.n_frames = 0
        self.beats, self.peaks = deque(), deque()       # final times [s]
        self._beats_done, self._peaks_done = 0, 0       # next candidate index to decide
        self.done_s = 0.0                  # peaks before this have their anchors decided
        self.anchors = deque([(0.0, 0.0)])              # last decided anchor first
        self.trailing = []                 # anchors of decided pairs not yet in the warp

    def push_intensity(self, frames) -> None:
        """Add eq. 1 intensity frames (in order)."""
        x = np.asarray(frames, dtype=float).reshape(-1)
        if not len(x):
            return
        self.intensity = np.concatenate([self.intensity, x])
        self.n_frames += len(x)
        self._find_peaks(final=False)
        drop = min(len(self.intensity) - self.keep_p,
                   self._peaks_done - self.gap_p - 2 - self.f0)
        if drop > 0:
            self.intensity = self.intensity[drop:]
            self.f0 += drop

    def push(self, traj: Trajectory) -> Trajectory:
        """Take the next planned samples; return the retimed samples now final."""
        self._take(traj)
        if self.n >= 3:
            self._find(final=False)
            margin_m, margin_p = self.margin_m / self.fps, self.margin_p * self.hop
            self._decide(min(self.n / self.fps - self.max_shift - margin_m,
                             self.n_frames * self.hop - 2 * self.max_shift - margin_p), None)
        return self._commit(final=False)

    def flush(self) -> Trajectory:
        """End of the stream: decide the rest and return every sample still held."""
        if self.n >= 3:
            self._find(final=True)
            self._decide(np.inf, (self.n - 1) / self.fps)
        return self._commit(final=True)

    # -- internals ----------------------------------------------------------------------
    def _take(self, traj: Trajectory) -> None:
        if self.names is None:
            self.names = list(traj.joint_names)
            self.pos = np.zeros((0, len(self.names)))
        if len(traj) == 0:
            return
        self.pos = np.concatenate([self.pos, traj.positions])
        self.labels = np.concatenate([self.labels, traj.labels])
        self.n += len(traj)

    def _find(self, final: bool) -> None:
        """Add the strokes (and at the end the peaks) that became final (the whole rule)."""
        speed = joint_speed(self.pos, self.fps)          # speed[i]: samples i, i + 1
        idx = stroke_indices(speed, self.fps) + self.first
        lo = self._beats_done
        hi = len(speed) + self.first if final else self.n - 2 - self.gap_m
        self.beats.extend((idx[(idx >= lo) & (idx < hi)] + 0.5) / self.fps)
        self._beats_done = max(lo, hi)
        if final:
            self._find_peaks(final=True)

    def _find_peaks(self, final: bool) -> None:
        """Add the prosodic peaks that became final."""
        idx = prosodic_peak_frames(self.intensity, hop_s=self.hop) + self.f0
        lo = self._peaks_done
        hi = self.n_frames if final else self.n_frames - 1 - self.gap_p
        self.peaks.extend(frame_times(idx[(idx >= lo) & (idx < hi)], hop_s=self.hop))
        self._peaks_done = max(lo, hi)

    def _decide(self, until_s: float, duration_s) -> None:
        """Pair and accept the anchors of the peaks before ``until_s`` [s]."""
        if until_s <= self.done_s:
            return
        pairs = self.ranks.aim([(s, m) for s, m in pair_beats(
            self.beats, self.peaks, max_shift_s=self.max_shift) if self.done_s <= s < until_s])
        if duration_s is not None:
            pairs = [(s, m) for s, m in pairs if s < duration_s and m < duration_s]
        self.anchors.extend(accept_anchors(pairs, self.anchors[-1], reach=self.reach))
        self.done_s = until_s
        old = self.done_s - 4 * self.max_shift - 1.0
        while self.beats and self.beats[0] < old:
            self.beats.popleft()
        while self.peaks and self.peaks[0] < old:
            self.peaks.popleft()

    def _commit(self, final: bool) -> Trajectory:
        """Return the samples whose warp is decided and whose source samples are here."""
        settled = self.done_s - self.reach - self.offsets.max_lead_s
        stop = self.n if final else min(self.n, int(np.ceil(settled * self.fps)))
        ks = np.arange(self.k, max(self.k, stop))
        if self.names is None:
            return Trajectory([], np.zeros(0), np.zeros((0, 0)))
        if len(ks) == 0:
            return Trajectory(self.names, np.zeros(0), np.zeros((0, len(self.names))))
        t = ks / self.fps
        while len(self.anchors) > 1 and self.anchors[1][0] <= t[0]:
            self.anchors.popleft()
        if self.n < 3:
            out = self.pos[ks - self.first]
        else:
            u = warp_at(t, list(self.anchors)[1:], self.anchors[0], reach=self.reach)
            if final:
                u = np.clip(u, 0.0, (self.n - 1) / self.fps)
            else:                          # the source samples must be here already
                ok = np.floor(u * self.fps).astype(int) + 1 <= self.n - 1
                ks, t, u = ks[ok.cumprod().astype(bool)], t[ok.cumprod().astype(bool)], \
                    u[ok.cumprod().astype(bool)]
            out = sample_at(self.pos, self.first, u, self.fps)
        traj = Trajectory(self.names, t, out, self.labels[ks - self.first])
        self.k += len(ks)
        self._forget()
        return traj

    def _forget(self) -> None:
        """Drop the samples no longer needed (the source of a later sample is >= k - shift)."""
        need = min(self.n - self.keep_m,
                   int(np.floor((self.k / self.fps - self.max_shift) * self.fps)) - 2)
        drop = need - self.first
        if drop > 0:
            self.pos, self.labels = self.pos[drop:], self.labels[drop:]
            self.first += drop
