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

"""What a speaker's arms do while they talk: the statistics a synthetic speaker reproduces.

:func:`measure` reads speech + motion-capture pairs and returns plain numbers (a dict that
:func:`write_stats` saves as YAML): no motion and no audio, so the statistics of licensed
recordings can be shipped where the recordings cannot. Angles are the arm joints' Euler
angles in degrees (eq. 6 without the derivative), times in seconds. The rules:

- **Speech / pause.** Eq. 1 intensity on the 50 / 25 ms grid; a frame is speech when it is
  above ``floor + 0.25·(p95 − floor)``, floor = 10th percentile of the frames above the
  take's digital-silence level; gaps under ``MIN_PAUSE_S`` are filled (stop closures) and
  speech runs under ``MIN_SPEECH_S`` dropped. Pauses are the remaining non-speech runs.
- **Speed.** Joint speed = ‖dθ/dt‖ of one joint's three angles [°/s] (central
  differences); acceleration likewise. A frame is *still* when every joint is under
  ``STILL_DEG_S``.
- **Strokes.** Peaks of the arm-speed envelope Σ_joints ‖dθ/dt‖ (Gaussian-smoothed, σ =
  50 ms), at least 0.2 s apart, with a prominence of at least 10 % of the envelope's 5–95 %
  range and ``MIN_STROKE_DEG_S``. A stroke is *left* / *right* when that arm's share of the
  envelope at the peak is at least 2/3, else *both*. Its alignment is its offset from the
  nearest prosodic peak (intensity peaks inside speech, ≥ 0.2 s apart; positive: the
  stroke is late); chance = the share of speech time within the tolerance of a peak.
- **Phrases.** Boundaries at the deep minima of the envelope (σ = 0.1 s) — below
  ``PHRASE_DIP`` × its median over speech — and holds; a phrase lies between two
  boundaries. Its class: *rest* (both hands at rest), else *left*, *right* or *both* by
  the arms' shares of its kinetic energy (≥ 0.7 for one arm).
- **Ranges.** Per joint, the largest of its three angles' max − min inside 4 s windows
  (hop 2 s); the median over windows.
- **Rest.** A hand is at rest when it is within ``REST_DISTANCE`` arm lengths of where it
  would be with the arm hanging straight down (world −Y, BVH convention), by forward
  kinematics of the BVH. A pause *retracts* when both hands reach rest inside it.
"""

import logging
import os
import pathlib

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks
from scipy.spatial.transform import Rotation

from gesture_synth.audio.io import load_audio
from gesture_synth.motion.bvh import Bvh, read_bvh
from gesture_synth.errors import MotionError, ParameterError
from gesture_synth.resources import data_path
from gesture_synth.evaluation.metrics import kinetic_energy
from gesture_synth.motion.arm import arm_motion, DEFAULT_ARM_JOINTS
from gesture_synth.audio.prosody import frame_intensity
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, HOP_S, MOTION_FPS, n_prosody_frames, \
    prosody_frame_times, WORKING_SR

logger = logging.getLogger(__name__)

STATS_FORMAT = 1
#: The statistics of the real ZEGGS speaker that ship with the package.
ZEGGS_STATS = data_path('speaker_stats_zeggs.yaml')
#: Non-speech runs shorter than this are stop closures, filled [s] (the measurement's rule on
#: eq. 1 intensity; not the synthesis's rest rule,
#: :data:`gesture_synth.audio.speech_activity.MIN_PAUSE_S`, which works on the envelope).
MIN_PAUSE_S = 0.3
MIN_SPEECH_S = 0.1
STILL_DEG_S = 10.0
MIN_STROKE_DEG_S = 20.0
STROKE_SEPARATION_S = 0.2
ALIGN_TOLERANCE_S = 0.2
PHRASE_DIP = 0.35
WINDOW_S, WINDOW_HOP_S = 4.0, 2.0
REST_DISTANCE = 0.3
LONG_PAUSE_S = 0.5
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


