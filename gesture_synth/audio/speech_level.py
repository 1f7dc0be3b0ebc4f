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
        self._low_db = float(np.log(ENVELOPE_FLOOR)) * DB_PER_NEPER
        n_bins = int(np.ceil((HISTOGRAM_TOP_DB - self._low_db) / HISTOGRAM_STEP_DB))
        self._counts = [0] * n_bins      # the histogram, and where its percentile is:
        self._n = 0                      # samples counted,
        self._bin = 0                    # the bin of the percentile's rank (see reference_db)
        self._below = 0                  # and the samples in the bins under it
        self._frame = []                 # log envelope [dB] of the frame in progress

    def push(self, envelope) -> np.ndarray:
        """Add envelope samples; return the levels of the frames they complete [dB].

        The histogram and the reference move sample by sample; the levels of the frames
        completed are then taken together (:func:`_levels`): one numpy call per frame was
        3 of the offline hour's 13 s of CPU. A single frame (the live chain's push) takes
        the scalar form, which costs less than the batch's.
        """
        frames, refs = [], []
        top = len(self._counts) - 1
        for v in (log_envelope(envelope) * DB_PER_NEPER).tolist():
            self._frame.append(v)
            if v > self._low_db:
                k = min(int((v - self._low_db) / HISTOGRAM_STEP_DB), top)
                self._counts[k] += 1
                self._n += 1
                self._below += k < self._bin
            if len(self._frame) == self.per_frame:
                frames.append(self._frame)
                refs.append(self.reference_db())
                self._frame = []
        if len(frames) == 1:                   # the live chain: a frame a push
            return np.array([_frame_level(frames[0], refs[0])])
        return _levels(np.asarray(frames, dtype=float).reshape(len(frames), self.per_frame),
                       np.asarray(refs, dtype=float))

    def finish(self) -> np.ndarray:
        """End the envelope: the level of a last, partial frame if there is one [dB]."""
        return np.asarray([self._level()] if self._frame else [], dtype=float)

    def reference_db(self) -> float:
        """Return the running reference [dB]: the percentile so far; NaN before any speech.

        The bin is the first whose cumulative count reaches the rank. It is moved from
        where it was, not searched for again: the live chain asks every 25 ms frame, and
        between two frames the rank moves by a sample or two.
        """
        if self._n == 0:
            return float('nan')
        rank = max(math.ceil(SPEECH_PERCENTILE / 100.0 * self._n), 1)
        counts = self._counts
        while self._below + counts[self._bin] < rank:
            self._below += counts[self._bin]
            self._bin += 1
        while self._bin > 0 and self._below >= rank:
            self._bin -= 1
            self._below -= counts[self._bin]
        return self._low_db + (self._bin + 0.5) * HISTOGRAM_STEP_DB

    def _level(self) -> float:
        ref = self.reference_db()
        frame, self._frame = self._frame, []
        return _frame_level(frame, ref)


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
