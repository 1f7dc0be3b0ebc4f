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

"""YIN fundamental-frequency estimation (de Cheveigné & Kawahara 2002; paper §2.1, eq. 2–3).

Frame k covers samples ``[k·hop, k·hop + frame_length)`` with no padding, so a frame exists
only once its whole window has arrived and a streaming extractor reproduces the batch result
exactly. Inside a frame, the difference function integrates over the first ``win_length``
samples (default ``frame_length // 2`` = 25 ms, as librosa's ``yin``) for lags up to
``ceil(sr / fmin)``, so that every lag stays inside the frame.

The difference function (eq. 2) is computed from an FFT cross-correlation and running
energies, ``e(τ) = E(0) + E(τ) − 2 r(τ)``. With the default grid (window = 2 hops,
integration window = hop) the spectrum of each frame is the sum of the spectra of two
consecutive hop-long blocks, so each block is transformed once and reused by two frames.
The per-frame decisions (cumulative-mean-normalised difference, absolute threshold, the
local minimum after it, parabolic refinement and eq. 3's confidence) run in a numba kernel.

**Speed** (issue 22). The sums of a frame are serial, never reassociated, so that a frame's
numbers do not depend on where its samples sit in memory (block by block or whole). A
serial sum waits on its previous term, so the kernels sum several of them side by side,
each term by term as alone: the window statistics of four frames, the running energies
of four, the autocorrelations of eight lags. The kernels release the GIL, and a long
analysis (:data:`SPLIT_FRAMES` frames or more: a file) runs its second half on a helper
thread (:func:`helper_pool`): a frame depends on its own window and the running peak
only, so the halves give the one-thread numbers. Both are checked to the bit against the
forms they replaced (``test/test_pitch_reference.py``).

**Voicing.** YIN's absolute threshold on d'(τ) alone calls a frame voiced only when its
first 25 ms are almost exactly periodic, which misses most of the voiced frames that Praat
finds in real speech (breathy, creaky and rapidly gliding voice). The voiced/unvoiced
decision therefore follows Boersma (1993, "Accurate short-term analysis of the fundamental
frequency and the harmonics-to-noise ratio of a sampled sound", IFA Proceedings 17), the
method behind Praat's ``To Pitch (ac)``, evaluated on the same frame:

* the *strength* of a period τ is the normalised autocorrelation of the mean-removed,
  Hann-windowed frame, divided by the window's own normalised autocorrelation,
  ``s(τ) = r_xw(τ) / (r_xw(0) r_w(τ))``, at its local maximum nearest τ (parabolic peak);
  it is centred on the frame and uses all of it, whereas d' integrates over its first half;
* τ* is YIN's dip where d' reaches the threshold; elsewhere the peak of s with the best
  ``s + octave_cost · log2(f)`` among the peaks nearest the lowest dips of d' (a short
  search instead of the whole autocorrelation, which would double the cost);
* a frame is voiced when ``s(τ*) > θ_v + max(0, 2 − A / (θ_s P_k / (1 + θ_v)))``, with
  θ_v the voicing threshold, θ_s the silence threshold and A the frame's local peak
  amplitude (mean-removed, windowed, within half a longest period of the centre): Praat's
  strength of the unvoiced candidate.

**Level.** Praat takes θ_s of the peak of the whole recording, which a stream cannot know in
advance. Here P_k is the *running peak*: the largest |y| from the first sample to the end of
frame k's window, and at least ``PEAK_FLOOR`` (0.01, −40 dBFS). It needs no lookahead, so a
stream that carries this one number across chunks reproduces the batch exactly, and the
decisions do not depend on the input's gain wherever the running peak is above the floor
(espeak-ng speech at 1×, 0.25× and 0.1× gives the same voicing). The floor keeps digital
silence, dither and hum unvoiced while a stream has not yet carried speech: a frame whose
local peak stays below θ_s · PEAK_FLOOR (−70 dBFS) is never voiced. Until the input reaches
its loudest, P_k is below Praat's peak and quiet frames (breath, room noise with a period)
can come out voiced where Praat calls them unvoiced; a single click louder than the speech
lowers the voicing of everything after it, as it does in Praat.

Praat then smooths the decisions with a Viterbi path over the candidates, but scales its
transition costs by 10 ms / time step, so at the 25 ms step they are small (a voicing
switch costs 0.056). Every decision here depends on its own frame and the running peak
only, so a stream that keeps less than one window of audio and that peak reproduces it
exactly.
"""

import concurrent.futures
import dataclasses
import functools
import logging
import math
import os
import threading

import numpy as np

from gesture_synth.audio.fft import irfft_rows, rfft_rows
from gesture_synth.errors import ParameterError
from gesture_synth.kernels import kernel
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, WORKING_SR, n_prosody_frames

logger = logging.getLogger(__name__)