# --- per-frame series --------------------------------------------------------------------

def speech_activity(y: np.ndarray, sr: int = WORKING_SR) -> tuple:
    """Return (frame times [s], speech mask) on the prosody grid (rule in the module doc)."""
    y = np.asarray(y, dtype=float)
    n = n_prosody_frames(len(y))
    if n < 2:
        raise ParameterError(f'{len(y) / sr:.3f} s of audio is too short to find speech in.')
    level = frame_intensity(y, n, FRAME_LENGTH, HOP_LENGTH)
    above = level[level > level.min() + 0.5]
    if len(above) < 2:
        return prosody_frame_times(n), np.zeros(n, dtype=bool)
    floor, top = np.percentile(above, 10), np.percentile(level, 95)
    speech = level > floor + 0.25 * (top - floor)
    speech = _fill_runs(speech, False, int(round(MIN_PAUSE_S / HOP_S)), inner_only=True)
    speech = _fill_runs(speech, True, int(round(MIN_SPEECH_S / HOP_S)))
    return prosody_frame_times(n), speech


def _runs(mask: np.ndarray) -> list:
    """Return the (start, stop) index pairs of the True runs of mask."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _fill_runs(mask, value: bool, shorter_than: int, *, inner_only: bool = False):
    """Flip the runs of ``value`` shorter than shorter_than frames (inner ones only if asked)."""
    out = mask.copy()
    for a, b in _runs(mask == value):
        if b - a < shorter_than and not (inner_only and (a == 0 or b == len(mask))):
            out[a:b] = not value
    return out


def joint_speed(angles_deg: np.ndarray, fps: float) -> np.ndarray:
    """Return each joint's angular speed ‖dθ/dt‖ [shape=(T, J), °/s]."""
    return np.linalg.norm(np.gradient(angles_deg, 1.0 / fps, axis=0), axis=2)


def stroke_peaks(angles_deg: np.ndarray, fps: float) -> np.ndarray:
    """Return the frame indices of the strokes (arm-speed envelope peaks, module doc)."""
    env = gaussian_filter1d(joint_speed(angles_deg, fps).sum(axis=1), 0.05 * fps,
                            mode='nearest')
    lo, hi = np.percentile(env, [5, 95])
    prom = max(0.1 * (hi - lo), MIN_STROKE_DEG_S)
    idx, _ = find_peaks(env, distance=max(1, int(round(STROKE_SEPARATION_S * fps))),
                        prominence=prom, height=MIN_STROKE_DEG_S)
    return idx


def hand_rest_distance(bvh: Bvh, joints=DEFAULT_ARM_JOINTS, *, fps=MOTION_FPS) -> np.ndarray:
    """Return each hand's distance from hanging straight down [shape=(T, 2), arm lengths].

    Forward kinematics of the BVH (intrinsic rotations in each joint's channel order,
    degrees): the hand is the first child of each forearm; the arm length is the upper arm
    plus the forearm; 'down' is world −Y. Resampled to fps like :func:`motion.arm_motion`.
    """
    names = bvh.joint_names
    out = []
    for arm, fore in (joints[:2], joints[2:]):
        kids = [k for k, j in enumerate(bvh.joints) if j.parent == names.index(fore)]
        if not kids:
            raise MotionError(f'Joint {fore!r} has no child (hand) joint to measure rest by.')
        pos = _world_positions(bvh, [names.index(arm), kids[0]])
        length = (np.linalg.norm(bvh.joint(fore).offset)
                  + np.linalg.norm(bvh.joints[kids[0]].offset))
        target = pos[0] - np.array([0.0, length, 0.0])
        out.append(np.linalg.norm(pos[1] - target, axis=1) / length)
    d = np.stack(out, axis=1)
    if abs(bvh.fps - fps) > 1e-3 * fps:
        t_out = np.arange(int(np.floor((bvh.n_frames - 1) / bvh.fps * fps + 1e-9)) + 1) / fps
        d = np.stack([np.interp(t_out, np.arange(bvh.n_frames) / bvh.fps, c) for c in d.T], 1)
    return d


