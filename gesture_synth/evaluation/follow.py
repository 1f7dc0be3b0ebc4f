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

"""Does the motion follow the speech? Scores of DESIGN.md's quality section, mir_eval style.

Written apart from the synthesis code on purpose (plain numpy/scipy; nothing of the package's
prosody, rhythm or HSMM code), so that a bug there cannot flatter its own score.

Input conventions
-----------------
- Speech: samples [shape=(n,)] or [shape=(n, channels)] (averaged to mono), float or integer
  PCM, at ``sr`` [Hz]. Only its level is used.
- Motion: joint angles in radians, [shape=(T, J, 3)] (J joints × 3 Euler angles) or
  [shape=(T, C)]; a (T, C) array is read as C/3 joints of 3 angles (joint-major) when C is a
  multiple of 3, else as C one-axis joints. Sampled at ``fps`` [frames/s] (30 here).
- Speech and motion start together; they may differ in length by at most
  :data:`MAX_LENGTH_MISMATCH_S`, and are scored over their common length.

Definitions (each function's docstring has the details)
-------------------------------------------------------
- Angular velocity: the regression derivative of eq. 23 over ±2 frames, in rad/s; kinetic
  energy per frame = the sum over joints of eq. 23's e_k^i = ‖v_k^i‖² [rad²/s²].
- Intensity envelope: frame RMS in dB (50 ms windows centred on each motion frame), floored
  80 dB below the loudest frame, smoothed by a Gaussian of σ = 50 ms.
- Speech activity: a frame is active when its *unsmoothed* level lies within
  :data:`ACTIVITY_RANGE_DB` (30 dB) of the utterance's 95th-percentile level; activity is held
  on for :data:`HANGOVER_S` (0.2 s) after each active frame. A pause is a run of inactive
  frames lasting at least :data:`MIN_PAUSE_S` (0.5 s); every other frame is speech.
- Still frame: every joint turns slower than :data:`STILL_DEG_S` (10°/s).
- Interior speech: the speech frames at least :data:`INTERIOR_MARGIN_S` (0.5 s) from every
  pause frame (all speech when there is no pause). A correlation inside it measures what
  the motion does *while* the speaker talks more than that it stops when they stop (on
  ZEGGS, speech-gated random clips with no model reach the speaker's whole-clip r: 0.51
  against 0.50, README). Not wholly: a synthesis that finds pauses by its own rule may
  rest inside interior speech too (the rest stage holds 15–30 % of ZEGGS's interior
  frames), so judge it beside ablations that share its rules.
- Strokes: peaks of the arm-speed envelope (the sum over joints of ‖v‖ of eq. 23's
  derivative [°/s], Gaussian-smoothed with σ = 50 ms), at least :data:`BEAT_SEPARATION_S`
  apart, rising :data:`STROKE_PROMINENCE` of the envelope's 5–95 % range above their
  surroundings and faster than :data:`STILL_DEG_S`; only strokes in speech count.
- Intensity peaks: peaks of the intensity envelope inside speech, at least
  :data:`BEAT_SEPARATION_S` apart, with a prominence of :data:`PEAK_PROMINENCE_DB`. A
  stroke's offset is its time minus the nearest peak's (negative: the stroke leads); it is
  on a peak within :data:`ON_PEAK_S`, and the chance of that is the share of speech frames
  within :data:`ON_PEAK_S` of a peak (where a stroke placed anywhere in speech would land).

These rules are this module's own: the synthesis's stroke retiming
(``synthesis.beat_alignment``) finds its strokes and peaks by other rules and is not
imported, so that it is judged, not copied.

Validation comes first (:func:`validate`), raising
:class:`~gesture_synth.errors.ParameterError`; scores are plain floats, NaN where a score is
undefined (a still motion has no correlation; an utterance without pauses has no pause
ratio); :func:`evaluate_follow` returns them all by name.
"""

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

from gesture_synth.errors import ParameterError

