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

"""YIN as it was before issue 22's single-thread and two-thread cuts: the reference.

The difference function and the per-frame decisions of ``gesture_synth.audio.pitch`` at
the commit before they were restructured (frames and lags summed side by side, batch
buffers reused, the kernels releasing the GIL, long analyses split over two threads),
kept verbatim but for the decorators (plain ``numba.njit``) and the FFTs (``np.fft``, which
``audio.fft`` equals to the bit, ``test_fft``), so that the new forms can be checked
against them bit for bit (``test_pitch_reference.py``): ``yin`` here is the old ``pitch.yin``.
With them, prosody's eq. 1 kernel as it was (``_intensity``), whose frames are now summed
four side by side too.
"""

import functools
import math

import numba
import numpy as np

from gesture_synth.audio.pitch import (FMAX_HZ, FMIN_HZ, N_CANDIDATES, OCTAVE_COST, PEAK_FLOOR,
                                       SILENCE_THRESHOLD, THRESHOLD, VOICING_THRESHOLD,
                                       PitchTrack, _checked_lags, _fft_length, hann_window)
from gesture_synth.errors import ParameterError
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, WORKING_SR, n_prosody_frames

#: Frames per FFT batch, as it was.
_BATCH = 512


def rfft_rows(x):
    """``np.fft.rfft`` along the rows (what ``audio.fft.rfft_rows`` was)."""
    return np.fft.rfft(x, axis=-1)


def irfft_rows(spec, n):
    """``np.fft.irfft`` along the rows (what ``audio.fft.irfft_rows`` was)."""
    return np.fft.irfft(spec, n, axis=-1)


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
    for k0 in range(0, n_frames, _BATCH):
        k1 = min(n_frames, k0 + _BATCH)
        seg = np.asarray(y[k0 * hop_length:(k1 - 1) * hop_length + frame_length], np.float64)
        out[k0:k1] = _difference_batch(seg, k1 - k0, tau_max, frame_length, hop_length,
                                       win_length, n_fft, blocks)
    return out


def _difference_batch(seg, n, tau_max, frame_length, hop_length, win_length, n_fft, blocks):
    """Return e(τ) of the n frames that start in seg [shape=(n, tau_max + 1)]."""
    if blocks:
        # frame k = block k ++ block k+1: its spectrum is F_k + exp(-2πi f·hop/N) F_{k+1}.
        padded = np.zeros((n + 1, n_fft))
        padded[:, :hop_length] = seg[:(n + 1) * hop_length].reshape(n + 1, hop_length)
        spec = rfft_rows(padded)
        cross = _block_cross_spectrum(spec, _block_shift(spec.shape[1], hop_length, n_fft))
    else:
        frames = np.lib.stride_tricks.sliding_window_view(seg, frame_length)[::hop_length][:n]
        head = np.fft.rfft(frames[:, :win_length], n_fft)
        cross = np.conj(head) * np.fft.rfft(frames, n_fft)
    corr = irfft_rows(cross, n_fft)
    return _energy_terms(seg, n, tau_max, hop_length, win_length, corr)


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


@numba.njit(cache=True)
def _block_cross_spectrum(spec, shift):
    """conj(F_k) · (F_k + shift · F_{k+1}) for every frame k, in one pass."""
    n, m = spec.shape[0] - 1, spec.shape[1]
    out = np.empty((n, m), dtype=np.complex128)
    for k in range(n):
        for f in range(m):
            a = spec[k, f]
            out[k, f] = a.conjugate() * (a + shift[f] * spec[k + 1, f])
    return out


@numba.njit(cache=True)
def _energy_terms(seg, n, tau_max, hop, win, corr):
    """Turn r(τ) into e(τ) = E(0) + E(τ) − 2 r(τ), E(τ) the energy of x[τ:τ+W]."""
    out = np.empty((n, tau_max + 1))
    for k in range(n):
        s = k * hop
        energy = 0.0
        for j in range(win):
            energy += seg[s + j] * seg[s + j]
        e0 = energy
        for tau in range(tau_max + 1):
            if tau > 0:
                energy += seg[s + tau + win - 1] ** 2 - seg[s + tau - 1] ** 2
            value = e0 + energy - 2.0 * corr[k, tau]
            out[k, tau] = value if value > 0.0 else 0.0
    return out