def _world_positions(bvh: Bvh, targets: list) -> list:
    """World positions [shape=(T, 3)] of the joints ``targets`` (indices), root at origin."""
    n = bvh.n_frames
    rot, pos = {}, {}
    chain = set()
    for t in targets:
        while t >= 0:
            chain.add(t)
            t = bvh.joints[t].parent
    for k in sorted(chain):
        j = bvh.joints[k]
        order = j.rotation_order
        local = (Rotation.from_euler(order, bvh.frames[:, bvh.rotation_index(j.name)],
                                     degrees=True) if order else Rotation.identity(n))
        if j.parent < 0:
            rot[k], pos[k] = local, np.zeros((n, 3))
        else:
            rot[k] = rot[j.parent] * local
            pos[k] = pos[j.parent] + rot[j.parent].apply(j.offset)
    return [pos[t] for t in targets]


# --- one take ----------------------------------------------------------------------------

class Take:
    """The per-frame series of one speech + motion pair, on the motion grid (fps).

    Attributes: ``angles`` [shape=(T, J, 3), °], ``speaking`` [shape=(T,), bool],
    ``intensity`` [shape=(T,)] (eq. 1), ``prosodic_peaks`` [s], ``rest`` [shape=(T, 2),
    arm lengths, or None], ``fps``.
    """

    def __init__(self, angles_deg, fps, y, sr=WORKING_SR, rest=None):
        self.angles = np.asarray(angles_deg, dtype=float)
        self.fps = float(fps)
        n = len(self.angles)
        if n < 3:
            raise ParameterError(f'{n} motion frames are too few to measure.')
        times, speech = speech_activity(y, sr)
        level = frame_intensity(np.asarray(y, dtype=float), len(times), FRAME_LENGTH,
                                HOP_LENGTH)
        t = np.arange(n) / self.fps
        idx = np.clip(np.rint((t - times[0]) / HOP_S).astype(int), 0, len(times) - 1)
        self.speaking, self.intensity = speech[idx], level[idx]
        smooth = gaussian_filter1d(level, 1.0)
        peaks, _ = find_peaks(smooth, distance=int(round(STROKE_SEPARATION_S / HOP_S)),
                              prominence=0.1 * np.ptp(np.percentile(level, [5, 95])))
        self.prosodic_peaks = times[peaks[speech[peaks]]]
        self.rest = None if rest is None else np.asarray(rest, dtype=float)[:n]

    @classmethod
    def from_files(cls, wav, bvh_path, joints=DEFAULT_ARM_JOINTS):
        """Read a pair: WAV (any rate) and BVH of the same take."""
        y, sr = load_audio(wav)
        bvh = read_bvh(bvh_path)
        motion = arm_motion(bvh, joints=joints)
        if abs(len(y) / sr - len(motion) / motion.fps) > 1.0:
            raise MotionError(f'{os.fspath(wav)!r} lasts {len(y) / sr:.2f} s but '
                              f'{os.fspath(bvh_path)!r} {len(motion) / motion.fps:.2f} s: '
                              'give the speech and motion of the same take.')
        rest = hand_rest_distance(bvh, joints, fps=motion.fps)
        return cls(np.rad2deg(motion.angles), motion.fps, y, sr, rest)


# --- statistics ---------------------------------------------------------------------------

def _q(x) -> dict:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {f'q{int(q * 100)}': None for q in QUANTILES}
    return {f'q{int(q * 100)}': _r(np.quantile(x, q)) for q in QUANTILES}


def _r(x, digits: int = 4):
    """Round to ``digits`` significant digits as a plain float (None for NaN)."""
    x = float(x)
    if not np.isfinite(x):
        return None
    return float(f'{x:.{digits}g}')


