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

"""How loud a stretch of speech is, relative to the speech's own level (vocal effort).

The level of a span is the mean log rhythm envelope (eq. 8's 700–1300 Hz vocalic band,
which every timing already has) over the span, in dB relative to the speech's level, the
:data:`~gesture_synth.audio.speech_activity.SPEECH_PERCENTILE` th percentile of the log
envelope. Each sample is floored :data:`~gesture_synth.audio.speech_activity.
SPEECH_RANGE_DB` under that level (a pause counts as quiet speech, not as −140 dB), so a
span's level lies in [−SPEECH_RANGE_DB, a few dB].

Relative to the speech's own level, as the paper normalises its prosody features per
utterance (§2.1): a robot's TTS or microphone gain says nothing about vocal effort. Unit
selection matches a request's level against the level of the speech each pool phrase was
recorded with (:mod:`gesture_synth.synthesis.unit_selection`). The HSMM's level stream
observes each 25 ms frame's level against a causal reference (:class:`FrameLevels`).
"""

import math

import numpy as np

from gesture_synth.audio.speech_activity import (ENVELOPE_FLOOR, percentiles,
                                                 sample_index, SPEECH_PERCENTILE,
                                                 SPEECH_RANGE_DB)
from gesture_synth.kernels import kernel
from gesture_synth.timing import HOP_S

#: dB per neper of amplitude (20 / ln 10).
DB_PER_NEPER = 20.0 / np.log(10.0)


def log_envelope(envelope: np.ndarray) -> np.ndarray:
    """Return the natural log of the floored rhythm envelope [shape=(m,), Np]."""
    return np.log(np.maximum(np.asarray(envelope, dtype=float).reshape(-1), ENVELOPE_FLOOR))


def reference_level(envelope: np.ndarray) -> float:
    """Return the speech's level: a high percentile of the log envelope [Np]; NaN if empty."""
    return _percentile_level(log_envelope(envelope))


def _percentile_level(log_env: np.ndarray) -> float:
    return percentiles(log_env, SPEECH_PERCENTILE)[0] if log_env.size else float('nan')


def span_levels(envelope: np.ndarray, rate: float, starts_s, ends_s, *,
                reference: float = None) -> np.ndarray:
    """Return the level of each span [start, end) relative to the speech's level [dB].

    Parameters
    ----------
    envelope : np.ndarray [shape=(m,)]
        Rhythm envelope at ``rate`` [Hz]; sample j is at time j / rate.
    starts_s, ends_s : array_like [shape=(n,), s]
        Span limits, clipped to the envelope; a span with no sample gets NaN.
    reference : float, optional
        The speech's level [Np] (:func:`reference_level` of the speech known so far); by
        default that of ``envelope``.

    Returns
    -------
    np.ndarray [shape=(n,), dB]
        Mean of max(log envelope, reference − SPEECH_RANGE_DB) − reference over each span.
    """
    log_env = log_envelope(envelope)
    ref = _percentile_level(log_env) if reference is None else float(reference)
    starts = np.atleast_1d(np.asarray(starts_s, dtype=float))
    ends = np.atleast_1d(np.asarray(ends_s, dtype=float))
    if not (log_env.size and np.isfinite(ref)):
        return np.full(len(starts), np.nan)
    floor = ref - SPEECH_RANGE_DB / DB_PER_NEPER
    csum = np.empty(len(log_env) + 1)
    csum[0] = 0.0
    np.cumsum(np.maximum(log_env, floor) - ref, out=csum[1:])
    i0, i1 = sample_index(starts, rate, len(log_env)), sample_index(ends, rate, len(log_env))
    n = i1 - i0
    out = np.full(len(starts), np.nan)
    ok = n > 0
    out[ok] = (csum[i1[ok]] - csum[i0[ok]]) / n[ok] * DB_PER_NEPER
    return out