#: Largest allowed difference between the speech and the motion lengths [s].
MAX_LENGTH_MISMATCH_S = 1.0
#: Analysis window of the intensity envelope [s].
WINDOW_S = 0.050
#: Standard deviation of the Gaussian that smooths the envelope [s].
SMOOTH_S = 0.050
#: Levels more than this far below the loudest frame are floored [dB].
FLOOR_DB = 80.0
#: Percentile of the frame levels that stands for the utterance's speaking level.
ACTIVITY_PERCENTILE = 95.0
#: A frame is speech-active within this many dB of that level.
ACTIVITY_RANGE_DB = 30.0
#: Activity is held on this long after each active frame [s].
HANGOVER_S = 0.2
#: Shortest inactive run that counts as a pause [s].
MIN_PAUSE_S = 0.5
#: A joint turning slower than this is still [°/s].
STILL_DEG_S = 10.0
#: Window of the joint-range score [s].
RANGE_WINDOW_S = 4.0
#: Kinetic energy added before the logarithm, (1°/s)² in rad²/s², so a still arm is finite.
LOG_KE_FLOOR = np.deg2rad(1.0) ** 2
#: Interior speech lies at least this far from every pause frame [s].
INTERIOR_MARGIN_S = 0.5
#: Shortest gap between two strokes, or between two intensity peaks [s].
BEAT_SEPARATION_S = 0.2
#: Standard deviation of the Gaussian that smooths the arm-speed envelope [s].
SPEED_SMOOTH_S = 0.050
#: A stroke rises this share of the arm-speed envelope's 5–95 % range above its surroundings.
STROKE_PROMINENCE = 0.1
#: Smallest prominence of an intensity peak [dB].
PEAK_PROMINENCE_DB = 3.0
#: A stroke within this of an intensity peak is on it [s].
ON_PEAK_S = 0.1


# ----------------------------------------------------------------- validation

def validate_angles(angles, fps: float, *, min_frames: int = 5) -> np.ndarray:
    """Return the angles as float [shape=(T, J, k)] (k = 3, or 1 for one-axis joints).

    Raises ParameterError for a wrong shape, NaN/inf, too few frames or a bad frame rate.
    """
    if not (np.isscalar(fps) and np.isfinite(fps) and fps > 0):
        raise ParameterError(f'fps={fps!r} must be a positive frame rate, e.g. 30.')
    theta = np.asarray(angles, dtype=float)
    if theta.ndim == 2:
        k = 3 if theta.shape[1] % 3 == 0 else 1
        theta = theta.reshape(len(theta), -1, k)
    if theta.ndim != 3 or theta.shape[1] < 1 or theta.shape[2] < 1:
        raise ParameterError(f'angles has shape {theta.shape}; pass (T, joints, 3) or '
                             '(T, channels) radians.')
    if len(theta) < min_frames:
        raise ParameterError(f'angles has {len(theta)} frames; at least {min_frames} are '
                             'needed.')
    if not np.all(np.isfinite(theta)):
        raise ParameterError('angles has NaN or inf values; pass finite radians.')
    return theta


def validate_audio(audio, sr: float) -> np.ndarray:
    """Return the speech as mono float64 [shape=(n,)], integer PCM scaled to [-1, 1]."""
    if not (np.isscalar(sr) and np.isfinite(sr) and sr > 0):
        raise ParameterError(f'sr={sr!r} must be a positive sample rate [Hz], e.g. 16000.')
    y = np.asarray(audio)
    if np.issubdtype(y.dtype, np.integer):
        y = y / float(np.iinfo(y.dtype).max)
    y = np.asarray(y, dtype=float)
    if y.ndim == 2:
        y = y.mean(axis=1)
    if y.ndim != 1 or y.size == 0:
        raise ParameterError(f'audio has shape {np.shape(audio)}; pass (n,) or '
                             '(n, channels) samples.')
    if not np.all(np.isfinite(y)):
        raise ParameterError('audio has NaN or inf samples.')
    return y


def validate(audio, sr: float, angles, fps: float) -> tuple:
    """Check speech and motion together; return (mono audio, angles, common frame count)."""
    y = validate_audio(audio, sr)
    theta = validate_angles(angles, fps)
    audio_s, motion_s = len(y) / sr, len(theta) / fps
    if abs(audio_s - motion_s) > MAX_LENGTH_MISMATCH_S:
        raise ParameterError(f'the speech lasts {audio_s:.2f} s but the motion {motion_s:.2f} s;'
                             f' they must start together and differ by at most '
                             f'{MAX_LENGTH_MISMATCH_S:g} s.')
    n = min(len(theta), int(np.floor(audio_s * fps)))
    if n < 5:
        raise ParameterError(f'speech and motion overlap by {n} frames; at least 5 are needed.')
    return y, theta[:n], n


# ----------------------------------------------------------------- motion

