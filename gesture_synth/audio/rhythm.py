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

"""Speech rhythm: low-frequency spectrum of the vocalic amplitude envelope (§2.3, eq. 8).

After Tilsen & Johnson (2008): the speech is band-passed to 700–1300 Hz (4th-order
Butterworth edges) to keep mostly vocalic energy, full-wave rectified, low-passed at 10 Hz
(4th-order Butterworth) and down-sampled to 80 Hz: that is the *rhythm envelope*, computed
once per utterance (or streamed, :class:`RhythmEnvelope`). All filters are causal IIR
filters run with carried state, so streaming and batch give the same envelope; the price is
a group delay of a few tens of ms, small beside a gesture phrase.

For a span of the envelope (a gesture phrase), :func:`rhythm_vectors` removes the mean,
applies a sin² (Hann) taper, zero-pads to at least ``MIN_FFT`` points (12.8 s at 80 Hz,
i.e. 0.078 Hz bins, so even short spans have a smooth spectrum), and sums the power in
d = 8 bands of 1 Hz from 0.5 to 8.5 Hz (syllable rates; band n is centred on n Hz). The
vector is normalised to sum 1 (eq. 8); a span with no modulation (silence, a constant)
gets the uniform vector.
"""

import functools
import logging

import numpy as np

from gesture_synth.audio.fft import rfft_rows
from gesture_synth.audio.iir import butter_sos
from gesture_synth.audio.speech_activity import sample_index
from gesture_synth.errors import ParameterError
from gesture_synth.kernels import kernel
from gesture_synth.timing import ENVELOPE_RATE, WORKING_SR

logger = logging.getLogger(__name__)

#: Pass band that keeps vocalic energy [Hz].
BAND_HZ = (700.0, 1300.0)
#: Cut-off of the envelope low-pass [Hz].
ENVELOPE_CUTOFF_HZ = 10.0
#: Number of bands d of eq. 8.
N_BANDS = 8
#: Frequency range the bands cover [Hz].
BAND_RANGE_HZ = (0.5, 8.5)
#: Shortest FFT of a span [envelope samples].
MIN_FFT = 1024


class RhythmEnvelope:
    """Streaming rhythm envelope: push audio of any chunk size, get 80 Hz envelope samples.

    Envelope sample j is the filtered, rectified signal at input sample ``j · sr / 80``;
    its time is ``j / 80`` s. State is a few filter sections: memory does not grow.

    Parameters
    ----------
    sr : int
        Input rate [Hz]; a multiple of ``ENVELOPE_RATE`` (e.g. 16000).
    """

    def __init__(self, *, sr: int = WORKING_SR):
        if not (isinstance(sr, (int, np.integer)) and sr > 2 * BAND_HZ[1]
                and sr % ENVELOPE_RATE == 0):
            raise ParameterError(f'sr={sr!r} must be an integer multiple of {ENVELOPE_RATE} '
                                 f'above {2 * BAND_HZ[1]:.0f} Hz, e.g. {WORKING_SR}')
        self.sr = int(sr)
        self.rate = ENVELOPE_RATE
        self._step = self.sr // ENVELOPE_RATE
        self._band = butter_sos(4, BAND_HZ, btype='bandpass', fs=sr)
        self._low = butter_sos(4, ENVELOPE_CUTOFF_HZ, fs=sr)
        self._zi_band = np.zeros((self._band.shape[0], 2))
        self._zi_low = np.zeros((self._low.shape[0], 2))
        self._phase = 0
        self._pending: list[np.ndarray] = []
        self._n_pending = 0

    def push(self, samples: np.ndarray) -> np.ndarray:
        """Filter the next samples; return the envelope samples they complete [shape=(m,)]."""
        x = np.asarray(samples, dtype=np.float64).reshape(-1)
        if self._n_pending + len(x) < self._step:  # tiny chunks: filter them together
            self._pending.append(x)
            self._n_pending += len(x)
            return np.zeros(0)
        if self._pending:
            x = np.concatenate(self._pending + [x])
            self._pending, self._n_pending = [], 0
        first = (-self._phase) % self._step
        self._phase = (self._phase + len(x)) % self._step
        return _envelope_kernel(self._band, self._low, x, self._zi_band, self._zi_low, first,
                                self._step)


