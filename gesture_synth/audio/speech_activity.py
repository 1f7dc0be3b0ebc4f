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

"""Speech activity and pauses from the rhythm envelope (the input side of resting in pauses).

* **Speech activity** per output sample: the level of the rhythm envelope (eq. 8's
  700–1300 Hz vocalic band, which every timing and the ROS decoder node already have)
  within :data:`SPEECH_RANGE_DB` of the speech's level (its 95th percentile; Praat's
  silence detection uses the same kind of rule, 25 dB below the maximum) and above the
  midpoint, in the log domain, between that level and the noise floor (5th percentile), so
  that a noisy recording's floor is not taken for speech. Digital silence (the envelope at
  its floor) is never speech, even when it is all that has been heard.
* **Pauses**: inactive runs of at least :data:`MIN_PAUSE_S` (shorter gaps are the silences
  inside and between words, which gestures run through).

Used at training time (the speaker's pause gain, :func:`gesture_synth.model.training.
pause_speed_ratio`) and at synthesis time (:mod:`gesture_synth.synthesis.pauses`).
"""

import math

import numpy as np

from gesture_synth.errors import ParameterError

#: Frames more than this below the speech level are not speech [dB].
SPEECH_RANGE_DB = 30.0
#: Percentile of the log envelope that is the speech's level (the noise floor: 5th).
SPEECH_PERCENTILE = 95.0
#: Shortest silence treated as a pause [s]: the synthesis's rule (the arms rest in it), on
#: the rhythm envelope. Not the same fact as the pauses that the speaker statistics
#: (:data:`gesture_synth.corpus.speaker_stats.MIN_PAUSE_S`, a measurement on eq. 1
#: intensity) and the evaluation (:data:`gesture_synth.evaluation.follow.MIN_PAUSE_S`,
#: written apart from the synthesis on purpose) find by rules of their own.
MIN_PAUSE_S = 0.4
#: Floor of the envelope before its logarithm (silence, and filter undershoot).
ENVELOPE_FLOOR = 1e-7
#: Log level of digital silence: never speech. A live stream that opens with zeros (a TTS
#: file's lead-in, a muted capture) has a flat level; before this rule a flat level counted
#: as speech, and the arms gestured through the silence (ZEGGS, first held-out third: 2 s).
SILENCE_LEVEL = float(np.log(ENVELOPE_FLOOR))
#: SPEECH_RANGE_DB in nepers (natural log of amplitude), the expression the threshold had
#: taken at every call.
_RANGE_NEPER = SPEECH_RANGE_DB * np.log(10.0) / 20.0


def envelope_levels(envelope: np.ndarray, rate: float, fps: float, first: int,
                    n: int) -> np.ndarray:
    """Return the log mean rhythm envelope over output samples first..first+n-1.

    Sample k covers [k / fps, (k + 1) / fps); ``envelope[j]`` is at time j / rate. Samples
    past the end of the envelope get the last level.
    """
    return log_envelope_levels(log_floored(envelope), rate, fps, first, n)


def log_floored(envelope: np.ndarray) -> np.ndarray:
    """Return the log of the envelope floored at ``ENVELOPE_FLOOR`` (elementwise).

    A stream can take it of each new chunk and keep it
    (:class:`~gesture_synth.synthesis.pauses.RestStage`): the same numbers, taken once.
    """
    return np.log(np.maximum(np.asarray(envelope, dtype=float), ENVELOPE_FLOOR))


def log_envelope_levels(log_env: np.ndarray, rate: float, fps: float, first: int,
                        n: int) -> np.ndarray:
    """Return :func:`envelope_levels` from the envelope's :func:`log_floored` values."""
    if log_env.size == 0:
        return np.full(n, np.log(ENVELOPE_FLOOR))
    size = len(log_env)
    k = np.arange(first, first + n + 1)
    edges = np.minimum(np.ceil(k * rate / fps - 1e-9).astype(int), size)
    csum = np.empty(size + 1)
    csum[0] = 0.0
    np.cumsum(log_env, out=csum[1:])
    lo, hi = edges[:-1], np.maximum(edges[1:], edges[:-1] + 1)
    lo, hi = np.minimum(lo, size - 1), np.minimum(hi, size)
    return (csum[hi] - csum[lo]) / (hi - lo)


def activity_threshold(levels: np.ndarray) -> float:
    """Return the speech-activity threshold of the docstring on log-amplitude levels."""
    x = np.asarray(levels, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        raise ParameterError('No finite level to find the speech level from.')
    lo, hi = percentiles(x, 100.0 - SPEECH_PERCENTILE, SPEECH_PERCENTILE)
    if hi - lo < 1e-6:      # a flat level: nothing to tell a pause by, but digital silence
        return SILENCE_LEVEL + 1e-6     # (above the rounding of the levels' average)
    return float(max(0.5 * (lo + hi), hi - _RANGE_NEPER))


def percentiles(x: np.ndarray, *qs: float) -> tuple:
    """Return ``np.percentile(x, qs)`` of finite, non-empty ``x`` (its 'linear' method).

    The same numbers to the bit, from one partition and scalar interpolation: the live
    chain takes speech levels every 25 ms frame, and np.percentile's general machinery cost
    more than the partition itself on its seconds of levels (bench_streaming).
    """
    n = len(x)
    at = [_neighbours(n, q) for q in qs]
    part = np.partition(x, sorted({i for pair in at for i in pair[:2]}))
    return tuple(_lerp(float(part[a]), float(part[b]), gamma) for a, b, gamma in at)


def _neighbours(n: int, q: float) -> tuple:
    """Sorted-order indices around percentile ``q`` of n values, and the weight of the upper."""
    virtual = (n - 1) * (q / 100.0)
    if virtual >= n - 1:
        return n - 1, n - 1, 0.0
    below = math.floor(virtual)
    return below, below + 1, virtual - below


def _lerp(a: float, b: float, gamma: float) -> float:
    """Interpolate between a and b as numpy's quantiles do (from the nearer end)."""
    diff = b - a
    return b - diff * (1.0 - gamma) if gamma >= 0.5 else a + diff * gamma


def pause_mask(active: np.ndarray, *, hop_s: float,
               min_pause_s: float = MIN_PAUSE_S) -> np.ndarray:
    """Return the frames inside inactive runs of at least ``min_pause_s`` [bool]."""
    active = np.asarray(active, dtype=bool)
    edges = np.diff(np.concatenate([[1], active.astype(np.int8), [1]]))
    starts, ends = np.flatnonzero(edges == -1), np.flatnonzero(edges == 1)
    long = ends - starts >= int(np.ceil(min_pause_s / hop_s - 1e-9))
    step = np.zeros(len(active) + 1, dtype=np.int64)   # runs are disjoint: no index twice
    step[starts[long]] = 1
    step[ends[long]] = -1
    return np.cumsum(step[:-1]) > 0


def sample_index(times_s: np.ndarray, rate: float, n: int) -> np.ndarray:
    """Return the nearest sample index of each time, clipped to 0..n [int64].

    np.minimum and np.maximum, not np.clip, whose wrappers cost more than the work on the
    live chain's one span (the sign of a zero, where they may differ, is lost to the int).
    """
    return np.minimum(np.maximum(np.rint(times_s * rate), 0), n).astype(np.int64)