def angular_velocity(angles, *, fps: float) -> np.ndarray:
    """Return eq. 23's regression derivative over ±2 frames [shape=(T, J, k), rad/s].

    v_k = Σ_{j=1}^{2} j (θ_{k+j} − θ_{k−j}) / (2 Σ_{j=1}^{2} j²) · fps; the first and last
    frames are repeated twice so that every frame has a value.
    """
    theta = validate_angles(angles, fps)
    pad = np.concatenate([theta[:1], theta[:1], theta, theta[-1:], theta[-1:]])
    n = len(theta)
    diff1 = pad[3:n + 3] - pad[1:n + 1]
    diff2 = pad[4:n + 4] - pad[0:n]
    return (diff1 + 2.0 * diff2) / 10.0 * float(fps)


def kinetic_energy(angles, *, fps: float) -> np.ndarray:
    """Return the kinetic energy of every frame [shape=(T,), rad²/s²].

    The sum over joints of eq. 23's e_k^i = ‖v_k^i‖², with v in rad/s.
    """
    return np.sum(angular_velocity(angles, fps=fps) ** 2, axis=(1, 2))


def joint_speeds(angles, *, fps: float) -> np.ndarray:
    """Return how fast each joint turns, ‖v_k^i‖ [shape=(T, J), °/s]."""
    return np.rad2deg(np.linalg.norm(angular_velocity(angles, fps=fps), axis=2))


def mean_kinetic_energy(angles, *, fps: float) -> float:
    """Return the kinetic energy averaged over frames [rad²/s²]."""
    return float(np.mean(kinetic_energy(angles, fps=fps)))


def mean_joint_speed(angles, *, fps: float) -> float:
    """Return the joint speed averaged over frames and joints [°/s]."""
    return float(np.mean(joint_speeds(angles, fps=fps)))


def still_frames(angles, *, fps: float, threshold_deg_s: float = STILL_DEG_S) -> np.ndarray:
    """Return which frames are still: every joint slower than the threshold [shape=(T,)]."""
    if not threshold_deg_s > 0:
        raise ParameterError(f'threshold_deg_s={threshold_deg_s} must be > 0 °/s, e.g. 10.')
    return np.all(joint_speeds(angles, fps=fps) < threshold_deg_s, axis=1)


def still_fraction(angles, *, fps: float, mask=None,
                   threshold_deg_s: float = STILL_DEG_S) -> float:
    """Return the fraction of still frames, over all frames or those where ``mask`` is true.

    NaN when the mask selects no frame.
    """
    still = still_frames(angles, fps=fps, threshold_deg_s=threshold_deg_s)
    if mask is not None:
        mask = _mask(mask, len(still))
        still = still[mask]
    return float(np.mean(still)) if still.size else float('nan')