#: Resolution of :class:`FrameLevels`' running histogram of the log envelope [dB].
HISTOGRAM_STEP_DB = 0.1
#: Top of that histogram above full scale [dB]; louder samples count in its last bin.
HISTOGRAM_TOP_DB = 20.0


class FrameLevels:
    """Each 25 ms frame's level against a causal reference: the same in every timing.

    The level of a frame is the mean over its envelope samples of max(log envelope,
    ref − SPEECH_RANGE_DB) − ref [dB], as :func:`span_levels`, but ``ref`` is the
    SPEECH_PERCENTILE th percentile of the log envelope heard *up to the frame's end*
    (digital silence left out: it carries no level), not of the whole utterance. So a
    frame's level never depends on speech after it: training, the utterance timing and
    the live timing compute it by this one class from the start of their take, fed in any
    chunks, and get the same number (the live timing cannot know the whole utterance).
    The percentile is read from a histogram of HISTOGRAM_STEP_DB bins (the bin of the
    sample of rank ⌈q·n⌉; memory stays bounded on an endless stream). A frame before any
    non-silent sample gets the floor, −SPEECH_RANGE_DB.

    The state is a few arrays that the kernel :func:`_walk` carries sample by sample: the
    histogram ``_counts``, ``_state`` (samples counted, the percentile's bin, the samples
    in the bins under it, the samples of the frame in progress) and that frame's samples
    ``_partial`` [dB]; ``_n``, ``_bin``, ``_below`` and ``_frame`` read them.

    Parameters
    ----------
    rate : float
        Envelope rate [Hz]; a whole number of samples per 25 ms frame.
    """

    def __init__(self, rate: float):
        per_frame = float(rate) * HOP_S
        if abs(per_frame - round(per_frame)) > 1e-9 or round(per_frame) < 1:
            raise ValueError(f'envelope rate {rate} Hz is not a whole number of samples '
                             f'per {HOP_S} s frame')
        self.per_frame = int(round(per_frame))
        self._low_db = float(float(np.log(ENVELOPE_FLOOR)) * DB_PER_NEPER)
        n_bins = int(np.ceil((HISTOGRAM_TOP_DB - self._low_db) / HISTOGRAM_STEP_DB))
        self._counts = np.zeros(n_bins, dtype=np.int64)   # the histogram, and (_STATE):
        self._state = np.zeros(len(_STATE), dtype=np.int64)
        self._partial = np.zeros(self.per_frame)          # the frame in progress [dB]
        self._params = np.array([float(DB_PER_NEPER), self._low_db, HISTOGRAM_STEP_DB,
                                 SPEECH_PERCENTILE / 100.0, SPEECH_RANGE_DB])
        self._params.flags.writeable = False

    @property
    def _n(self) -> int:
        """Samples counted in the histogram (the non-silent ones so far)."""
        return int(self._state[_N])

    @property
    def _bin(self) -> int:
        """The bin of the percentile's rank, where :meth:`reference_db` last left it."""
        return int(self._state[_BIN])

    @property
    def _below(self) -> int:
        """The samples counted in the bins under ``_bin``."""
        return int(self._state[_BELOW])

    @property
    def _frame(self) -> list:
        """Log envelope [dB] of the frame in progress (a copy)."""
        return self._partial[:self._state[_FILLED]].tolist()

    def next_stream(self) -> 'FrameLevels':
        """Start a new stream on the same reference: drop the frame in progress; return self.

        The histogram (the speech heard so far) is kept, so the new stream's first frames
        are levelled against the voice, not against themselves.
        """
        self._state[_FILLED] = 0
        return self

    def push(self, envelope) -> np.ndarray:
        """Add envelope samples; return the levels of the frames they complete [dB].

        The histogram and the reference move sample by sample in :func:`_walk`; the levels
        of the frames completed are then taken together (:func:`_levels`): one numpy call
        per frame was 3 of the offline hour's 13 s of CPU, and the per-sample walk in
        Python 0.55 s more. A single frame of one or two samples (the live chain's push at
        80 Hz) is levelled in the kernel too (:func:`_walk_one`), which costs less than
        the walk and one numpy level.
        """
        log_env = log_envelope(envelope)
        n_out = (int(self._state[_FILLED]) + len(log_env)) // self.per_frame
        if n_out == 1 and self.per_frame <= 2:          # the live chain: a frame a push
            return np.array([_walk_one(log_env, self._params, self._counts, self._state,
                                       self._partial)])
        frames, refs = np.empty((n_out, self.per_frame)), np.empty(n_out)
        _walk(log_env, self._params, self._counts, self._state, self._partial, frames, refs)
        if n_out == 0:
            return np.zeros(0)
        if n_out == 1:
            return np.array([_frame_level(frames[0], float(refs[0]))])
        return _levels(frames, refs)

    def finish(self) -> np.ndarray:
        """End the envelope: the level of a last, partial frame if there is one [dB]."""
        return np.asarray([self._level()] if self._state[_FILLED] else [], dtype=float)

    def reference_db(self) -> float:
        """Return the running reference [dB]: the percentile so far; NaN before any speech.

        The bin is the first whose cumulative count reaches the rank. It is moved from
        where it was, not searched for again (:func:`_percentile_bin`): the live chain asks
        every 25 ms frame, and between two frames the rank moves by a sample or two.
        """
        if self._state[_N] == 0:
            return float('nan')
        k = _percentile_bin(self._params, self._counts, self._state)
        return self._low_db + (k + 0.5) * HISTOGRAM_STEP_DB

    def _level(self) -> float:
        ref = self.reference_db()
        frame = self._partial[:self._state[_FILLED]].copy()
        self._state[_FILLED] = 0
        return _frame_level(frame, ref)