#: Default pitch search range for speech [Hz].
FMIN_HZ = 60.0
FMAX_HZ = 500.0
#: YIN's absolute threshold on the normalised difference (de Cheveigné & Kawahara, step 4).
THRESHOLD = 0.1
#: Least autocorrelation strength of a voiced frame, θ_v (Praat's default, Boersma 1993).
VOICING_THRESHOLD = 0.45
#: Peak amplitude, relative to the running peak of the input, below which frames turn
#: unvoiced, θ_s (Praat's, relative to the recording's peak).
SILENCE_THRESHOLD = 0.03
#: Least running peak [fraction of full scale] that θ_s is taken of (−40 dBFS): frames whose
#: local peak stays below θ_s × PEAK_FLOOR (−70 dBFS) are never voiced, so that digital
#: silence, dither or hum of a stream that has not yet carried speech stay unvoiced.
PEAK_FLOOR = 0.01
#: Strength bonus per octave of frequency when choosing among periods (Praat's default).
OCTAVE_COST = 0.01
#: How many of the lowest dips of d' seed the search for τ* where none reaches the threshold.
N_CANDIDATES = 3
#: Frames per FFT batch: keeps the working set in cache without a Python loop per frame
#: (128 frames: the rows, spectra and correlations take 0.3 MB each; 512 were 10 % slower).
_BATCH = 128
#: Least number of frames that :func:`yin` splits over two threads: offline analyses (a
#: file's 65 s blocks are 2600 frames); a live push of a frame or two stays on its thread.
SPLIT_FRAMES = 1024
#: The executor of :func:`helper_pool` (None: not made yet; False: one CPU, no helpers).
_POOL = None
_POOL_LOCK = threading.Lock()


@dataclasses.dataclass(frozen=True)
class PitchTrack:
    """The per-frame YIN result.

    Attributes
    ----------
    f0_hz : np.ndarray [shape=(n_frames,), Hz]
        Fundamental frequency from the parabolically refined lag, within [fmin, fmax];
        0 where unvoiced.
    lag : np.ndarray [shape=(n_frames,), samples, int]
        τ*, the integer lag of the selected period: YIN's first local minimum of d' below
        the threshold; where no dip reaches it, the autocorrelation peak of best strength
        after octave cost, searched from the lowest dips of d' (see the module notes).
    confidence : np.ndarray [shape=(n_frames,)]
        Eq. 3, ``1 − e(τ*) / ((1/τ*) Σ_{i=1..τ*} e(i))`` = 1 − d'(τ*); 0 for digital silence.
    strength : np.ndarray [shape=(n_frames,)]
        Boersma's windowed, normalised autocorrelation at its peak nearest τ*, at most 1;
        0 where it is not evaluated: digital silence, and frames too quiet for any strength
        to beat the unvoiced candidate.
    voiced : np.ndarray [shape=(n_frames,), bool]
        True where the strength beats that of the unvoiced candidate (voicing threshold,
        raised for frames whose peak amplitude nears the silence threshold).
    """

    f0_hz: np.ndarray
    lag: np.ndarray
    confidence: np.ndarray
    strength: np.ndarray
    voiced: np.ndarray


def lag_range(sr: int, fmin: float, fmax: float) -> tuple[int, int]:
    """Return the lag search range [tau_min, tau_max] in samples for [fmin, fmax] Hz."""
    return max(2, int(np.floor(sr / fmax))), int(np.ceil(sr / fmin))


def validate_pitch_args(sr: int, fmin: float, fmax: float, threshold: float,
                        frame_length: int, win_length: int, *,
                        voicing_threshold: float = VOICING_THRESHOLD,
                        silence_threshold: float = SILENCE_THRESHOLD) -> None:
    """Raise ParameterError unless the pitch range and thresholds fit the frame."""
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise ParameterError(f'sr={sr!r} must be a positive integer sample rate, e.g. 16000')
    if not 0 < fmin < fmax < sr / 2:
        raise ParameterError(f'need 0 < fmin < fmax < sr/2, got fmin={fmin}, fmax={fmax}, '
                             f'sr={sr}; for speech use fmin=60, fmax=500')
    if not 0 < threshold < 1:
        raise ParameterError(f'threshold={threshold} must be in (0, 1); YIN uses 0.1')
    if not 0 < voicing_threshold < 1:
        raise ParameterError(f'voicing_threshold={voicing_threshold} must be in (0, 1); '
                             'Praat uses 0.45')
    if not 0 <= silence_threshold < 1:
        raise ParameterError(f'silence_threshold={silence_threshold} must be in [0, 1) of '
                             'the running peak; Praat uses 0.03')
    if not 0 < win_length < frame_length:
        raise ParameterError(f'win_length={win_length} must be in (0, frame_length='
                             f'{frame_length}); use frame_length // 2')
    tau_min, tau_max = lag_range(sr, fmin, fmax)
    if win_length + tau_max > frame_length:
        lowest = sr / (frame_length - win_length)
        raise ParameterError(f'fmin={fmin} Hz needs lags up to {tau_max} samples, more than '
                             f'the {frame_length - win_length} that fit a frame of '
                             f'{frame_length} with win_length={win_length}; use '
                             f'fmin >= {np.ceil(lowest):.0f} Hz')
    if tau_max <= tau_min:
        raise ParameterError(f'fmin={fmin}, fmax={fmax} leave no lag to search at sr={sr}')