def measure(takes: list, *, joint_names=DEFAULT_ARM_JOINTS) -> dict:
    """Return the statistics of takes (a list of :class:`Take`) as a YAML-ready dict."""
    if not takes:
        raise ParameterError('measure needs at least one take.')
    fps = takes[0].fps
    ang = np.concatenate([t.angles for t in takes])
    spk = np.concatenate([t.speaking for t in takes])
    speed = np.concatenate([joint_speed(t.angles, t.fps) for t in takes])
    acc = np.concatenate([np.linalg.norm(np.gradient(np.gradient(t.angles, 1 / t.fps, axis=0),
                                                     1 / t.fps, axis=0), axis=2)
                          for t in takes])
    ke = np.concatenate([kinetic_energy(np.deg2rad(t.angles), fps=t.fps).sum(axis=1)
                         for t in takes])
    total_s, speech_s = len(spk) / fps, spk.sum() / fps
    if speech_s < 1.0:
        raise ParameterError(f'The takes hold {speech_s:.2f} s of speech; at least 1 s is '
                             'needed to measure a speaker.')
    pauses = [(b - a) / t.fps for t in takes for a, b in _runs(~t.speaking)]
    runs = [(b - a) / t.fps for t in takes for a, b in _runs(t.speaking)]
    stats = {'format': STATS_FORMAT, 'joints': list(joint_names),
             'duration_s': _r(total_s), 'n_takes': len(takes)}
    stats['speech'] = {
        'speech_fraction': _r(speech_s / total_s),
        'pauses_per_minute': _r(len(pauses) / total_s * 60),
        'pause_s': _q(pauses), 'speech_run_s': _q(runs),
    }
    per_joint = speed[spk].mean(axis=0)
    stats['speed'] = {
        'mean_deg_s': _r(speed.mean()),
        'mean_speaking_deg_s': _r(speed[spk].mean()),
        'mean_per_joint_deg_s': [_r(v) for v in per_joint],
        'speaking_deg_s': _q(speed[spk]), 'pause_deg_s': _q(speed[~spk]),
        'acceleration_deg_s2': _q(acc[spk]),
        'still_fraction_speaking': _r(np.mean(np.all(speed[spk] < STILL_DEG_S, axis=1))),
        'still_fraction_all': _r(np.mean(np.all(speed < STILL_DEG_S, axis=1))),
        'still_threshold_deg_s': STILL_DEG_S,
    }
    stats['energy'] = {
        'pause_to_speech_ke': _r(ke[~spk].mean() / ke[spk].mean())
        if (~spk).any() and ke[spk].mean() > 0 else None,
        'r_intensity_log_ke': _r(_intensity_energy_r(takes)),
    }
    stats['ranges'] = _ranges(takes)
    stats['strokes'] = _strokes(takes, speech_s)
    stats['phrases'] = _phrases(takes)
    stats['rest'] = _rest(takes)
    stats['pose'] = {'median_deg': np.round(np.median(ang[spk], axis=0), 1).tolist()}
    return stats


def _intensity_energy_r(takes) -> float:
    """Pearson r of intensity and log kinetic energy, both smoothed over 0.5 s."""
    xs, ys = [], []
    for t in takes:
        e = kinetic_energy(np.deg2rad(t.angles), fps=t.fps).sum(axis=1)
        xs.append(gaussian_filter1d(t.intensity, 0.25 * t.fps))
        ys.append(gaussian_filter1d(np.log(e + 1e-3), 0.25 * t.fps))
    x, y = np.concatenate(xs), np.concatenate(ys)
    if np.std(x) == 0 or np.std(y) == 0:
        return float('nan')
    return float(np.corrcoef(x, y)[0, 1])


