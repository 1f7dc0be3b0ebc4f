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
"""

import dataclasses
import logging

import numba
import numpy as np
import scipy.fft

from gesture_synth.errors import ParameterError
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, WORKING_SR, n_prosody_frames

logger = logging.getLogger(__name__)

#: Default pitch search range for speech [Hz].
FMIN_HZ = 60.0
FMAX_HZ = 500.0
#: YIN's absolute threshold on the normalised difference (de Cheveigné & Kawahara, step 4).
THRESHOLD = 0.1
#: Frames per FFT batch: keeps the working set in cache without a Python loop per frame.
_BATCH = 512


@dataclasses.dataclass(frozen=True)
class PitchTrack:
    """The per-frame YIN result.

    Attributes
    ----------
    f0_hz : np.ndarray [shape=(n_frames,), Hz]
        Fundamental frequency from the parabolically refined lag; 0 where unvoiced.
    lag : np.ndarray [shape=(n_frames,), samples, int]
        τ*, the integer lag of the selected dip of the normalised difference: the first
        local minimum below the threshold, or the global minimum in the search range when
        no dip reaches it (then the frame is unvoiced).
    confidence : np.ndarray [shape=(n_frames,)]
        Eq. 3, ``1 − e(τ*) / ((1/τ*) Σ_{i=1..τ*} e(i))`` = 1 − d'(τ*); 0 for digital silence.
    voiced : np.ndarray [shape=(n_frames,), bool]
        True where a dip fell below the absolute threshold.
    """

    f0_hz: np.ndarray
    lag: np.ndarray
    confidence: np.ndarray
    voiced: np.ndarray


def lag_range(sr: int, fmin: float, fmax: float) -> tuple[int, int]:
    """Return the lag search range [tau_min, tau_max] in samples for [fmin, fmax] Hz."""
    return max(2, int(np.floor(sr / fmax))), int(np.ceil(sr / fmin))


def validate_pitch_args(sr: int, fmin: float, fmax: float, threshold: float,
                        frame_length: int, win_length: int) -> None:
    """Raise ParameterError unless the pitch range and threshold fit the frame."""
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise ParameterError(f'sr={sr!r} must be a positive integer sample rate, e.g. 16000')
    if not 0 < fmin < fmax < sr / 2:
        raise ParameterError(f'need 0 < fmin < fmax < sr/2, got fmin={fmin}, fmax={fmax}, '
                             f'sr={sr}; for speech use fmin=60, fmax=500')
    if not 0 < threshold < 1:
        raise ParameterError(f'threshold={threshold} must be in (0, 1); YIN uses 0.1')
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
    y = np.asarray(y, dtype=np.float64)
    out = np.empty((n_frames, tau_max + 1))
    n_fft = _fft_length(frame_length, win_length, tau_max)
    blocks = frame_length == 2 * hop_length and win_length == hop_length
    for k0 in range(0, n_frames, _BATCH):
        k1 = min(n_frames, k0 + _BATCH)
        seg = y[k0 * hop_length:(k1 - 1) * hop_length + frame_length]
        out[k0:k1] = _difference_batch(seg, k1 - k0, tau_max, frame_length, hop_length,
                                       win_length, n_fft, blocks)
    return out


def _fft_length(frame_length: int, win_length: int, tau_max: int) -> int:
    """Return an FFT size with no circular wrap into lags 0..tau_max."""
    return max(frame_length, scipy.fft.next_fast_len(win_length + tau_max, real=True))


def _difference_batch(seg, n, tau_max, frame_length, hop_length, win_length, n_fft, blocks):
    """Return e(τ) of the n frames that start in seg [shape=(n, tau_max + 1)]."""
    if blocks:
        # frame k = block k ++ block k+1: its spectrum is F_k + exp(-2πi f·hop/N) F_{k+1}.
        padded = np.zeros((n + 1, n_fft))
        padded[:, :hop_length] = seg[:(n + 1) * hop_length].reshape(n + 1, hop_length)
        spec = scipy.fft.rfft(padded, axis=1)
        shift = np.exp(-2j * np.pi * np.arange(spec.shape[1]) * hop_length / n_fft)
        if 2 * hop_length == n_fft:
            shift = np.rint(shift.real) + 0j
        cross = _block_cross_spectrum(spec, shift)
    else:
        frames = np.lib.stride_tricks.sliding_window_view(seg, frame_length)[::hop_length][:n]
        head = scipy.fft.rfft(frames[:, :win_length], n_fft)
        cross = np.conj(head) * scipy.fft.rfft(frames, n_fft)
    corr = scipy.fft.irfft(cross, n_fft)
    return _energy_terms(seg, n, tau_max, hop_length, win_length, corr)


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
def _yin_decide(diff, tau_min, threshold, sr):
    """Per frame: d'(τ), the threshold dip, parabolic refinement and eq. 3's confidence."""
    n, m = diff.shape
    f0 = np.zeros(n)
    lag = np.zeros(n, dtype=np.int64)
    conf = np.zeros(n)
    voiced = np.zeros(n, dtype=np.bool_)
    cmnd = np.empty(m)
    for k in range(n):
        cmnd[0] = 1.0
        total = 0.0
        for tau in range(1, m):
            total += diff[k, tau]
            cmnd[tau] = diff[k, tau] * tau / total if total > 0.0 else 1.0
        best = -1
        for tau in range(tau_min, m):
            if cmnd[tau] < threshold:
                while tau + 1 < m and cmnd[tau + 1] < cmnd[tau]:
                    tau += 1
                best = tau
                break
        if best >= 0:
            voiced[k] = True
        else:
            best = tau_min
            for tau in range(tau_min + 1, m):
                if cmnd[tau] < cmnd[best]:
                    best = tau
        lag[k] = best
        conf[k] = 1.0 - cmnd[best]
        if voiced[k]:
            shift = 0.0
            if 0 < best < m - 1:
                a, b, c = cmnd[best - 1], cmnd[best], cmnd[best + 1]
                den = a - 2.0 * b + c
                if den > 0.0:
                    shift = 0.5 * (a - c) / den
            f0[k] = sr / (best + shift)
    return f0, lag, conf, voiced


def yin(y: np.ndarray, *, sr: int = WORKING_SR, fmin: float = FMIN_HZ,
        fmax: float = FMAX_HZ, threshold: float = THRESHOLD,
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
        Absolute threshold on the normalised difference d'(τ); below it a frame is voiced.
    frame_length, hop_length : int
        Analysis window and hop [samples]; frame k = ``y[k·hop : k·hop + frame_length]``.
    win_length : int, optional
        Integration window W of eq. 2 [samples]; default ``frame_length // 2``.

    Returns
    -------
    PitchTrack
        f0 (0 where unvoiced), τ*, confidence (eq. 3) and the voiced mask, one per frame.
    """
    win_length = frame_length // 2 if win_length is None else int(win_length)
    validate_pitch_args(sr, fmin, fmax, threshold, frame_length, win_length)
    y = np.asarray(y)
    if y.ndim != 1:
        raise ParameterError(f'y must be mono [shape=(n_samples,)], got shape {y.shape}')
    tau_min, tau_max = lag_range(sr, fmin, fmax)
    n_frames = n_prosody_frames(len(y), frame_length=frame_length, hop_length=hop_length)
    diff = difference_function(y, n_frames, tau_max=tau_max, frame_length=frame_length,
                               hop_length=hop_length, win_length=win_length)
    f0, lag, conf, voiced = _yin_decide(diff, tau_min, float(threshold), float(sr))
    return PitchTrack(f0_hz=f0, lag=lag, confidence=conf, voiced=voiced)