def difference_function(y: np.ndarray, n_frames: int, *, tau_max: int,
                        frame_length: int = FRAME_LENGTH, hop_length: int = HOP_LENGTH,
                        win_length: int = FRAME_LENGTH // 2) -> np.ndarray:
    """Return eq. 2, e_k(τ) for τ = 0..tau_max [shape=(n_frames, tau_max + 1)].

    ``e_k(τ) = Σ_{j<W} (x[j] − x[j+τ])²`` with x the samples of frame k and W = win_length.
    """
    y = np.asarray(y)      # each batch in float64, not a float64 copy of the whole utterance
    n_fft = _fft_length(frame_length, win_length, tau_max)
    blocks = frame_length == 2 * hop_length and win_length == hop_length
    if 0 < n_frames <= _BATCH:    # one batch (a stream's frame): no copy into the output
        seg = np.asarray(y[:(n_frames - 1) * hop_length + frame_length], np.float64)
        return _difference_batch(seg, n_frames, tau_max, frame_length, hop_length,
                                 win_length, n_fft, blocks)
    out = np.empty((n_frames, tau_max + 1))
    # the batches' FFT rows, spectra and correlations, allocated once (a fresh 3 MB array
    # per batch cost its page faults: a tenth of the difference function, issue 22)
    buffers = (np.zeros((_BATCH + 1, n_fft)), np.empty((_BATCH + 1, n_fft // 2 + 1), complex),
               np.empty((_BATCH, n_fft))) if blocks else None
    for k0 in range(0, n_frames, _BATCH):
        k1 = min(n_frames, k0 + _BATCH)
        seg = np.asarray(y[k0 * hop_length:(k1 - 1) * hop_length + frame_length], np.float64)
        _difference_batch(seg, k1 - k0, tau_max, frame_length, hop_length, win_length, n_fft,
                          blocks, out[k0:k1], buffers)
    return out


def _fft_length(frame_length: int, win_length: int, tau_max: int) -> int:
    """Return an FFT size with no circular wrap into lags 0..tau_max."""
    return max(frame_length, _next_smooth(win_length + tau_max))


@functools.lru_cache(maxsize=64)
def _next_smooth(n: int) -> int:
    """Return the least 5-smooth integer >= n (2^a 3^b 5^c: the sizes pocketfft is fast at).

    The same length ``scipy.fft.next_fast_len(n, real=True)`` gives; numpy's FFT (pocketfft
    too) is used so that a fresh process does not import scipy (0.2-0.7 s, issue 22).
    Kept per n: the live chain asks for it every 25 ms frame.
    """
    best = 1 << max(0, int(n - 1).bit_length())   # a power of 2 >= n bounds the search
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


def _difference_batch(seg, n, tau_max, frame_length, hop_length, win_length, n_fft, blocks,
                      out=None, buffers=None):
    """Return e(τ) of the n frames that start in seg [shape=(n, tau_max + 1)].

    Written into ``out`` if given; ``buffers`` (FFT rows zero past the hop, spectra,
    correlations; at least n + 1, n + 1 and n rows) are used in place of fresh arrays.
    """
    if blocks:
        # frame k = block k ++ block k+1: its spectrum is F_k + exp(-2πi f·hop/N) F_{k+1}.
        if buffers is None:
            padded, spec, corr = np.zeros((n + 1, n_fft)), None, None
        else:
            padded, spec, corr = buffers[0][:n + 1], buffers[1][:n + 1], buffers[2][:n]
        padded[:, :hop_length] = seg[:(n + 1) * hop_length].reshape(n + 1, hop_length)
        spec = rfft_rows(padded, spec)
        _block_cross_spectrum(spec, _block_shift(spec.shape[1], hop_length, n_fft))
        corr = irfft_rows(spec[:n], n_fft, corr)
    else:
        frames = np.lib.stride_tricks.sliding_window_view(seg, frame_length)[::hop_length][:n]
        head = np.fft.rfft(frames[:, :win_length], n_fft)
        corr = irfft_rows(np.conj(head) * np.fft.rfft(frames, n_fft), n_fft)
    out = np.empty((n, tau_max + 1)) if out is None else out
    _energy_terms(seg, tau_max, hop_length, win_length, corr, out)
    return out


@functools.lru_cache(maxsize=8)
def _block_shift(n_bins: int, hop_length: int, n_fft: int) -> np.ndarray:
    """Return exp(-2πi f·hop/N) of the rfft bins, the delay of a frame's second block.

    Kept per size: the live chain analyses one frame per 25 ms push, and this vector cost
    as much as the frame's FFTs (bench_streaming).
    """
    shift = np.exp(-2j * np.pi * np.arange(n_bins) * hop_length / n_fft)
    if 2 * hop_length == n_fft:
        shift = np.rint(shift.real) + 0j
    shift.flags.writeable = False
    return shift


@kernel('c16[:,::1], c16[::1]', readonly=('shift',), nogil=True)
def _block_cross_spectrum(spec, shift):
    """Overwrite row k of spec with conj(F_k) · (F_k + shift · F_{k+1}), k < len(spec) − 1.

    In place, in one pass: row k is read before it is written, row k + 1 after.
    """
    n, m = spec.shape[0] - 1, spec.shape[1]
    for k in range(n):
        for f in range(m):
            a = spec[k, f]
            spec[k, f] = a.conjugate() * (a + shift[f] * spec[k + 1, f])


@kernel('f8[::1], i8, i8, i8, f8[:,::1], f8[:,::1]', readonly=('seg', 'corr'), nogil=True)
def _energy_terms(seg, tau_max, hop, win, corr, out):
    """Turn r(τ) into e(τ) = E(0) + E(τ) − 2 r(τ) in out, E(τ) the energy of x[τ:τ+W].

    Four frames side by side, each one's running energy summed term by term as one frame
    alone sums it (the serial sums, not the arithmetic, bounded this kernel; issue 22).
    """
    n = out.shape[0]
    k = 0
    while k + 4 <= n:
        # views: indices known >= 0, no negative-index wrap per load
        x0, x1 = seg[k * hop:], seg[(k + 1) * hop:]
        x2, x3 = seg[(k + 2) * hop:], seg[(k + 3) * hop:]
        c0, c1, c2, c3 = corr[k], corr[k + 1], corr[k + 2], corr[k + 3]
        o0, o1, o2, o3 = out[k], out[k + 1], out[k + 2], out[k + 3]
        a0 = a1 = a2 = a3 = 0.0
        for j in range(win):
            a0 += x0[j] * x0[j]
            a1 += x1[j] * x1[j]
            a2 += x2[j] * x2[j]
            a3 += x3[j] * x3[j]
        z0, z1, z2, z3 = a0, a1, a2, a3
        for tau in range(tau_max + 1):
            if tau > 0:
                a0 += x0[tau + win - 1] ** 2 - x0[tau - 1] ** 2
                a1 += x1[tau + win - 1] ** 2 - x1[tau - 1] ** 2
                a2 += x2[tau + win - 1] ** 2 - x2[tau - 1] ** 2
                a3 += x3[tau + win - 1] ** 2 - x3[tau - 1] ** 2
            v0 = z0 + a0 - 2.0 * c0[tau]
            v1 = z1 + a1 - 2.0 * c1[tau]
            v2 = z2 + a2 - 2.0 * c2[tau]
            v3 = z3 + a3 - 2.0 * c3[tau]
            o0[tau] = v0 if v0 > 0.0 else 0.0
            o1[tau] = v1 if v1 > 0.0 else 0.0
            o2[tau] = v2 if v2 > 0.0 else 0.0
            o3[tau] = v3 if v3 > 0.0 else 0.0
        k += 4
    for k in range(k, n):
        x = seg[k * hop:]
        energy = 0.0
        for j in range(win):
            energy += x[j] * x[j]
        e0 = energy
        for tau in range(tau_max + 1):
            if tau > 0:
                energy += x[tau + win - 1] ** 2 - x[tau - 1] ** 2
            value = e0 + energy - 2.0 * corr[k, tau]
            out[k, tau] = value if value > 0.0 else 0.0


@functools.lru_cache(maxsize=8)
def hann_window(frame_length: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the Hann window of Boersma (1993) and its normalised autocorrelation.

    ``w[i] = 0.5 − 0.5 cos(2π (i + 1) / (N + 1))`` for i = 0..N−1, N = frame_length, and
    ``r_w(τ) = Σ_j w[j] w[j+τ] / Σ_j w[j]²`` [both shape=(frame_length,)].
    """
    window = np.hanning(frame_length + 2)[1:-1]
    window_ac = np.correlate(window, window, 'full')[frame_length - 1:]
    window_ac = window_ac / window_ac[0]
    window.setflags(write=False)
    window_ac.setflags(write=False)
    return window, window_ac


@kernel()
def _cmnd(diff_k, cmnd):
    """Fill cmnd with d'(τ) of one frame (eq. 2 normalised by its cumulative mean)."""
    cmnd[0] = 1.0
    total = 0.0
    for tau in range(1, len(cmnd)):
        total += diff_k[tau]
        cmnd[tau] = diff_k[tau] * tau / total if total > 0.0 else 1.0


@kernel(fastmath={'contract'})
def _dot(x, tau):
    """Σ_j x[j] x[j+τ], summed in order.

    Not reassociated: a vectorised sum's rounding depends on where the array sits in
    memory (its peeled head), so a block-wise analysis and the whole-utterance one gave f0
    values apart in the last bit in one CI run of test_synthesis's block-wise test.
    """
    acc = 0.0
    lagged = x[tau:]
    for j in range(len(x) - tau):
        acc += x[j] * lagged[j]
    return acc


#: How many lags :func:`_dots` sums side by side.
_LAGS = 8


@kernel(fastmath={'contract'})
def _dots(x, tau, out):
    """Write Σ_j x[j] x[j+τ+i] into out[i] for i = 0..7, each summed in order as :func:`_dot`.

    Each of the eight is the serial sum of one lag, term by term as :func:`_dot` adds them
    (not reassociated); they run side by side because a serial sum waits on its previous
    term (a fused multiply-add's latency) where eight fill the processor: eight lags cost
    about what one did (issue 22: the strengths were a third of YIN's decisions).
    Needs τ + 7 <= len(x).
    """
    n = len(x)
    common = n - tau - 7
    lagged = x[tau:]            # indices known >= 0: no negative-index wrap per load
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    for j in range(common):
        xj = x[j]
        a0 += xj * lagged[j]
        a1 += xj * lagged[j + 1]
        a2 += xj * lagged[j + 2]
        a3 += xj * lagged[j + 3]
        a4 += xj * lagged[j + 4]
        a5 += xj * lagged[j + 5]
        a6 += xj * lagged[j + 6]
        a7 += xj * lagged[j + 7]
    for j in range(common, n - tau):        # the longer sums' last terms, in order
        xj = x[j]
        a0 += xj * lagged[j]
        if j + 1 < n - tau:
            a1 += xj * lagged[j + 1]
        if j + 2 < n - tau:
            a2 += xj * lagged[j + 2]
        if j + 3 < n - tau:
            a3 += xj * lagged[j + 3]
        if j + 4 < n - tau:
            a4 += xj * lagged[j + 4]
        if j + 5 < n - tau:
            a5 += xj * lagged[j + 5]
        if j + 6 < n - tau:
            a6 += xj * lagged[j + 6]
    out[0], out[1], out[2], out[3] = a0, a1, a2, a3
    out[4], out[5], out[6], out[7] = a4, a5, a6, a7


@kernel()
def _autocorr(xw, energy, window_ac, cache, dots, tau):
    """Boersma's s(τ) = r_xw(τ) / (r_xw(0) r_w(τ)) of the windowed frame xw, memoised.

    A lag not yet known is computed with seven neighbours (:func:`_dots`), those the climb
    of :func:`_nearest_peak` asks for next: above τ where it comes from below, below where
    it comes from above, else τ − 3 .. τ + 4. Every s(τ) is the same number whichever
    block computed it.
    """
    if np.isnan(cache[tau]):
        last = min(len(cache), len(xw)) - _LAGS     # the highest first lag of a block
        if last < 0 or tau > last + _LAGS - 1:      # a frame too short for a block
            cache[tau] = _dot(xw, tau) / (energy * window_ac[tau])
            return cache[tau]
        if tau > 0 and not np.isnan(cache[tau - 1]):
            start = tau
        elif tau + 1 < len(cache) and not np.isnan(cache[tau + 1]):
            start = tau - _LAGS + 1
        else:
            start = tau - _LAGS // 2 + 1
        start = min(max(start, 0), last)
        _dots(xw, start, dots)
        for i in range(_LAGS):
            cache[start + i] = dots[i] / (energy * window_ac[start + i])
    return cache[tau]


@kernel()
def _nearest_peak(xw, energy, window_ac, cache, dots, tau, lo, hi):
    """Climb s(τ) from tau to a local maximum in [lo, hi]; return (lag, refined lag, s)."""
    here = _autocorr(xw, energy, window_ac, cache, dots, tau)
    while True:
        if tau < hi and _autocorr(xw, energy, window_ac, cache, dots, tau + 1) > here:
            tau += 1
        elif tau > lo and _autocorr(xw, energy, window_ac, cache, dots, tau - 1) > here:
            tau -= 1
        else:
            break
        here = cache[tau]
    a = _autocorr(xw, energy, window_ac, cache, dots, tau - 1)
    c = _autocorr(xw, energy, window_ac, cache, dots, tau + 1)
    den = a - 2.0 * here + c
    shift, peak = 0.0, here
    if den < 0.0:
        shift = min(0.5, max(-0.5, 0.5 * (a - c) / den))
        peak = here - 0.25 * (a - c) * shift
    if peak > 1.0:  # short windows overshoot 1; reflect as Praat does
        peak = 1.0 / peak
    return tau, tau + shift, peak


@kernel(fastmath={'contract'})
def _window_stats(y, start, hop, window, half_peak, stats):
    """Write (mean, energy, local peak) of the frames at start + i·hop into stats[i].

    Of the mean-removed, windowed frame ``xw = (y[s:s+N] − mean) · window``: the energy
    Σ xw², and the largest |xw| within half_peak of the centre. Each sum is summed in
    order, not reassociated (see :func:`_dots`): y[start:] lies elsewhere in memory in a
    block than in the whole utterance. Four frames (len(stats) == 4) are summed side by
    side, each frame's sums term by term as one frame alone sums them (the serial sums of
    800 terms took half of YIN's decisions, issue 22); fewer, one at a time.
    """
    n = len(window)
    lo, hi = max(0, n // 2 - half_peak), min(n, n // 2 + half_peak)
    if stats.shape[0] == 4:
        # views: indices known >= 0, no negative-index wrap per load
        y0, y1 = y[start:start + n], y[start + hop:start + hop + n]
        y2, y3 = y[start + 2 * hop:start + 2 * hop + n], y[start + 3 * hop:start + 3 * hop + n]
        m0 = m1 = m2 = m3 = 0.0
        for j in range(n):
            m0 += y0[j]
            m1 += y1[j]
            m2 += y2[j]
            m3 += y3[j]
        m0 /= n
        m1 /= n
        m2 /= n
        m3 /= n
        e0 = e1 = e2 = e3 = 0.0
        for j in range(n):
            w = window[j]
            v0 = (y0[j] - m0) * w
            v1 = (y1[j] - m1) * w
            v2 = (y2[j] - m2) * w
            v3 = (y3[j] - m3) * w
            e0 += v0 * v0
            e1 += v1 * v1
            e2 += v2 * v2
            e3 += v3 * v3
        p0 = p1 = p2 = p3 = 0.0
        for j in range(lo, hi):
            w = window[j]
            p0 = max(p0, abs((y0[j] - m0) * w))
            p1 = max(p1, abs((y1[j] - m1) * w))
            p2 = max(p2, abs((y2[j] - m2) * w))
            p3 = max(p3, abs((y3[j] - m3) * w))
        stats[0, 0], stats[0, 1], stats[0, 2] = m0, e0, p0
        stats[1, 0], stats[1, 1], stats[1, 2] = m1, e1, p1
        stats[2, 0], stats[2, 1], stats[2, 2] = m2, e2, p2
        stats[3, 0], stats[3, 1], stats[3, 2] = m3, e3, p3
        return
    for i in range(stats.shape[0]):
        frame = y[start + i * hop:start + i * hop + n]
        mean = 0.0
        for j in range(n):
            mean += frame[j]
        mean /= n
        energy = 0.0
        for j in range(n):
            v = (frame[j] - mean) * window[j]
            energy += v * v
        peak = 0.0
        for j in range(lo, hi):
            peak = max(peak, abs((frame[j] - mean) * window[j]))
        stats[i, 0], stats[i, 1], stats[i, 2] = mean, energy, peak


@kernel()
def _lowest_dips(cmnd, tau_min, out):
    """Write the lags of the len(out) lowest local minima of cmnd[tau_min:]; return how many."""
    m, n_out, found = len(cmnd), len(out), 0
    for tau in range(tau_min, m):
        left = cmnd[tau - 1] if tau > tau_min else np.inf
        right = cmnd[tau + 1] if tau + 1 < m else np.inf
        if not (cmnd[tau] < left and cmnd[tau] <= right):
            continue
        if found < n_out:
            out[found] = tau
            found += 1
            continue
        worst = 0
        for i in range(1, n_out):
            if cmnd[out[i]] > cmnd[out[worst]]:
                worst = i
        if cmnd[tau] < cmnd[out[worst]]:
            out[worst] = tau
    return found


#: The argument types of :func:`_yin_decide` after ``diff`` and ``y`` (float64 or float32).
_YIN_TYPES = 'i8, i8, f8, f8, f8, f8, f8, f8[::1], f8[::1], i8, i8, f8, f8, f8, f8'


@kernel(f'f8[:,::1], f8[::1], {_YIN_TYPES}', f'f8[:,::1], f4[::1], {_YIN_TYPES}',
        readonly=('window', 'window_ac'), nogil=True)
def _yin_decide(diff, y, hop, tau_min, threshold, voicing, silence, octave_cost, sr,
                window, window_ac, half_peak, n_candidates, period_min, period_max,
                peak_before, peak_floor):
    """Per frame: d'(τ), τ*, f0, eq. 3's confidence, the strength s(τ*) and the voicing.

    The refined period is clipped to [period_min, period_max] = [sr/fmax, sr/fmin]. The
    silence level of frame k is ``silence · max(P_k, peak_floor)``, P_k the largest of
    peak_before and |y| up to the end of frame k's window. Releases the GIL: the two halves
    of a long analysis are decided on two threads (:func:`yin`).
    """
    n, m = diff.shape
    tau_max = m - 1
    f0 = np.zeros(n)
    lag = np.zeros(n, dtype=np.int64)
    conf = np.zeros(n)
    strength = np.zeros(n)
    voiced = np.zeros(n, dtype=np.bool_)
    cmnd = np.empty(m)
    n_window = len(window)
    xw = np.empty(n_window)
    cache = np.empty(m + 1)
    dots = np.empty(_LAGS)
    stats = np.empty((4, 3))
    dips = np.empty(n_candidates, dtype=np.int64)
    running, scanned = peak_before, 0
    for k in range(n):
        if k % 4 == 0:      # the window statistics of this frame and the next three
            _window_stats(y, k * hop, hop, window, half_peak, stats[:min(4, n - k)])
        mean, energy, peak = stats[k % 4, 0], stats[k % 4, 1], stats[k % 4, 2]
        running = _running_peak(y[scanned:], k * hop + n_window - scanned, running)
        scanned = k * hop + n_window
        level = silence * max(running, peak_floor) / (1.0 + voicing)
        _cmnd(diff[k], cmnd)
        best = -1
        for tau in range(tau_min, m):
            if cmnd[tau] < threshold:
                while tau + 1 < m and cmnd[tau + 1] < cmnd[tau]:
                    tau += 1
                best = tau
                break
        unvoiced = voicing + max(0.0, 2.0 - peak / level) if level > 0.0 else voicing
        # strengths are at most 1: a frame too quiet for any to win is not searched
        search = energy > 0.0 and unvoiced < 1.0
        if search:
            frame = y[k * hop:k * hop + n_window]
            for j in range(n_window):
                xw[j] = (frame[j] - mean) * window[j]
            cache[:] = np.nan
        if best >= 0:
            shift = 0.0
            if best < m - 1:
                a, b, c = cmnd[best - 1], cmnd[best], cmnd[best + 1]
                den = a - 2.0 * b + c
                if den > 0.0:
                    shift = 0.5 * (a - c) / den
            period = best + shift
            if search:
                strength[k] = _nearest_peak(xw, energy, window_ac, cache, dots, best,
                                            tau_min, tau_max)[2]
        else:
            best = tau_min
            for tau in range(tau_min + 1, m):
                if cmnd[tau] < cmnd[best]:
                    best = tau
            period = float(best)
            if search:
                score = -np.inf
                for i in range(_lowest_dips(cmnd, tau_min, dips)):
                    at, refined, value = _nearest_peak(xw, energy, window_ac, cache, dots,
                                                       dips[i], tau_min, tau_max)
                    if value + octave_cost * np.log2(sr / refined) > score:
                        score = value + octave_cost * np.log2(sr / refined)
                        best, period, strength[k] = at, refined, value
        lag[k] = best
        conf[k] = 1.0 - cmnd[best]
        if search and strength[k] > unvoiced:
            voiced[k] = True
            f0[k] = sr / min(max(period, period_min), period_max)
    return f0, lag, conf, strength, voiced


@functools.lru_cache(maxsize=16, typed=True)
def _checked_lags(sr, fmin, fmax, threshold, frame_length, win_length, voicing_threshold,
                  silence_threshold) -> tuple[int, int]:
    """:func:`validate_pitch_args`, then :func:`lag_range`; kept per set of arguments.

    A stream analyses one frame per 25 ms push with the same arguments (bench_streaming,
    issue 22); arguments that fail raise at every call (an exception is not kept), and
    ``typed`` keeps 16000 and 16000.0 apart (a float rate is refused).
    """
    validate_pitch_args(sr, fmin, fmax, threshold, frame_length, win_length,
                        voicing_threshold=voicing_threshold,
                        silence_threshold=silence_threshold)
    return lag_range(sr, fmin, fmax)


def yin(y: np.ndarray, *, sr: int = WORKING_SR, fmin: float = FMIN_HZ,
        fmax: float = FMAX_HZ, threshold: float = THRESHOLD,
        voicing_threshold: float = VOICING_THRESHOLD,
        silence_threshold: float = SILENCE_THRESHOLD, running_peak: float = 0.0,
        frame_length: int = FRAME_LENGTH, hop_length: int = HOP_LENGTH,
        win_length: int | None = None) -> PitchTrack:
    """Track the fundamental frequency of y with YIN, one value per prosody frame.

    Parameters
    ----------
    y : np.ndarray [shape=(n_samples,)]
        Mono audio at ``sr``; float, any scale.
    sr : int
        Sample rate [Hz].
    fmin, fmax : float
        Search range [Hz]; lags ``floor(sr/fmax)`` .. ``ceil(sr/fmin)``.
    threshold : float
        YIN's absolute threshold on the normalised difference d'(τ): its first dip below
        it is the period τ*.
    voicing_threshold : float
        θ_v, the least strength s(τ*) of a voiced frame (Praat: 0.45).
    silence_threshold : float
        θ_s, local peak amplitude around which frames turn unvoiced, as a fraction of the
        running peak: the largest |y| up to the end of the frame's window, at least
        ``PEAK_FLOOR`` (Praat: 0.03 of the whole recording's peak); 0 switches the level
        gate off.
    running_peak : float
        Largest |sample| of the audio before y, for a stream that analyses it in pieces
        (:class:`prosody_stream.StreamingProsody`); 0 for a whole recording.
    frame_length, hop_length : int
        Analysis window and hop [samples]; frame k = ``y[k·hop : k·hop + frame_length]``.
    win_length : int, optional
        Integration window W of eq. 2 [samples]; default ``frame_length // 2``.

    Returns
    -------
    PitchTrack
        f0 (0 where unvoiced), τ*, confidence (eq. 3), strength and the voiced mask, one
        per frame.
    """
    win_length = frame_length // 2 if win_length is None else int(win_length)
    tau_min, tau_max = _checked_lags(sr, fmin, fmax, threshold, frame_length, win_length,
                                     voicing_threshold, silence_threshold)
    y = np.asarray(y)
    if y.ndim != 1:
        raise ParameterError(f'y must be mono [shape=(n_samples,)], got shape {y.shape}')
    if not (math.isfinite(running_peak) and running_peak >= 0):
        raise ParameterError(f'running_peak={running_peak} must be a finite |sample| >= 0; '
                             'use 0 for a whole recording')
    n_frames = n_prosody_frames(len(y), frame_length=frame_length, hop_length=hop_length)
    y = y if y.dtype == np.float32 else np.asarray(y, np.float64)   # float32: no 8 B/sample copy
    args = (tau_min, tau_max, float(threshold), float(voicing_threshold),
            float(silence_threshold), sr, fmin, fmax, frame_length, hop_length, win_length)
    helper = helper_pool() if n_frames >= SPLIT_FRAMES else None
    if helper is None:
        return PitchTrack(*_track(y, n_frames, float(running_peak), *args))
    # frames depend on their own window and the running peak only: the second half goes
    # to the helper thread, from the peak of everything before it (identical to one thread)
    k0 = n_frames // 2
    later = helper.submit(_later_track, y, k0, n_frames - k0, float(running_peak), args)
    try:
        first = _track(y[:(k0 - 1) * hop_length + frame_length], k0, float(running_peak),
                       *args)
    finally:
        second = later.result()
    return PitchTrack(*(np.concatenate(pair) for pair in zip(first, second)))


def _track(y, n_frames, running_peak, tau_min, tau_max, threshold, voicing_threshold,
           silence_threshold, sr, fmin, fmax, frame_length, hop_length, win_length) -> tuple:
    """Return (f0, lag, confidence, strength, voiced) of the frames of y, on this thread."""
    diff = difference_function(y, n_frames, tau_max=tau_max, frame_length=frame_length,
                               hop_length=hop_length, win_length=win_length)
    window, window_ac = hann_window(frame_length)
    return _yin_decide(
        diff, y, hop_length, tau_min, threshold, voicing_threshold, silence_threshold,
        OCTAVE_COST, float(sr), window, window_ac, tau_max // 2 + 1, N_CANDIDATES, sr / fmax,
        sr / fmin, running_peak, PEAK_FLOOR)


def _later_track(y, k0, n_frames, running_peak, args) -> tuple:
    """:func:`_track` of y's frames from k0 on, given the running peak of y before them."""
    hop_length = args[-2]
    start = k0 * hop_length
    return _track(y[start:], n_frames, _running_peak(y, start, running_peak), *args)


@kernel('f4[::1], i8, f8', 'f8[::1], i8, f8', readonly=('y',), nogil=True)
def _running_peak(y, stop, peak):
    """Return the largest of peak and |y[:stop]|, as :func:`_yin_decide` carries it.

    Python's max skips a NaN sample (it keeps the larger so far), so the order does not
    matter: four maxima side by side (a serial compare costs a cycle or two per sample).
    """
    p0 = p1 = p2 = p3 = peak
    quads = stop - stop % 4
    for j in range(0, quads, 4):
        p0 = max(p0, abs(y[j]))
        p1 = max(p1, abs(y[j + 1]))
        p2 = max(p2, abs(y[j + 2]))
        p3 = max(p3, abs(y[j + 3]))
    for j in range(quads, stop):
        p0 = max(p0, abs(y[j]))
    return max(max(p0, p1), max(p2, p3))


def helper_pool():
    """Return the executor of the helper threads of offline analyses, or None on one CPU.

    :func:`yin` gives it the second half of a long analysis, and
    :class:`~gesture_synth.audio.streaming.StreamingProsody` the rhythm envelope of a long
    push beside it: two workers, made as they are first needed. None where this process
    may use one CPU only (``os.sched_getaffinity``), where a second thread only takes turns.
    """
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            try:
                cpus = len(os.sched_getaffinity(0))
            except (AttributeError, OSError):
                cpus = os.cpu_count() or 1
            _POOL = (concurrent.futures.ThreadPoolExecutor(2, thread_name_prefix='analysis')
                     if cpus > 1 else False)
        return _POOL or None


def _forget_helper() -> None:
    """In a forked child: the parent's worker threads are not there (new ones are made)."""
    global _POOL, _POOL_LOCK
    _POOL, _POOL_LOCK = None, threading.Lock()


if hasattr(os, 'register_at_fork'):
    os.register_at_fork(after_in_child=_forget_helper)