@kernel('f8[:,::1], f8[:,::1], f8[::1], f8[:,::1], f8[:,::1], i8, i8', nogil=True)
def _envelope_kernel(band, low, x, zi_band, zi_low, first, step):
    """Band-pass, rectify and low-pass x in one pass; return every ``step``-th output.

    ``band`` and ``low`` are second-order sections [shape=(n_sections, 6)] run in direct
    form II transposed, with the arithmetic of ``scipy.signal.sosfilt`` (y = b0·x + z0,
    z0 = b1·x − a1·y + z1, z1 = b2·x − a2·y), so the envelope is bit-identical to the two
    sosfilt calls it replaces; ``zi_band``, ``zi_low`` [shape=(n_sections, 2)] are their
    states, carried in place. Output sample j is the low-passed value at input sample
    ``first + j·step``. One pass instead of two sosfilt calls, each with a copy of its
    input and a full-rate output: the rhythm envelope took 1.5 s of the hour of speech
    (``benchmarks/bench_long_input.py``). The envelope's own sections (:func:`_is_envelope`)
    run in :func:`_envelope_4_2`: the same envelope, the hour's in 0.36 s instead of 0.66.
    Releases the GIL: the envelope of a long block is filtered beside its pitch
    (:class:`~gesture_synth.audio.streaming.StreamingProsody`).
    """
    if _is_envelope(band, low):
        return _envelope_4_2(band, low, x, zi_band, zi_low, first, step)
    n = len(x)
    out = np.empty(max(0, (n - first + step - 1) // step))
    j, keep = 0, first              # the next output and the input sample it is taken at
    for k in range(n):
        v = x[k]
        for s in range(band.shape[0]):
            y = band[s, 0] * v + zi_band[s, 0]
            zi_band[s, 0] = band[s, 1] * v - band[s, 4] * y + zi_band[s, 1]
            zi_band[s, 1] = band[s, 2] * v - band[s, 5] * y
            v = y
        v = abs(v)
        for s in range(low.shape[0]):
            y = low[s, 0] * v + zi_low[s, 0]
            zi_low[s, 0] = low[s, 1] * v - low[s, 4] * y + zi_low[s, 1]
            zi_low[s, 1] = low[s, 2] * v - low[s, 5] * y
            v = y
        if k == keep:
            out[j] = v
            j += 1
            keep += step
    return out


@kernel()
def _is_envelope(band, low):
    """Whether the sections are those :func:`_envelope_4_2` runs: :func:`butter_sos`'s.

    Four band-pass sections with zeros b = (b0, 0, −b0), b0 = 1 after the first (the
    gain's), and two low-pass sections with b2 = b0: exactly, as the design writes them.
    """
    if band.shape[0] != 4 or low.shape[0] != 2:
        return False
    for s in range(4):
        if band[s, 1] != 0.0 or band[s, 2] != -band[s, 0] or (s > 0 and band[s, 0] != 1.0):
            return False
    return low[0, 2] == low[0, 0] and low[1, 2] == low[1, 0]


@kernel()
def _envelope_4_2(band, low, x, zi_band, zi_low, first, step):
    """:func:`_envelope_kernel` of the envelope's sections (:func:`_is_envelope`), unrolled.

    The same envelope to the bit with fewer operations, by exact identities only, no
    reassociation: 1·v = v and b2·v = −(b0·v) for b2 = −b0 (IEEE products are exact in
    sign, and round to nearest is symmetric), b2·v = b0·v where b2 = b0, and each
    band-pass state kept negated (w = −z), which turns z0 = 0·v − a1·y + z1 into
    w0 = a1·y + w1 and z1 = −b0·v − a2·y into w1 = b0·v + a2·y. Those last two can differ
    from the loop's only in the sign of a zero (0·v is ±0), and a zero's sign never
    changes a sum or product that is not zero; the band-pass output is rectified, which
    drops any such sign, so every envelope sample is the loop's bit for bit (states
    written back un-negated). The low-pass keeps the loop's arithmetic term for term,
    less the repeated product. Coefficients and states are locals, held in registers:
    6 sections cost 37 floating-point operations a sample instead of 54, and the
    band-pass recurrence is 3 operations long instead of 4 (the loop was 0.8 s of the
    offline hour's 9.6 under cProfile, issue 22). ``test/test_rhythm.py`` keeps the loop.
    """
    n = len(x)
    out = np.empty(max(0, (n - first + step - 1) // step))
    g0, p4, p5 = band[0, 0], band[0, 4], band[0, 5]
    q4, q5, r4, r5, s4, s5 = band[1, 4], band[1, 5], band[2, 4], band[2, 5], band[3, 4], \
        band[3, 5]
    t0, t1, t4, t5 = low[0, 0], low[0, 1], low[0, 4], low[0, 5]
    u0, u1, u4, u5 = low[1, 0], low[1, 1], low[1, 4], low[1, 5]
    pa, pb, qa, qb = -zi_band[0, 0], -zi_band[0, 1], -zi_band[1, 0], -zi_band[1, 1]
    ra, rb, sa, sb = -zi_band[2, 0], -zi_band[2, 1], -zi_band[3, 0], -zi_band[3, 1]
    ta, tb, ua, ub = zi_low[0, 0], zi_low[0, 1], zi_low[1, 0], zi_low[1, 1]
    j, keep = 0, first              # the next output and the input sample it is taken at
    for k in range(n):
        g = g0 * x[k]               # band-pass: y = b0·v − w0, w0 = a1·y + w1, w1 = b0·v + a2·y
        y = g - pa
        pa = p4 * y + pb
        pb = g + p5 * y
        g = y
        y = g - qa
        qa = q4 * y + qb
        qb = g + q5 * y
        g = y
        y = g - ra
        ra = r4 * y + rb
        rb = g + r5 * y
        g = y
        y = g - sa
        sa = s4 * y + sb
        sb = g + s5 * y
        v = abs(y)                  # low-pass: the loop's arithmetic, b0·v taken once
        g = t0 * v
        y = g + ta
        ta = t1 * v - t4 * y + tb
        tb = g - t5 * y
        v = y
        g = u0 * v
        y = g + ua
        ua = u1 * v - u4 * y + ub
        ub = g - u5 * y
        if k == keep:
            out[j] = y
            j += 1
            keep += step
    zi_band[0, 0], zi_band[0, 1], zi_band[1, 0], zi_band[1, 1] = -pa, -pb, -qa, -qb
    zi_band[2, 0], zi_band[2, 1], zi_band[3, 0], zi_band[3, 1] = -ra, -rb, -sa, -sb
    zi_low[0, 0], zi_low[0, 1], zi_low[1, 0], zi_low[1, 1] = ta, tb, ua, ub
    return out


def rhythm_envelope(y: np.ndarray, *, sr: int = WORKING_SR) -> tuple[np.ndarray, int]:
    """Return the rhythm envelope of a whole utterance and its rate [shape=(m,)], Hz."""
    y = np.asarray(y)
    if y.ndim != 1:
        raise ParameterError(f'y must be mono [shape=(n_samples,)], got shape {y.shape}')
    stream = RhythmEnvelope(sr=sr)
    # pushed in blocks (the stream is exact across pushes) so float64 temporaries stay a
    # few MB; a last block shorter than one envelope step joins the one before it
    edges = list(range(1 << 20, len(y) - stream._step, 1 << 20))
    return np.concatenate([stream.push(b) for b in np.split(y, edges)]), stream.rate


def rhythm_vector(envelope: np.ndarray, rate: float, start_s: float, end_s: float, *,
                  n_bands: int = N_BANDS,
                  band_range_hz: tuple[float, float] = BAND_RANGE_HZ) -> np.ndarray:
    """Return eq. 8's rhythm vector of the span [start_s, end_s) [shape=(n_bands,)].

    :func:`rhythm_vectors` of the one span, to the bit, with its sample indices and FFT
    size taken as Python scalars: the live chain asks for one span at each unit
    selection, where the arrays' wrappers cost more than the indices (bench_streaming,
    issue 22).
    """
    env = np.asarray(envelope, dtype=np.float64).reshape(-1)
    lo, hi = band_range_hz
    if n_bands < 1 or not 0 <= lo < hi <= rate / 2:
        raise ParameterError(f'need n_bands >= 1 (got {n_bands}) and 0 <= {lo} < {hi} <= '
                             f'rate/2 = {rate / 2}')
    i0 = _sample_index(float(start_s), rate, len(env))
    i1 = max(_sample_index(float(end_s), rate, len(env)), i0)
    n_fft = max(MIN_FFT, 1 << (max(i1 - i0, 1) - 1).bit_length())
    return _span_energies(env, i0, i1, n_fft, rate, n_bands, lo, hi)


def _sample_index(t_s: float, rate: float, n: int) -> int:
    """:func:`~gesture_synth.audio.speech_activity.sample_index` of one time, as an int.

    ``round`` rounds half to even, as ``np.rint`` does.
    """
    return min(max(round(t_s * rate), 0), n)


def rhythm_vectors(envelope: np.ndarray, rate: float, starts_s, ends_s, *,
                   n_bands: int = N_BANDS,
                   band_range_hz: tuple[float, float] = BAND_RANGE_HZ) -> np.ndarray:
    """Return eq. 8's rhythm vector of many spans at once [shape=(n_spans, n_bands)].

    Parameters
    ----------
    envelope : np.ndarray [shape=(m,)]
        From :func:`rhythm_envelope` (or a stream).
    rate : float
        Envelope rate [Hz].
    starts_s, ends_s : array_like [shape=(n_spans,), s]
        Span limits; clipped to the envelope. Empty or flat spans give uniform vectors.
    n_bands : int
        d, the number of equal-width bands over ``band_range_hz``.

    Returns
    -------
    np.ndarray
        Non-negative, finite rows that each sum to 1.
    """
    env = np.asarray(envelope, dtype=np.float64).reshape(-1)
    starts = np.atleast_1d(np.asarray(starts_s, dtype=np.float64))
    ends = np.atleast_1d(np.asarray(ends_s, dtype=np.float64))
    lo, hi = band_range_hz
    if starts.shape != ends.shape or n_bands < 1 or not 0 <= lo < hi <= rate / 2:
        raise ParameterError(f'need starts and ends of one shape ({starts.shape} vs '
                             f'{ends.shape}), n_bands >= 1 (got {n_bands}) and 0 <= '
                             f'{lo} < {hi} <= rate/2 = {rate / 2}')
    i0, i1 = sample_index(starts, rate, len(env)), sample_index(ends, rate, len(env))
    i1 = np.maximum(i1, i0)
    n_fft = np.maximum(MIN_FFT, 2 ** np.ceil(np.log2(np.maximum(i1 - i0, 1)))).astype(int)
    if len(n_fft) == 1:       # the live chain's one span: no grouping by FFT size
        return _band_energies(env, i0, i1, int(n_fft[0]), rate, n_bands, lo, hi)
    out = np.empty((len(starts), n_bands))
    for size in np.unique(n_fft):
        rows = np.flatnonzero(n_fft == size)
        out[rows] = _band_energies(env, i0[rows], i1[rows], int(size), rate, n_bands, lo, hi)
    return out


def _band_energies(env, i0, i1, n_fft, rate, n_bands, lo, hi):
    """Tapered power spectra of the spans, summed per band and normalised."""
    segments = _tapered_segments(env, i0, i1, n_fft)
    power = np.abs(rfft_rows(segments)) ** 2
    energy = power @ _band_members(n_fft, float(rate), n_bands, float(lo), float(hi))
    total = energy.sum(axis=1, keepdims=True)
    flat = total[:, 0] <= 1e-20 * np.maximum(1.0, np.sum(segments ** 2, axis=1))
    energy[flat] = 1.0
    total[flat] = n_bands
    return energy / total


def _span_energies(env, i0: int, i1: int, n_fft: int, rate, n_bands: int, lo, hi):
    """:func:`_band_energies` of one span [shape=(n_bands,)], its sums taken as scalars."""
    segment = _tapered_segments(env, np.array([i0]), np.array([i1]), n_fft)
    power = np.abs(rfft_rows(segment)) ** 2
    energy = (power @ _band_members(n_fft, float(rate), n_bands, float(lo), float(hi)))[0]
    total = energy.sum()
    if total <= 1e-20 * max(1.0, np.sum(segment ** 2)):
        return np.full(n_bands, 1.0 / n_bands)
    return energy / total


@functools.lru_cache(maxsize=64)
def _band_members(n_fft: int, rate: float, n_bands: int, lo: float, hi: float) -> np.ndarray:
    """Return which rfft bin falls in which band [shape=(n_fft // 2 + 1, n_bands), 0/1].

    Kept per FFT size: the live chain asks for one span's vector at a time, and building
    this matrix cost as much as the span's FFT (bench_streaming).
    """
    freqs = np.fft.rfftfreq(n_fft, d=1.0 / rate)
    band = np.floor((freqs - lo) / (hi - lo) * n_bands).astype(int)
    member = (band[:, None] == np.arange(n_bands)[None, :]) & (freqs[:, None] < hi)
    out = member.astype(np.float64)
    out.flags.writeable = False
    return out


@kernel('f8[::1], i8[::1], i8[::1], i8')
def _tapered_segments(env, i0, i1, n_fft):
    """Mean-removed, sin²-tapered spans, zero-padded to n_fft [shape=(n_spans, n_fft)]."""
    out = np.zeros((len(i0), n_fft))
    for r in range(len(i0)):
        n = i1[r] - i0[r]
        if n == 0:
            continue
        mean = 0.0
        for j in range(n):
            mean += env[i0[r] + j]
        mean /= n
        for j in range(n):
            taper = np.sin(np.pi * (j + 0.5) / n) ** 2
            out[r, j] = (env[i0[r] + j] - mean) * taper
    return out