def _ranges(takes) -> dict:
    per_window = []
    for t in takes:
        w, h = int(round(WINDOW_S * t.fps)), int(round(WINDOW_HOP_S * t.fps))
        for s in range(0, len(t.angles) - w + 1, h):
            seg = t.angles[s:s + w]
            per_window.append((seg.max(axis=0) - seg.min(axis=0)).max(axis=1))
    if not per_window:
        return {'window_s': WINDOW_S, 'median_deg': None}
    r = np.array(per_window)
    return {'window_s': WINDOW_S, 'hop_s': WINDOW_HOP_S,
            'median_deg': [_r(v) for v in np.median(r, axis=0)],
            'q25_deg': [_r(v) for v in np.quantile(r, 0.25, axis=0)],
            'q75_deg': [_r(v) for v in np.quantile(r, 0.75, axis=0)]}


def _strokes(takes, speech_s: float) -> dict:
    offsets, hands, intervals, peak_speed = [], [], [], []
    n_speaking, chance_num, chance_den = 0, 0, 0
    for t in takes:
        sp = joint_speed(t.angles, t.fps)
        idx = stroke_peaks(t.angles, t.fps)
        idx = idx[t.speaking[idx]]
        n_speaking += len(idx)
        intervals += list(np.diff(idx) / t.fps)
        env = gaussian_filter1d(sp, 0.05 * t.fps, axis=0, mode='nearest')
        left = env[idx, :2].sum(axis=1) / np.maximum(env[idx].sum(axis=1), 1e-9)
        hands += ['left' if s >= 2 / 3 else 'right' if s <= 1 / 3 else 'both' for s in left]
        peak_speed += list(env[idx].sum(axis=1))
        peaks = t.prosodic_peaks
        if len(peaks) and len(idx):
            times = idx / t.fps
            near = peaks[np.argmin(np.abs(times[:, None] - peaks[None]), axis=1)]
            offsets += list(times - near)
        grid = np.flatnonzero(t.speaking) / t.fps
        if len(peaks) and len(grid):
            chance_num += int(np.sum(np.min(np.abs(grid[:, None] - peaks[None]), axis=1)
                                     <= ALIGN_TOLERANCE_S))
            chance_den += len(grid)
    off = np.array(offsets)
    n_peaks = sum(len(t.prosodic_peaks) for t in takes)
    return {
        'per_second_speaking': _r(n_speaking / speech_s),
        'prosodic_peaks_per_second': _r(n_peaks / speech_s),
        'interval_s': _q(intervals),
        'envelope_peak_deg_s': _q(peak_speed),
        'offset_to_prosodic_peak_median_s': _r(np.median(off)) if off.size else None,
        'within_tolerance_fraction': _r(np.mean(np.abs(off) <= ALIGN_TOLERANCE_S))
        if off.size else None,
        'within_tolerance_chance': _r(chance_num / chance_den) if chance_den else None,
        'tolerance_s': ALIGN_TOLERANCE_S,
        'hands': {k: _r(hands.count(k) / max(len(hands), 1))
                  for k in ('left', 'right', 'both')},
    }


def _phrases(takes) -> dict:
    durs = {'rest': [], 'left': [], 'right': [], 'both': []}
    strokes_per = []
    for t in takes:
        sp = joint_speed(t.angles, t.fps)
        env = gaussian_filter1d(sp.mean(axis=1), 0.1 * t.fps, mode='nearest')
        ref = np.median(env[t.speaking]) if t.speaking.any() else np.median(env)
        dips, _ = find_peaks(-env, height=-PHRASE_DIP * ref, plateau_size=1)
        bounds = np.unique(np.concatenate([[0], dips, [len(env)]]))
        strokes = stroke_peaks(t.angles, t.fps)
        ke = kinetic_energy(np.deg2rad(t.angles), fps=t.fps)
        for a, b in zip(bounds[:-1], bounds[1:]):
            if b - a < 2:
                continue
            e = ke[a:b]
            left = e[:, :2].sum() / max(e.sum(), 1e-12)
            at_rest = t.rest is not None and np.all(np.median(t.rest[a:b], axis=0)
                                                    < REST_DISTANCE)
            cls = ('rest' if at_rest or np.max(sp[a:b]) < STILL_DEG_S else
                   'left' if left >= 0.7 else 'right' if left <= 0.3 else 'both')
            durs[cls].append((b - a) / t.fps)
            if cls != 'rest':
                strokes_per.append(int(np.sum((strokes >= a) & (strokes < b))))
    n = sum(len(v) for v in durs.values())
    return {'boundary_rule': f'envelope dips below {PHRASE_DIP} x its speech median',
            'duration_s': _q([d for v in durs.values() for d in v]),
            'strokes_per_phrase_median': _r(np.median(strokes_per)) if strokes_per else None,
            'classes': {k: {'share': _r(len(v) / max(n, 1)), 'duration_s': _q(v)}
                        for k, v in durs.items()}}


