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

"""Frame-level prosody of speech (paper §2.1, eq. 1–4).

Raw frames (:func:`extract_frames`) carry, every 25 ms over 50 ms windows, the intensity
(eq. 1), the YIN fundamental frequency, the confidence-to-pitch (eq. 3) and the voicing
decision (Boersma's autocorrelation strength with Praat's thresholds, see
:mod:`gesture_synth.audio.pitch`). The feature
vector of eq. 4 (:func:`prosody_features`) normalises intensity, log F0 and confidence by
mean and variance and appends their first derivatives.

Two choices the paper leaves open, made here so that a streaming extractor
(:mod:`gesture_synth.audio.streaming`) reproduces the offline result:

* **log F0 of unvoiced frames** holds the last voiced value; frames before the first voiced
  frame carry the normalisation mean (0 after normalisation). Holding is causal, needs no
  lookahead (interpolation would need to see the end of a pause, which can last seconds),
  keeps Δv̄ = 0 through pauses instead of inventing a glide, and the voicing itself stays
  visible in the confidence c, which drops in unvoiced frames. The statistics of log F0
  are taken over voiced frames only, so pauses do not pull the speaker's pitch mean.
* **Δ** is the regression delta of half-width N (default 2 frames, as HTK):
  ``Δx_k = Σ_{n=1..N} n (x_{k+n} − x_{k−n}) / (2 Σ n²)``, edges replicated. It looks N
  frames (N × 25 ms = 50 ms) ahead, which is the streaming extractor's output lag.
"""

import dataclasses
import logging

import numpy as np

from gesture_synth.errors import ParameterError
from gesture_synth.audio.pitch import (FMAX_HZ, FMIN_HZ, SILENCE_THRESHOLD, THRESHOLD,
                                       VOICING_THRESHOLD, yin)
from gesture_synth.kernels import kernel
from gesture_synth.timing import FRAME_LENGTH_S, HOP_S, WORKING_SR, n_prosody_frames

logger = logging.getLogger(__name__)

#: Floor of the mean energy in eq. 1 (−100 dBFS): silence keeps a finite intensity.
ENERGY_FLOOR = 1e-10
#: Half-width N of the regression delta [frames].
DELTA_WIDTH = 2
#: Smallest standard deviation used to normalise, so a constant feature maps to 0.
STD_FLOOR = 1e-3
#: Names of the six columns of eq. 4.
FEATURE_NAMES = ('intensity', 'log_f0', 'confidence',
                 'd_intensity', 'd_log_f0', 'd_confidence')


@dataclasses.dataclass(frozen=True)
class ProsodyFrames:
    """Raw prosody, one entry per 25 ms frame (all arrays [shape=(n_frames,)]).

    Attributes
    ----------
    time_s : np.ndarray
        Centre of each analysis window [s].
    intensity : np.ndarray
        Eq. 1, natural log of the mean squared sample (floored at ``ENERGY_FLOOR``).
    f0_hz : np.ndarray
        YIN fundamental frequency [Hz]; 0 where unvoiced.
    confidence : np.ndarray
        Eq. 3, confidence-to-pitch, 1 − d'(τ*); defined for every frame.
    voiced : np.ndarray [bool]
        True where the frame's autocorrelation strength beats the unvoiced candidate
        (:attr:`pitch.PitchTrack.voiced`).
    """

    time_s: np.ndarray
    intensity: np.ndarray
    f0_hz: np.ndarray
    confidence: np.ndarray
    voiced: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    @classmethod
    def concatenate(cls, parts: list['ProsodyFrames']) -> 'ProsodyFrames':
        """Join consecutive pieces (e.g. the outputs of a stream) into one."""
        fields = [f.name for f in dataclasses.fields(cls)]
        if not parts:
            return cls(**{name: np.zeros(0, dtype=bool if name == 'voiced' else float)
                          for name in fields})
        return cls(**{name: np.concatenate([getattr(p, name) for p in parts])
                      for name in fields})


@dataclasses.dataclass(frozen=True)
class NormStats:
    """Mean and standard deviation of [intensity, log F0, confidence] [shape=(3,)]."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def from_frames(cls, frames: ProsodyFrames) -> 'NormStats':
        """Return one utterance's statistics; log F0 over voiced frames only."""
        log_f0 = np.log(frames.f0_hz[frames.voiced])
        mean, std = np.zeros(3), np.ones(3)
        for j, values in enumerate((frames.intensity, log_f0, frames.confidence)):
            if len(values):
                mean[j], std[j] = values.mean(), values.std()
        return cls(mean=mean, std=np.maximum(std, STD_FLOOR))


