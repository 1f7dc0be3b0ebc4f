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

"""Beat alignment of motion and speech, as the gesture-generation field reports it.

Motion beats are local minima of the joint-speed envelope (a stroke ends where the arm
stops); speech beats are prominent peaks of the intensity contour. The score is the mean,
over motion beats, of exp(-d² / 2σ²) with d the distance to the nearest speech peak
(Li et al. 2021's BeatAlign), and is reported beside its chance control (beats shifted at
random). Times are in seconds; angles in radians [shape=(T, J, 3) or (T, 3J)].
"""

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

from gesture_synth.errors import ParameterError
from gesture_synth.evaluation.correlation import angle_array, validate
from gesture_synth.timing import MOTION_FPS


def _times(values, name: str) -> np.ndarray:
    t = np.sort(np.asarray(values, dtype=float).ravel())
    if t.size == 0:
        raise ParameterError(f'{name} is empty; the beat-alignment score needs at least one '
                             'time [s].')
    if not np.all(np.isfinite(t)):
        raise ParameterError(f'{name} has NaN or inf times; pass finite seconds.')
    return t


def beat_alignment(motion_beats_s, speech_peaks_s, *, sigma: float = 0.1) -> float:
    """Return the beat-alignment score of motion beats to speech peaks (AIST++ BeatAlign).

    Li et al. (2021): the mean over motion beats b of exp(−min_s (b − s)² / (2σ²)), s over
    the speech peaks. 1 when every motion beat falls on a peak, near 0 when none is within
    a few σ. Report it beside :func:`beat_alignment_chance`.

    Parameters
    ----------
    motion_beats_s, speech_peaks_s : array_like [shape=(n,), s]
    sigma : float
        Tolerance σ [s].
    """
    beats = _times(motion_beats_s, 'motion_beats_s')
    peaks = _times(speech_peaks_s, 'speech_peaks_s')
    if not sigma > 0:
        raise ParameterError(f'sigma={sigma} must be a positive tolerance [s], e.g. 0.1.')
    idx = np.clip(np.searchsorted(peaks, beats), 1, peaks.size) - 1
    nearest = np.minimum(np.abs(beats - peaks[idx]),
                         np.abs(beats - peaks[np.minimum(idx + 1, peaks.size - 1)]))
    return float(np.mean(np.exp(-nearest ** 2 / (2.0 * sigma ** 2))))


def beat_alignment_chance(motion_beats_s, speech_peaks_s, *, duration_s: float,
                          sigma: float = 0.1, n_shifts: int = 20, rng=None):
    """Return the mean and std of the beat-alignment score with motion beats shifted at random.

    The beats keep their spacing and are shifted circularly by a uniform offset in
    [0, duration_s), modulo duration_s.
    """
    beats = _times(motion_beats_s, 'motion_beats_s')
    if not duration_s > 0 or int(n_shifts) < 1:
        raise ParameterError(f'duration_s={duration_s} must be > 0 and n_shifts={n_shifts} '
                             'at least 1.')
    rng = np.random.default_rng(rng)
    scores = [beat_alignment(np.mod(beats + s, duration_s), speech_peaks_s, sigma=sigma)
              for s in rng.uniform(0.0, duration_s, size=int(n_shifts))]
    return float(np.mean(scores)), float(np.std(scores))


def _relative_prominence(signal: np.ndarray, fraction: float) -> float:
    lo, hi = np.percentile(signal, [5, 95])
    return fraction * float(hi - lo) + np.finfo(float).tiny


def motion_beats(angles, *, fps: float = MOTION_FPS, smooth_s: float = 0.05,
                 min_separation_s: float = 0.2, prominence: float = None) -> np.ndarray:
    """Return motion-beat times [s]: local minima of the joint-speed envelope (AIST++).

    The envelope is Σ_i ‖dθ^i/dt‖ [rad/s] (central differences), Gaussian-smoothed with
    σ = smooth_s; beats are its minima at least min_separation_s apart with a prominence
    of at least ``prominence`` [rad/s] (default 10 % of the envelope's 5–95 % range).

    Returns
    -------
    np.ndarray [shape=(n_beats,), s]
    """
    theta = angle_array(angles, 'angles', 3)
    fps = float(fps)
    speed = np.sum(np.linalg.norm(np.gradient(theta, axis=0), axis=2), axis=1) * fps
    if smooth_s > 0:
        speed = gaussian_filter1d(speed, smooth_s * fps, mode='nearest')
    prom = _relative_prominence(speed, 0.1) if prominence is None else float(prominence)
    idx, _ = find_peaks(-speed, distance=max(1, int(round(min_separation_s * fps))),
                        prominence=prom)
    return idx / fps


def prosodic_peaks(intensity, times, *, min_separation_s: float = 0.2,
                   prominence: float = None) -> np.ndarray:
    """Return the times [s] of the peaks of an intensity contour (scipy.signal.find_peaks).

    Parameters
    ----------
    intensity : array_like [shape=(T,)]
        Intensity contour (dB or linear).
    times : array_like [shape=(T,), s]
        Its sample times, increasing.
    min_separation_s : float
        Shortest gap between two peaks [s].
    prominence : float, optional
        In the contour's unit; default 10 % of its 5–95 % range.
    """
    x, t = validate(np.ravel(intensity), np.ravel(times), min_length=3,
                    names=('intensity', 'times'))
    if np.any(np.diff(t) <= 0):
        raise ParameterError('times must be strictly increasing [s].')
    step = float(np.median(np.diff(t)))
    prom = _relative_prominence(x, 0.1) if prominence is None else float(prominence)
    idx, _ = find_peaks(x, distance=max(1, int(round(min_separation_s / step))),
                        prominence=prom)
    return t[idx]