@numba.njit(cache=True)
def _cmnd(diff_k, cmnd):
    """Fill cmnd with d'(τ) of one frame (eq. 2 normalised by its cumulative mean)."""
    cmnd[0] = 1.0
    total = 0.0
    for tau in range(1, len(cmnd)):
        total += diff_k[tau]
        cmnd[tau] = diff_k[tau] * tau / total if total > 0.0 else 1.0


@numba.njit(cache=True, fastmath={'contract'})
def _dot(x, tau):
    """Σ_j x[j] x[j+τ], summed in order.

    Not reassociated: a vectorised sum's rounding depends on where the array sits in
    memory (its peeled head), so a block-wise analysis and the whole-utterance one gave f0
    values apart in the last bit in one CI run of test_synthesis's block-wise test.
    """
    acc = 0.0
    for j in range(len(x) - tau):
        acc += x[j] * x[j + tau]
    return acc


@numba.njit(cache=True)
def _autocorr(xw, energy, window_ac, cache, tau):
    """Boersma's s(τ) = r_xw(τ) / (r_xw(0) r_w(τ)) of the windowed frame xw, memoised."""
    if np.isnan(cache[tau]):
        cache[tau] = _dot(xw, tau) / (energy * window_ac[tau])
    return cache[tau]


@numba.njit(cache=True)
def _nearest_peak(xw, energy, window_ac, cache, tau, lo, hi):
    """Climb s(τ) from tau to a local maximum in [lo, hi]; return (lag, refined lag, s)."""
    here = _autocorr(xw, energy, window_ac, cache, tau)
    while True:
        if tau < hi and _autocorr(xw, energy, window_ac, cache, tau + 1) > here:
            tau += 1
        elif tau > lo and _autocorr(xw, energy, window_ac, cache, tau - 1) > here:
            tau -= 1
        else:
            break
        here = cache[tau]
    a = _autocorr(xw, energy, window_ac, cache, tau - 1)
    c = _autocorr(xw, energy, window_ac, cache, tau + 1)
    den = a - 2.0 * here + c
    shift, peak = 0.0, here
    if den < 0.0:
        shift = min(0.5, max(-0.5, 0.5 * (a - c) / den))
        peak = here - 0.25 * (a - c) * shift
    if peak > 1.0:  # short windows overshoot 1; reflect as Praat does
        peak = 1.0 / peak
    return tau, tau + shift, peak