#: Fields of :class:`FrameLevels`' ``_state``: samples counted, the percentile's bin, the
#: samples in the bins under it, and the samples of the frame in progress.
_STATE = _N, _BIN, _BELOW, _FILLED = range(4)
#: The kernels' ``params`` (:attr:`FrameLevels._params`) are, in order: dB per neper, the
#: floor's dB (digital silence), the histogram's step [dB], the percentile as a fraction,
#: and SPEECH_RANGE_DB.


@kernel('f8[::1], i8[::1], i8[::1]', readonly=('params', 'counts'))
def _percentile_bin(params, counts, state):
    """Move ``state``'s percentile bin to the first whose cumulative count reaches the rank.

    The rank is max(⌈q·n⌉, 1) of the ``n = state[0]`` samples counted (n > 0), q the
    percentile's fraction ``params[3]``; ``state[1]`` is the bin and ``state[2]`` the
    count under it, both moved in place from where they were. Returns the bin.
    """
    rank = max(math.ceil(params[3] * state[0]), 1)
    k, below = state[1], state[2]
    while below + counts[k] < rank:
        below += counts[k]
        k += 1
    while k > 0 and below >= rank:
        k -= 1
        below -= counts[k]
    state[1], state[2] = k, below
    return k


@kernel('f8[::1], f8[::1], i8[::1], i8[::1], f8[::1], f8[:,::1], f8[::1]',
        readonly=('log_env', 'params'))