def frame_intensity(y: np.ndarray, n_frames: int, frame_length: int,
                    hop_length: int) -> np.ndarray:
    """Return eq. 1, log of the mean squared sample of each frame [shape=(n_frames,)]."""
    return _intensity(np.asarray(y, dtype=np.float64), n_frames, frame_length, hop_length,
                      ENERGY_FLOOR)


@kernel('f8[::1], i8, i8, i8, f8', readonly=('y',), nogil=True)
def _intensity(y, n_frames, frame_length, hop_length, floor):
    """Sum each frame in the same order whatever the batch, so streaming matches exactly.

    Four frames side by side, each summed term by term as alone (a serial sum waits on its
    previous term; issue 22), from views whose indices are known >= 0.
    """
    out = np.empty(n_frames)
    k = 0
    while k + 4 <= n_frames:
        s = k * hop_length
        y0, y1 = y[s:], y[s + hop_length:]
        y2, y3 = y[s + 2 * hop_length:], y[s + 3 * hop_length:]
        a0 = a1 = a2 = a3 = 0.0
        for j in range(frame_length):
            a0 += y0[j] * y0[j]
            a1 += y1[j] * y1[j]
            a2 += y2[j] * y2[j]
            a3 += y3[j] * y3[j]
        out[k] = np.log(a0 / frame_length + floor)
        out[k + 1] = np.log(a1 / frame_length + floor)
        out[k + 2] = np.log(a2 / frame_length + floor)
        out[k + 3] = np.log(a3 / frame_length + floor)
        k += 4
    for k in range(k, n_frames):
        frame = y[k * hop_length:]
        acc = 0.0
        for j in range(frame_length):
            acc += frame[j] * frame[j]
        out[k] = np.log(acc / frame_length + floor)
    return out


def frame_grid(sr: int) -> tuple[int, int]:
    """Return (frame_length, hop_length) in samples for the 50 ms / 25 ms grid at sr."""
    return int(round(FRAME_LENGTH_S * sr)), int(round(HOP_S * sr))


def extract_frames(y: np.ndarray, *, sr: int = WORKING_SR, fmin: float = FMIN_HZ,
                   fmax: float = FMAX_HZ, threshold: float = THRESHOLD,
                   voicing_threshold: float = VOICING_THRESHOLD,
                   silence_threshold: float = SILENCE_THRESHOLD,
                   running_peak: float = 0.0, first_frame: int = 0) -> ProsodyFrames:
    """Compute the raw prosody frames of mono audio y.

    Parameters
    ----------
    y : np.ndarray [shape=(n_samples,)]
        Mono speech at ``sr`` (float in [-1, 1], e.g. from :func:`audio_io.load_audio`).
    sr : int
        Sample rate [Hz]; the 50 ms / 25 ms grid is rounded to whole samples at it.
    fmin, fmax : float
        Pitch search range [Hz].
    threshold : float
        YIN's absolute threshold on d'(τ) (choice of the period τ*).
    voicing_threshold, silence_threshold : float
        The voicing decision (:func:`pitch.yin`): least autocorrelation strength (0.45)
        and the local peak amplitude around which frames turn unvoiced (0.03), as a
        fraction of the running peak (the largest |y| so far, at least
        ``pitch.PEAK_FLOOR``): causal, so that a stream needs no lookahead, and
        independent of the input's level.
    running_peak : float
        Largest |sample| before y on the stream (0 for a whole recording).
    first_frame : int
        Index of y's first frame on the stream's grid (only shifts ``time_s``).

    Returns
    -------
    ProsodyFrames
        One entry per whole window that fits in y (frame k = ``y[k·hop : k·hop + window]``).
    """
    y = np.asarray(y)
    if y.ndim != 1:
        raise ParameterError(f'y must be mono [shape=(n_samples,)], got shape {y.shape}; '
                             'mix down with audio_io.load_audio')
    frame_length, hop_length = frame_grid(sr)
    track = yin(y, sr=sr, fmin=fmin, fmax=fmax, threshold=threshold,
                voicing_threshold=voicing_threshold, silence_threshold=silence_threshold,
                running_peak=running_peak, frame_length=frame_length,
                hop_length=hop_length)
    n = len(track.f0_hz)
    times = ((first_frame + np.arange(n)) * hop_length + frame_length / 2.0) / sr
    return ProsodyFrames(time_s=times,
                         intensity=frame_intensity(y, n, frame_length, hop_length),
                         f0_hz=track.f0_hz, confidence=track.confidence,
                         voiced=track.voiced)


