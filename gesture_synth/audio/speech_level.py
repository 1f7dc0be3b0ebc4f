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
recorded with (:mod:`gesture_synth.synthesis.unit_selection`).
"""

import numpy as np

from gesture_synth.audio.speech_activity import (ENVELOPE_FLOOR, SPEECH_PERCENTILE,
                                                 SPEECH_RANGE_DB)

#: dB per neper of amplitude (20 / ln 10).
DB_PER_NEPER = 20.0 / np.log(10.0)


def log_envelope(envelope: np.ndarray) -> np.ndarray:
    """Return the natural log of the floored rhythm envelope [shape=(m,), Np]."""
    return np.log(np.maximum(np.asarray(envelope, dtype=float).reshape(-1), ENVELOPE_FLOOR))


def reference_level(envelope: np.ndarray) -> float:
    """Return the speech's level: a high percentile of the log envelope [Np]; NaN if empty."""
    return _percentile_level(log_envelope(envelope))


def _percentile_level(log_env: np.ndarray) -> float:
    return float(np.percentile(log_env, SPEECH_PERCENTILE)) if log_env.size else float('nan')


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
    csum = np.concatenate([[0.0], np.cumsum(np.maximum(log_env, floor) - ref)])
    i0 = np.clip(np.rint(starts * rate), 0, len(log_env)).astype(np.int64)
    i1 = np.clip(np.rint(ends * rate), 0, len(log_env)).astype(np.int64)
    n = i1 - i0
    out = np.full(len(starts), np.nan)
    ok = n > 0
    out[ok] = (csum[i1[ok]] - csum[i0[ok]]) / n[ok] * DB_PER_NEPER
    return out