def joint_range(angles, *, fps: float, window_s: float = RANGE_WINDOW_S) -> np.ndarray:
    """Return each joint's range of motion inside windows of ``window_s`` [shape=(J,), °].

    The motion is cut into consecutive windows of ``window_s`` (a last, shorter piece is
    dropped unless it is the only one); in each, a joint's range is the largest peak-to-peak
    of its angles; the result is the mean over windows.
    """
    theta = validate_angles(angles, fps)
    if not window_s > 0:
        raise ParameterError(f'window_s={window_s} must be > 0 s, e.g. 4.')
    w = max(1, int(round(window_s * fps)))
    n_win = max(1, len(theta) // w)
    ranges = [np.ptp(theta[i * w:(i + 1) * w], axis=0).max(axis=1) for i in range(n_win)]
    return np.rad2deg(np.mean(ranges, axis=0))


# ----------------------------------------------------------------- speech

def intensity_db(audio, sr: float, n_frames: int, *, fps: float,
                 window_s: float = WINDOW_S) -> np.ndarray:
    """Return the speech level at each motion frame [shape=(n_frames,), dB re full scale].

    Frame k is the RMS of the ``window_s`` of samples centred on k / fps (zero beyond the
    ends), in dB, floored :data:`FLOOR_DB` below the loudest frame (digital silence is
    finite).
    """
    y = validate_audio(audio, sr)
    half = max(1, int(round(window_s * sr / 2)))
    csum = np.concatenate([[0.0], np.cumsum(y ** 2)])
    centres = np.round(np.arange(int(n_frames)) * sr / fps).astype(int)
    a = np.clip(centres - half, 0, len(y))
    b = np.clip(centres + half, 0, len(y))
    power = (csum[b] - csum[a]) / (2 * half)
    level = 10.0 * np.log10(np.maximum(power, 1e-20))
    return np.maximum(level, level.max() - FLOOR_DB)


def intensity_envelope(audio, sr: float, n_frames: int, *, fps: float) -> np.ndarray:
    """Return :func:`intensity_db` smoothed by a Gaussian of σ = :data:`SMOOTH_S` [dB]."""
    return gaussian_filter1d(intensity_db(audio, sr, n_frames, fps=fps), SMOOTH_S * fps,
                             mode='nearest')


def speech_activity(level_db, *, fps: float, range_db: float = ACTIVITY_RANGE_DB,
                    hangover_s: float = HANGOVER_S) -> np.ndarray:
    """Return which frames are speech-active [shape=(T,), bool].

    Active: within ``range_db`` of the :data:`ACTIVITY_PERCENTILE` th percentile of the
    levels; then each active frame keeps the following ``hangover_s`` active too.
    """
    level = np.asarray(level_db, dtype=float)
    active = level >= np.percentile(level, ACTIVITY_PERCENTILE) - range_db
    hold = int(round(hangover_s * fps))
    if hold > 0 and active.any():
        idx = np.flatnonzero(active)
        held = np.zeros(len(level) + hold + 1, dtype=int)
        np.add.at(held, idx, 1)
        np.add.at(held, idx + hold + 1, -1)
        active = np.cumsum(held)[:len(level)] > 0
    return active


def pause_mask(level_db, *, fps: float, min_pause_s: float = MIN_PAUSE_S,
               **activity) -> np.ndarray:
    """Return which frames lie in pauses: inactive runs of at least ``min_pause_s`` [bool]."""
    inactive = ~speech_activity(level_db, fps=fps, **activity)
    out = np.zeros_like(inactive)
    edges = np.diff(np.concatenate([[0], inactive.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    min_len = int(np.ceil(min_pause_s * fps - 1e-9))
    for a, b in zip(starts, ends):
        if b - a >= min_len:
            out[a:b] = True
    return out


# ----------------------------------------------------------------- scores

def _mask(mask, n: int) -> np.ndarray:
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (n,):
        raise ParameterError(f'mask has shape {mask.shape}; it must be ({n},), one per frame.')
    return mask


def pearson(x, y) -> float:
    """Return Pearson's r of two equal-length series; NaN when either is constant."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ParameterError(f'series of shapes {x.shape} and {y.shape}: pass two (n,) arrays.')
    x, y = x - x.mean(), y - y.mean()
    sx, sy = np.sqrt(np.sum(x * x)), np.sqrt(np.sum(y * y))
    scale = max(np.max(np.abs(x), initial=0.0), np.max(np.abs(y), initial=0.0), 1e-300)
    if sx <= 1e-12 * scale * np.sqrt(len(x)) or sy <= 1e-12 * scale * np.sqrt(len(y)):
        return float('nan')
    return float(np.clip(np.sum(x * y) / (sx * sy), -1.0, 1.0))


def intensity_ke_correlation(audio, sr: float, angles, fps: float) -> float:
    """Return Pearson's r between the intensity envelope and log kinetic energy.

    r(envelope_k, log(KE_k + (1°/s)²)) over the common frames; NaN for a still motion (or
    speech of constant level). A speaker's arms move more when the voice is louder: a real
    take scores clearly above 0, motion unrelated to the speech near 0.
    """
    y, theta, n = validate(audio, sr, angles, fps)
    env = intensity_envelope(y, sr, n, fps=fps)
    return pearson(env, np.log(kinetic_energy(theta, fps=fps) + LOG_KE_FLOOR))


def pause_energy_ratio(audio, sr: float, angles, fps: float) -> float:
    """Return mean kinetic energy in pauses ÷ mean kinetic energy during speech.

    ≪ 1 when the arms rest while the speaker pauses; NaN when the speech has no pause, is
    all pause, or the arms never move during speech.
    """
    y, theta, n = validate(audio, sr, angles, fps)
    pauses = pause_mask(intensity_db(y, sr, n, fps=fps), fps=fps)
    ke = kinetic_energy(theta, fps=fps)
    if not pauses.any() or pauses.all() or not np.mean(ke[~pauses]) > 0:
        return float('nan')
    return float(np.mean(ke[pauses]) / np.mean(ke[~pauses]))


# ----------------------------------------------------------------- within speech

def interior_speech(pauses, *, fps: float, margin_s: float = INTERIOR_MARGIN_S) -> np.ndarray:
    """Return which frames are interior speech: at least ``margin_s`` from any pause [bool].

    ``pauses`` is :func:`pause_mask` [shape=(T,)]; frame k is interior when every pause
    frame p has |k − p| / fps ≥ margin_s. Without pauses every frame is interior.
    """
    pauses = np.asarray(pauses, dtype=bool)
    k = np.arange(len(pauses))
    idx = np.flatnonzero(pauses)
    if not idx.size:
        return np.ones(len(pauses), dtype=bool)
    j = np.clip(np.searchsorted(idx, k), 1, idx.size) - 1
    nearest = np.minimum(np.abs(k - idx[j]), np.abs(k - idx[np.minimum(j + 1, idx.size - 1)]))
    return nearest >= margin_s * fps - 1e-9


def interior_frames(audio, sr: float, n_frames: int, fps: float) -> tuple:
    """Return (interior-speech mask [bool], intensity envelope [dB]) of ``n_frames`` frames.

    The frames every interior score is taken on: at least :data:`INTERIOR_MARGIN_S` from
    any pause of the speech's own level.
    """
    y = validate_audio(audio, sr)
    inside = interior_speech(pause_mask(intensity_db(y, sr, n_frames, fps=fps), fps=fps),
                             fps=fps)
    return inside, intensity_envelope(y, sr, n_frames, fps=fps)


def interior_series(audio, sr: float, angles, fps: float) -> tuple:
    """Return (intensity envelope [dB], log kinetic energy) on the interior-speech frames.

    The two series that :func:`interior_correlation` correlates, [shape=(m,)] each, for
    pooling over folds (:func:`pooled_correlation`).
    """
    y, theta, n = validate(audio, sr, angles, fps)
    inside, env = interior_frames(y, sr, n, fps)
    log_ke = np.log(kinetic_energy(theta, fps=fps) + LOG_KE_FLOOR)
    return env[inside], log_ke[inside]


def interior_correlation(audio, sr: float, angles, fps: float) -> float:
    """Return the intensity–log KE r inside interior speech (NaN under 3 frames of it).

    Whether the arms move more when the voice is louder *while* the speaker talks: a rule
    that only rests the arms in pauses does not raise it.
    """
    env, log_ke = interior_series(audio, sr, angles, fps)
    return pearson(env, log_ke) if len(env) >= 3 else float('nan')


def _zscore(x: np.ndarray) -> np.ndarray:
    sd = np.std(x)
    return (x - np.mean(x)) / sd if sd > 0 else np.full(len(x), np.nan)


def pooled_correlation(pairs) -> float:
    """Return Pearson's r of series pairs z-scored one by one, then joined.

    ``pairs`` is a list of (x, y), e.g. each fold's :func:`interior_series`: z-scoring each
    pair first keeps a difference in level between folds (the middle third of a take is
    12 dB louder) from counting as correlation. Pairs under 3 frames or with a constant
    series are left out; NaN when none is left.
    """
    xs, ys = [], []
    for x, y in pairs:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if len(x) < 3:
            continue
        zx, zy = _zscore(x), _zscore(y)
        if np.all(np.isfinite(zx)) and np.all(np.isfinite(zy)):
            xs.append(zx)
            ys.append(zy)
    if not xs:
        return float('nan')
    return pearson(np.concatenate(xs), np.concatenate(ys))


# ----------------------------------------------------------------- strokes

def arm_speed_envelope(angles, *, fps: float) -> np.ndarray:
    """Return the arm-speed envelope: Σ_joints ‖v‖, smoothed (σ = 50 ms) [shape=(T,), °/s]."""
    speed = joint_speeds(angles, fps=fps).sum(axis=1)
    return gaussian_filter1d(speed, SPEED_SMOOTH_S * fps, mode='nearest')


def stroke_frames(angles, *, fps: float) -> np.ndarray:
    """Return the frame indices of the strokes (module docstring) [shape=(n,), int]."""
    env = arm_speed_envelope(angles, fps=fps)
    lo, hi = np.percentile(env, [5, 95])
    idx, _ = find_peaks(env, distance=max(1, int(round(BEAT_SEPARATION_S * fps))),
                        prominence=max(STROKE_PROMINENCE * (hi - lo), 1e-9),
                        height=STILL_DEG_S)
    return idx


def intensity_peak_frames(envelope_db, speech, *, fps: float) -> np.ndarray:
    """Return the frame indices of the intensity peaks inside speech [shape=(n,), int]."""
    idx, _ = find_peaks(np.asarray(envelope_db, dtype=float),
                        distance=max(1, int(round(BEAT_SEPARATION_S * fps))),
                        prominence=PEAK_PROMINENCE_DB)
    return idx[np.asarray(speech, dtype=bool)[idx]]


def _nearest_offset(times: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Return each time minus its nearest peak (peaks sorted, not empty) [s]."""
    j = np.clip(np.searchsorted(peaks, times), 1, peaks.size) - 1
    before, after = peaks[j], peaks[np.minimum(j + 1, peaks.size - 1)]
    return np.where(np.abs(times - before) <= np.abs(times - after), times - before,
                    times - after)


def stroke_alignment(audio, sr: float, angles, fps: float) -> dict:
    """Return where the strokes in speech fall against the intensity peaks, by name.

    Returns
    -------
    dict of str to float
        ``stroke_offset_median_s`` (stroke minus nearest peak; negative: the stroke leads),
        ``stroke_offset_iqr_s`` (its interquartile range), ``strokes_on_peak`` (share within
        :data:`ON_PEAK_S`), ``strokes_on_peak_chance`` (share of speech frames within
        ON_PEAK_S of a peak) and ``n_strokes``; NaN without strokes or peaks.
    """
    y, theta, n = validate(audio, sr, angles, fps)
    level = intensity_db(y, sr, n, fps=fps)
    speech = ~pause_mask(level, fps=fps)
    peaks = intensity_peak_frames(intensity_envelope(y, sr, n, fps=fps), speech,
                                  fps=fps) / fps
    strokes = stroke_frames(theta, fps=fps)
    strokes = strokes[speech[strokes]] / fps
    nan = float('nan')
    out = {'stroke_offset_median_s': nan, 'stroke_offset_iqr_s': nan,
           'strokes_on_peak': nan, 'strokes_on_peak_chance': nan,
           'n_strokes': float(len(strokes))}
    if not peaks.size:
        return out
    grid = np.flatnonzero(speech) / fps
    out['strokes_on_peak_chance'] = float(np.mean(np.abs(_nearest_offset(grid, peaks))
                                                  <= ON_PEAK_S + 1e-9))
    if strokes.size:
        off = _nearest_offset(strokes, peaks)
        q1, med, q3 = np.percentile(off, [25, 50, 75])
        out.update(stroke_offset_median_s=float(med), stroke_offset_iqr_s=float(q3 - q1),
                   strokes_on_peak=float(np.mean(np.abs(off) <= ON_PEAK_S + 1e-9)))
    return out


def evaluate_follow(audio, sr: float, angles, fps: float) -> dict:
    """Return every speech-following score of one (speech, motion) pair, by name.

    Returns
    -------
    dict of str to float
        ``intensity_logke_r`` (:func:`intensity_ke_correlation`), ``pause_ke_ratio``
        (:func:`pause_energy_ratio`), ``pause_fraction`` (share of frames in pauses),
        ``mean_ke`` [rad²/s²], ``still_fraction``, ``still_fraction_speaking`` (outside
        pauses), ``mean_joint_speed_deg_s`` [°/s], ``joint_range_4s_deg`` (mean over joints,
        [°]) and ``joint_range_4s_deg_<j>`` per joint j; ``interior_logke_r``
        (:func:`interior_correlation`), ``interior_fraction`` (share of frames in interior
        speech) and the scores of :func:`stroke_alignment`.
    """
    y, theta, n = validate(audio, sr, angles, fps)
    level = intensity_db(y, sr, n, fps=fps)
    pauses = pause_mask(level, fps=fps)
    ke = kinetic_energy(theta, fps=fps)
    ranges = joint_range(theta, fps=fps)
    speaking = ~pauses
    out = {
        'intensity_logke_r': intensity_ke_correlation(y, sr, theta, fps),
        'pause_ke_ratio': pause_energy_ratio(y, sr, theta, fps),
        'pause_fraction': float(np.mean(pauses)),
        'mean_ke': float(np.mean(ke)),
        'still_fraction': still_fraction(theta, fps=fps),
        'still_fraction_speaking': still_fraction(theta, fps=fps, mask=speaking),
        'mean_joint_speed_deg_s': mean_joint_speed(theta, fps=fps),
        'joint_range_4s_deg': float(np.mean(ranges)),
        'interior_logke_r': interior_correlation(y, sr, theta, fps),
        'interior_fraction': float(np.mean(interior_speech(pauses, fps=fps))),
    }
    out.update(stroke_alignment(y, sr, theta, fps))
    out.update({f'joint_range_4s_deg_{j}': float(r) for j, r in enumerate(ranges)})
    return out