def raw_matrix(frames: ProsodyFrames, held_log_f0: float = np.nan) -> np.ndarray:
    """Return [I, log F0, c] per frame [shape=(n_frames, 3)], log F0 held over unvoiced.

    ``held_log_f0`` is the value carried into the first frames before any voiced one
    (NaN: none yet; normalisation maps NaN to 0, the mean).
    """
    log_f0 = np.full(len(frames), np.nan)
    log_f0[frames.voiced] = np.log(frames.f0_hz[frames.voiced])
    idx = np.where(frames.voiced, np.arange(len(frames)), -1)
    np.maximum.accumulate(idx, out=idx)
    held = np.where(idx >= 0, log_f0[np.maximum(idx, 0)], held_log_f0)
    return np.column_stack([frames.intensity, held, frames.confidence])


def normalise(raw: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """Mean-variance normalise raw [shape=(n, 3)]; NaN (no pitch yet) becomes 0."""
    out = (raw - mean) / std
    return np.nan_to_num(out, nan=0.0)


def regression_delta(x: np.ndarray, width: int = DELTA_WIDTH) -> np.ndarray:
    """Return the regression delta of x along axis 0, edges replicated [shape=x.shape].

    ``Δx_k = Σ_{n=1..N} n (x_{k+n} − x_{k−n}) / (2 Σ_{n=1..N} n²)``, N = width.
    """
    if width < 1:
        raise ParameterError(f'delta width={width} must be >= 1 frame; use 2')
    pad = np.concatenate([np.repeat(x[:1], width, axis=0), x,
                          np.repeat(x[-1:], width, axis=0)]) if len(x) else x
    return delta_valid(pad, width)


def delta_valid(padded: np.ndarray, width: int) -> np.ndarray:
    """Regression delta of the rows of padded that have width rows on either side."""
    n = len(padded) - 2 * width
    out = np.zeros((max(n, 0),) + padded.shape[1:])
    if n <= 0:
        return out
    for lag in range(1, width + 1):
        out += lag * (padded[width + lag:width + lag + n] - padded[width - lag:width - lag + n])
    return out / (2.0 * sum(lag * lag for lag in range(1, width + 1)))


def prosody_features(frames: ProsodyFrames, *, stats: NormStats | None = None,
                     delta_width: int = DELTA_WIDTH) -> np.ndarray:
    """Return the eq. 4 vectors [Ī, v̄, c̄, ΔĪ, Δv̄, Δc̄] [shape=(n_frames, 6)].

    Parameters
    ----------
    frames : ProsodyFrames
        Raw frames of one utterance.
    stats : NormStats, optional
        Normalisation statistics; default: this utterance's own (the paper's choice).
    delta_width : int
        Half-width N of the regression delta [frames].
    """
    stats = NormStats.from_frames(frames) if stats is None else stats
    norm = normalise(raw_matrix(frames), stats.mean, stats.std)
    return np.hstack([norm, regression_delta(norm, delta_width)])


def write_features_csv(path, frames: ProsodyFrames, features: np.ndarray | None = None) -> None:
    """Write frames as CSV: time_s, intensity, f0_hz, confidence, voiced [+ eq. 4 columns].

    ``path`` may be a file name or an open text stream; f0_hz is 0 where unvoiced.
    """
    columns = [frames.time_s, frames.intensity, frames.f0_hz, frames.confidence,
               frames.voiced.astype(int)]
    header = ['time_s', 'intensity', 'f0_hz', 'confidence', 'voiced']
    fmt = ['%.4f', '%.6f', '%.3f', '%.6f', '%d']
    if features is not None:
        columns += list(np.asarray(features).T)
        header += list(FEATURE_NAMES)
        fmt += ['%.6f'] * len(FEATURE_NAMES)
    np.savetxt(path, np.column_stack(columns), fmt=fmt, delimiter=',',
               header=','.join(header), comments='')


def expected_frames(n_samples: int, sr: int = WORKING_SR) -> int:
    """Return how many frames :func:`extract_frames` yields for n_samples samples."""
    frame_length, hop_length = frame_grid(sr)
    return n_prosody_frames(n_samples, frame_length=frame_length, hop_length=hop_length)