def _rest(takes) -> dict:
    if any(t.rest is None for t in takes):
        return {}
    reached, min_d = [], []
    for t in takes:
        for a, b in _runs(~t.speaking):
            if (b - a) / t.fps >= LONG_PAUSE_S:
                d = t.rest[a:b].max(axis=1).min()
                min_d.append(d)
                reached.append(d < REST_DISTANCE)
    spk = np.concatenate([t.rest[t.speaking] for t in takes])
    return {'distance_unit': 'arm lengths from hanging straight down',
            'rest_distance': REST_DISTANCE, 'long_pause_s': LONG_PAUSE_S,
            'n_long_pauses': len(reached),
            'retract_fraction': _r(np.mean(reached)) if reached else None,
            'pause_min_distance_median': _r(np.median(min_d)) if min_d else None,
            'speaking_distance_median': [_r(v) for v in np.median(spk, axis=0)],
            'speaking_at_rest_fraction': [_r(v) for v in
                                          np.mean(spk < REST_DISTANCE, axis=0)]}


# --- files and command line ----------------------------------------------------------------

def write_stats(path, stats: dict, *, command: str = None, sources=()) -> pathlib.Path:
    """Write stats as YAML, with a header comment naming the command that made them."""
    import yaml
    path = pathlib.Path(path)
    head = ['# Statistics of a speaker\'s arm motion with speech '
            '(gesture_synth.corpus.speaker_stats).',
            '# Summary numbers only: no motion, no audio, nothing that reconstructs either.']
    if sources:
        head.append('# Takes: ' + ', '.join(pathlib.Path(p).stem for p in sources))
    if command:
        head.append(f'# Made with: {command}')
    path.write_text('\n'.join(head) + '\n' + yaml.safe_dump(stats, sort_keys=False,
                                                            width=99), encoding='utf-8')
    return path


def load_stats(path=None) -> dict:
    """Read a statistics YAML (default: the shipped real-speaker statistics, ZEGGS_STATS)."""
    import yaml
    path = pathlib.Path(ZEGGS_STATS if path is None else path)
    try:
        stats = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as err:
        raise ParameterError(f'Cannot read speaker statistics {os.fspath(path)!r}: '
                             f'{err}.') from err
    if not isinstance(stats, dict) or stats.get('format') != STATS_FORMAT:
        raise ParameterError(f'{os.fspath(path)!r} is not a format-{STATS_FORMAT} speaker '
                             'statistics file; make one with `gesture-synth measure-speaker`.')
    return stats


def measure_files(audio: list, bvh: list, joints=DEFAULT_ARM_JOINTS, *,
                  progress: bool = True) -> dict:
    """Measure the statistics of speech files and their motion files, paired in order."""
    if len(audio) != len(bvh):
        raise ParameterError(f'Give one --bvh file per --audio file (got {len(audio)} '
                             f'audio, {len(bvh)} bvh).')
    pairs = list(zip(audio, bvh))
    if progress:
        from tqdm import tqdm
        pairs = tqdm(pairs, desc='takes', unit='take')
    takes = [Take.from_files(a, b, tuple(joints)) for a, b in pairs]
    return measure(takes, joint_names=tuple(joints))