def _walk(log_env, params, counts, state, partial, frames, refs):
    """Count each sample in the histogram; write the frames it completes and their references.

    Sample i is ``log_env[i] · params[0]`` [dB]; a sample above ``params[1]`` (not digital
    silence) counts in bin ⌊(v − params[1]) / params[2]⌋, the last bin taking the louder
    ones. ``counts``, ``state`` (see ``_STATE``) and the frame in progress ``partial`` are
    carried in place. ``frames`` [shape=(m, k), dB] and ``refs`` [shape=(m,), dB] get the
    m frames completed and the reference at the end of each (:func:`_percentile_bin`; NaN
    before any speech); m is the number the samples complete. The Python loop it replaces
    to the bit (``test/test_level_stream.py`` keeps it).
    """
    per = partial.shape[0]
    low_db, step_db = params[1], params[2]
    filled = state[3]
    top = counts.shape[0] - 1
    j = 0
    for i in range(log_env.shape[0]):
        v = log_env[i] * params[0]
        partial[filled] = v
        filled += 1
        if v > low_db:
            x = (v - low_db) / step_db
            k = top if x >= top else int(x)
            counts[k] += 1
            state[0] += 1
            if k < state[1]:
                state[2] += 1
        if filled == per:
            for c in range(per):
                frames[j, c] = partial[c]
            if state[0] == 0:
                refs[j] = np.nan
            else:
                refs[j] = low_db + (_percentile_bin(params, counts, state) + 0.5) * step_db
            j += 1
            filled = 0
    state[3] = filled


@kernel('f8[::1], f8[::1], i8[::1], i8[::1], f8[::1]', readonly=('log_env', 'params'))
def _walk_one(log_env, params, counts, state, partial):
    """:func:`_walk` of samples that complete one frame of one or two; return its level [dB].

    The level is :func:`_frame_level`'s, to the bit: the floor −``params[4]`` before any
    speech, else the mean of max(v, ref − range) − ref (np.maximum's, a NaN kept). Its
    sum of one or two terms is np.add.reduce's (the first term plus the rest's sum; no
    term is −0: v is a logarithm in dB and ref − range a difference, never −0, so neither
    is their maximum, nor that minus ref).
    """
    per = partial.shape[0]
    frames = np.empty((1, per))
    refs = np.empty(1)
    _walk(log_env, params, counts, state, partial, frames, refs)
    ref = refs[0]
    if not np.isfinite(ref):
        return -params[4]
    floor = ref - params[4]
    total = 0.0
    for c in range(per):
        v = frames[0, c]
        gap = (v if (v >= floor or v != v) else floor) - ref
        total = gap if c == 0 else total + gap
    return total / per


def _frame_level(frame: list, ref: float) -> float:
    """Return one frame's level, max(frame, ref − range) − ref averaged [dB] (floor if NaN ref).

    ``np.mean``'s sum and division without its wrapper: the live chain levels one frame a
    push, every 25 ms.
    """
    if not math.isfinite(ref):
        return -SPEECH_RANGE_DB
    gaps = np.maximum(np.asarray(frame, dtype=float), ref - SPEECH_RANGE_DB) - ref
    return float(np.add.reduce(gaps)) / len(gaps) if len(gaps) else float(np.mean(gaps))


def _levels(frames: np.ndarray, refs: np.ndarray) -> np.ndarray:
    """Return each frame's level: the row mean of max(frame, ref − range) − ref [dB].

    ``frames`` [shape=(n, k), dB] and ``refs`` [shape=(n,), dB]; a NaN reference (no speech
    heard yet) gives the floor, −SPEECH_RANGE_DB. Each row is reduced as ``np.mean`` reduces
    it alone (:func:`_frame_level`), so the levels do not depend on how many frames come
    together.
    """
    known = np.isfinite(refs)
    ref = np.where(known, refs, 0.0)[:, None]
    out = np.mean(np.maximum(frames, ref - SPEECH_RANGE_DB) - ref, axis=1)
    return np.where(known, out, -SPEECH_RANGE_DB)


def frame_levels(envelope: np.ndarray, rate: float, n_frames: int) -> np.ndarray:
    """Return the :class:`FrameLevels` of a whole envelope's first ``n_frames`` frames [dB].

    Frames the envelope does not reach get the floor, −SPEECH_RANGE_DB.
    """
    meter = FrameLevels(rate)
    got = np.concatenate([meter.push(envelope), meter.finish()])[:n_frames]
    return np.concatenate([got, np.full(n_frames - len(got), -SPEECH_RANGE_DB)])