@numba.njit(cache=True, fastmath={'contract'})
def _windowed_frame(y, start, window, xw, half_peak):
    """Write the mean-removed, windowed frame into xw; return (energy, local peak).

    Summed in order, not reassociated (see :func:`_dot`): y[start:] lies elsewhere in
    memory in a block than in the whole utterance.
    """
    n = len(window)
    mean = 0.0
    for j in range(n):
        mean += y[start + j]
    mean /= n
    energy = 0.0
    for j in range(n):
        xw[j] = (y[start + j] - mean) * window[j]
        energy += xw[j] * xw[j]
    peak = 0.0
    for j in range(max(0, n // 2 - half_peak), min(n, n // 2 + half_peak)):
        peak = max(peak, abs(xw[j]))
    return energy, peak


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _yin_decide(diff, y, hop, tau_min, threshold, voicing, silence, octave_cost, sr,
                window, window_ac, half_peak, n_candidates, period_min, period_max,
                peak_before, peak_floor):
    """Per frame: d'(τ), τ*, f0, eq. 3's confidence, the strength s(τ*) and the voicing.

    The refined period is clipped to [period_min, period_max] = [sr/fmax, sr/fmin]. The
    silence level of frame k is ``silence · max(P_k, peak_floor)``, P_k the largest of
    peak_before and |y| up to the end of frame k's window.
    """
    n, m = diff.shape
    tau_max = m - 1
    f0 = np.zeros(n)
    lag = np.zeros(n, dtype=np.int64)
    conf = np.zeros(n)
    strength = np.zeros(n)
    voiced = np.zeros(n, dtype=np.bool_)
    cmnd = np.empty(m)
    xw = np.empty(len(window))
    cache = np.empty(m + 1)
    dips = np.empty(n_candidates, dtype=np.int64)
    running, scanned = peak_before, 0
    for k in range(n):
        for j in range(scanned, k * hop + len(window)):
            running = max(running, abs(y[j]))
        scanned = k * hop + len(window)
        level = silence * max(running, peak_floor) / (1.0 + voicing)
        _cmnd(diff[k], cmnd)
        best = -1
        for tau in range(tau_min, m):
            if cmnd[tau] < threshold:
                while tau + 1 < m and cmnd[tau + 1] < cmnd[tau]:
                    tau += 1
                best = tau
                break
        energy, peak = _windowed_frame(y, k * hop, window, xw, half_peak)
        unvoiced = voicing + max(0.0, 2.0 - peak / level) if level > 0.0 else voicing
        # strengths are at most 1: a frame too quiet for any to win is not searched
        search = energy > 0.0 and unvoiced < 1.0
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
                strength[k] = _nearest_peak(xw, energy, window_ac, cache, best, tau_min,
                                            tau_max)[2]
        else:
            best = tau_min
            for tau in range(tau_min + 1, m):
                if cmnd[tau] < cmnd[best]:
                    best = tau
            period = float(best)
            if search:
                score = -np.inf
                for i in range(_lowest_dips(cmnd, tau_min, dips)):
                    at, refined, value = _nearest_peak(xw, energy, window_ac, cache, dips[i],
                                                       tau_min, tau_max)
                    if value + octave_cost * np.log2(sr / refined) > score:
                        score = value + octave_cost * np.log2(sr / refined)
                        best, period, strength[k] = at, refined, value
        lag[k] = best
        conf[k] = 1.0 - cmnd[best]
        if search and strength[k] > unvoiced:
            voiced[k] = True
            f0[k] = sr / min(max(period, period_min), period_max)
    return f0, lag, conf, strength, voiced


def yin(y: np.ndarray, *, sr: int = WORKING_SR, fmin: float = FMIN_HZ,
        fmax: float = FMAX_HZ, threshold: float = THRESHOLD,
        voicing_threshold: float = VOICING_THRESHOLD,
        silence_threshold: float = SILENCE_THRESHOLD, running_peak: float = 0.0,
        frame_length: int = FRAME_LENGTH, hop_length: int = HOP_LENGTH,
        win_length: int | None = None) -> PitchTrack:
    """:func:`gesture_synth.audio.pitch.yin` as it was (its docstring follows).

    Track the fundamental frequency of y with YIN, one value per prosody frame.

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
    diff = difference_function(y, n_frames, tau_max=tau_max, frame_length=frame_length,
                               hop_length=hop_length, win_length=win_length)
    window, window_ac = hann_window(frame_length)
    y = y if y.dtype == np.float32 else np.asarray(y, np.float64)   # float32: no 8 B/sample copy
    f0, lag, conf, strength, voiced = _yin_decide(
        diff, y, hop_length, tau_min, float(threshold),
        float(voicing_threshold), float(silence_threshold), OCTAVE_COST, float(sr), window,
        window_ac, tau_max // 2 + 1, N_CANDIDATES, sr / fmax, sr / fmin,
        float(running_peak), PEAK_FLOOR)
    return PitchTrack(f0_hz=f0, lag=lag, confidence=conf, strength=strength, voiced=voiced)


@numba.njit(cache=True)
def _intensity(y, n_frames, frame_length, hop_length, floor):
    """Sum each frame in the same order whatever the batch, so streaming matches exactly."""
    out = np.empty(n_frames)
    for k in range(n_frames):
        s = k * hop_length
        acc = 0.0
        for j in range(frame_length):
            acc += y[s + j] * y[s + j]
        out[k] = np.log(acc / frame_length + floor)
    return out
