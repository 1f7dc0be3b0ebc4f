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

"""The synthetic speaker's arm motion: postures, beats and strokes on the gesture phrases.

*left* / *right* raise one arm into the gesture space while the other hangs, *symmetric*
moves both mirrored and together, *asymmetric* both with different postures and amplitudes,
the right arm a little behind; *rest* lets both hang. Each phrase draws its own posture
around its class's (``POSTURE_SPREAD_DEG``) and every beat moves the hands somewhere else.

Beats: preparation (the arm rises into the phrase's posture before the speech starts),
strokes that end on prosodic peaks of the clause, each followed by a recovery that glides to
the next beat's varied start (no holds), and retraction to the hanging rest in the pause
after the sentence (partial when the pause is short).

Calibration (:class:`Targets`, from a real speaker's statistics): the stroke amplitudes of
each joint are scaled, per utterance, so that its mean speed while speaking is the real
speaker's; beats are spaced so that the stroke rate is the real speaker's.
"""

import os
from typing import NamedTuple

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import gaussian_filter1d

from gesture_synth.corpus.gesture_process import CLASS_STYLE
from gesture_synth.errors import ParameterError
from gesture_synth.motion.bvh import Bvh, BvhJoint
from gesture_synth.timing import MOTION_FPS

#: Mean posture of each class in degrees, per joint (LeftArm, LeftForeArm, RightArm,
#: RightForeArm) as (Z, Y, X) rotations; arms lie along ±X at zero (T-pose), Y is up, +Z
#: is forward. Left arm: Z < 0 lowers it (-90 hangs), Y < 0 swings it forward; the right arm
#: mirrors (Z, Y, X) -> (-Z, -Y, X). Each phrase draws its posture around its class's.
POSTURES_DEG = {
    'rest': [(-85, -8, 0), (0, -12, 0), (85, 8, 0), (0, 12, 0)],
    'symmetric': [(-50, -35, 0), (0, -60, 0), (50, 35, 0), (0, 60, 0)],
    'left': [(-50, -34, 0), (0, -56, 0), (85, 8, 0), (0, 12, 0)],
    'right': [(-85, -8, 0), (0, -12, 0), (50, 34, 0), (0, 56, 0)],
    'asymmetric': [(-30, -60, 20), (0, -90, 0), (70, 12, -10), (0, 30, 0)],
}


#: Stroke direction of the left arm's joints per unit amplitude [deg] (Z, Y, X): the upper
#: arm lifts and swings forward, the forearm flexes, before the stroke comes down through
#: them; the right arm mirrors. Each beat varies it (STROKE_VARIATION).
STROKE_DIRECTION = np.array([[14.0, -8.0, 4.0], [0.0, -22.0, 6.0]])
STROKE_VARIATION = 0.35
#: Stroke: from its start (arm up) to its end (on the prosodic peak) [s]; the end falls
#: STROKE_END_S after the peak.
STROKE_S, STROKE_END_S = 0.28, 0.03
#: Preparation into a sentence's first phrase, retraction after its last, shift between two
#: gesture phrases [s].
PREPARATION_S, RETRACTION_S, SHIFT_S = 0.8, 1.0, 0.4


#: Preparation and shifts are centred on their phrase boundary; retraction this much
#: before it, so that less of it falls in the pause [s].
RETRACTION_LEAN_S = 0.0
POSTURE_SPREAD_DEG = 10.0
GLIDE_DEG = 6.0
WOBBLE_DEG = 4.0


POSTURE_JITTER_DEG = 2.0
DRIFT_DEG = 2.0
#: Velocity peaks per beat (the stroke, and the recovery to the next beat's start).
PEAKS_PER_BEAT = 2.0


class Targets(NamedTuple):
    """What the motion is calibrated to (from a speaker-statistics YAML)."""

    speed_deg_s: tuple
    strokes_per_s: float
    source: str


def calibration_targets(stats=None) -> Targets:
    """Return the Targets of a speaker-statistics file or dict (default: the ZEGGS file)."""
    from gesture_synth.corpus.speaker_stats import load_stats, ZEGGS_STATS
    source = os.fspath(ZEGGS_STATS if stats is None else stats)
    st = stats if isinstance(stats, dict) else load_stats(stats)
    if isinstance(stats, dict):
        source = 'dict'
    try:
        speed = tuple(float(v) for v in st['speed']['mean_per_joint_deg_s'])
        rate = float(st['strokes']['per_second_speaking'])
    except (KeyError, TypeError, ValueError) as err:
        raise ParameterError(f'Speaker statistics {source!r} lack speed or strokes: '
                             f'{err}.') from err
    if len(speed) != 4 or min(speed) <= 0 or not rate > 0:
        raise ParameterError(f'Speaker statistics {source!r} need four positive joint speeds '
                             f'and a positive stroke rate; got {speed}, {rate}.')
    return Targets(speed, rate, os.path.basename(source))


def pick_beats(rng, spans: list, candidates: list, mean_gap_s: float) -> list:
    """Choose beats among the prosodic peaks: (span index, time) at least a gap apart.

    A beat's stroke must start inside its phrase, after PREPARATION_S when the phrase
    follows a rest; gaps are drawn uniformly in [0.6, 1.4] × mean_gap_s.
    """
    out, last = [], -np.inf
    gap = mean_gap_s * float(rng.uniform(0.6, 1.4))
    for k, t in candidates:
        span = spans[k]
        lead = PREPARATION_S if k == 0 or spans[k - 1].label == 'rest' else STROKE_S
        if t - lead < span.start_s or t + STROKE_END_S + 0.1 > span.end_s or t < last + gap:
            continue
        out.append((k, float(t)))
        last = t
        gap = mean_gap_s * float(rng.uniform(0.6, 1.4))
    return out


_HEAD_NOD_DEG = 3.0
_NOD_WIDTH_S = 0.08
_MIRROR = np.array([-1.0, -1.0, 1.0])  # left-arm (Z, Y, X) -> right arm
_SOFT_GAP_S = 0.35


def skeleton() -> list:
    """Return the joints of the upper-body skeleton of the corpus; offsets in cm."""
    rot = ('Zrotation', 'Yrotation', 'Xrotation')
    spec = [('Hips', -1, (0, 0, 0), None), ('Spine', 0, (0, 10, 0), None),
            ('Spine1', 1, (0, 15, 0), None), ('Neck', 2, (0, 20, 0), None),
            ('Head', 3, (0, 8, 0), (0, 15, 0))]
    for side, sgn in (('Left', 1), ('Right', -1)):
        base = len(spec)
        spec += [(f'{side}Shoulder', 2, (3 * sgn, 17, 0), None),
                 (f'{side}Arm', base, (12 * sgn, 0, 0), None),
                 (f'{side}ForeArm', base + 1, (28 * sgn, 0, 0), None),
                 (f'{side}Hand', base + 2, (25 * sgn, 0, 0), (15 * sgn, 0, 0))]
    joints = []
    for name, parent, off, end in spec:
        ch = (('Xposition', 'Yposition', 'Zposition') + rot) if parent < 0 else rot
        joints.append(BvhJoint(name, parent, np.array(off, dtype=float), ch,
                               None if end is None else np.array(end, dtype=float)))
    return joints


def motion_bvh(rng, spans: list, beats: list, clauses: list, duration_s: float,
               targets: Targets) -> Bvh:
    """Return the utterance's upper-body BVH: calibrated arms, drift, a nod per beat."""
    n = int(round(duration_s * MOTION_FPS))
    t = np.arange(n) / MOTION_FPS
    arms = _arm_angles(rng, spans, beats, clauses, t, targets)  # (n, 12) degrees
    joints = skeleton()
    frames = np.zeros((n, 6 + 3 * (len(joints) - 1)))
    frames[:, 1] = 95.0
    frames[:, 3:] = _drift(rng, t, frames.shape[1] - 3, DRIFT_DEG * 0.5)
    col = {j.name: 6 + 3 * (k - 1) for k, j in enumerate(joints) if k > 0}
    for k, name in enumerate(('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')):
        frames[:, col[name]:col[name] + 3] = arms[:, 3 * k:3 * k + 3]
    for _, tb in beats:  # a small head nod with every beat
        frames[:, col['Head'] + 2] += _HEAD_NOD_DEG * np.exp(-((t - tb) / _NOD_WIDTH_S) ** 2)
    return Bvh(joints, 1.0 / MOTION_FPS, frames)


def _arm_angles(rng, spans: list, beats: list, clauses: list, t: np.ndarray,
                targets: Targets) -> np.ndarray:
    """Return arm angles [shape=(n, 12), deg]: postures + calibrated strokes + drift."""
    speaking, inside = np.zeros(len(t), dtype=bool), np.zeros(len(t), dtype=bool)
    for t0, t1 in clauses:
        speaking[(t >= t0 - 0.15) & (t < t1 + 0.15)] = True  # joined across short gaps
    for a, b in _true_runs(speaking):  # the sentences, 0.25 s in from either end
        inside[a + int(0.25 * MOTION_FPS):b - int(0.25 * MOTION_FPS)] = True
    wobble = _wobble(rng, spans, t, inside, np.asarray(targets.speed_deg_s))
    base = _posture_track(rng, spans, t) + _drift(rng, t, 12, DRIFT_DEG) + wobble
    strokes = np.concatenate([_stroke_track(rng, spans, beats, t, arm) for arm in (0, 1)],
                             axis=1)
    gain = np.ones(4)
    if speaking.sum() > 2 and np.any(strokes):
        target = np.asarray(targets.speed_deg_s)
        for _ in range(4):  # fixed point: the mean speed grows about linearly with gain
            pose = base + strokes * np.repeat(gain, 3)
            speed = np.linalg.norm(np.gradient(pose.reshape(len(t), 4, 3), 1 / MOTION_FPS,
                                               axis=0), axis=2)[speaking].mean(axis=0)
            gain = np.clip(gain * target / np.maximum(speed, 1e-6), 0.2, 5.0)
    return base + strokes * np.repeat(gain, 3)


def _true_runs(mask: np.ndarray) -> list:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _phrase_posture(rng, label: str) -> np.ndarray:
    """Draw one phrase's posture [shape=(12,), deg] around its class's."""
    pose = np.array(POSTURES_DEG[label], dtype=float)
    jitter = rng.normal(0.0, POSTURE_JITTER_DEG, pose.shape)
    spread = rng.uniform(-POSTURE_SPREAD_DEG, POSTURE_SPREAD_DEG, (2, 3))
    spread[:, 2] *= 0.5
    spread[1, 0] = 0.0
    amp_l, amp_r = CLASS_STYLE[label]['beat']
    if amp_l:
        pose[:2] += spread
    if amp_r:
        other = (spread if label == 'symmetric' else
                 rng.uniform(-POSTURE_SPREAD_DEG, POSTURE_SPREAD_DEG, (2, 3)))
        pose[2:] += other * _MIRROR
    return np.ravel(pose + jitter)


def _posture_track(rng, spans: list, t: np.ndarray) -> np.ndarray:
    """Postures blended at the phrase changes: preparation, shift, retraction (min-jerk)."""
    targets = np.array([_phrase_posture(rng, s.label) for s in spans])
    pose = np.tile(targets[0], (len(t), 1))
    for k in range(1, len(spans)):
        b = spans[k].start_s
        if spans[k].label == 'rest':  # starts while the last words are spoken
            dur, mid = RETRACTION_S * float(rng.uniform(0.85, 1.15)), b - RETRACTION_LEAN_S
        elif spans[k - 1].label == 'rest':
            dur, mid = PREPARATION_S, b
        else:
            dur, mid = SHIFT_S, b
        start = mid - dur / 2
        u = np.clip((t - start) / dur, 0.0, 1.0)
        pose += (u ** 3 * (10 - 15 * u + 6 * u ** 2))[:, None] * (targets[k] - targets[k - 1])
    return pose


def _stroke_track(rng, spans: list, beats: list, t: np.ndarray, arm: int) -> np.ndarray:
    """Return one arm's strokes [shape=(n, 6), deg] relative to the posture (PCHIP keys).

    Per beat: the arm is up (+direction) STROKE_S before the beat and comes down through
    the posture to -direction just after it; it then glides to the next beat's start, so
    it never holds. Zero at the phrase boundaries (those at least _SOFT_GAP_S from a stroke
    key, so that no stroke is cut short) and so all through rests.
    """
    keys, soft = {}, {}
    by_span = {}
    for k, tb in beats:
        by_span.setdefault(k, []).append(tb)
    for k, span in enumerate(spans):
        soft[round(span.start_s, 6)] = soft[round(span.end_s, 6)] = np.zeros(6)
        style = CLASS_STYLE[span.label]
        amp = style['beat'][arm]
        if not amp:
            continue
        lag = style['lag'] if arm == 1 else 0.0
        sign = np.ones(3) if arm == 0 else _MIRROR
        if not by_span.get(k):  # no beat: one slow glide through the phrase
            mid = 0.5 * (span.start_s + span.end_s)
            keys[round(mid, 6)] = np.ravel(rng.normal(0.0, GLIDE_DEG, (2, 3)) * sign)
        for tb in by_span.get(k, []):
            a = amp * float(rng.uniform(0.6, 1.3))
            d = STROKE_DIRECTION * (1.0 + rng.normal(0.0, STROKE_VARIATION, (2, 3)))
            glide = rng.normal(0.0, GLIDE_DEG, (2, 3))
            down = float(rng.uniform(0.5, 0.9))
            keys[round(tb + lag - STROKE_S, 6)] = np.ravel((a * d + glide) * sign)
            keys[round(tb + lag + STROKE_END_S, 6)] = np.ravel((glide - down * a * d) * sign)
    hard = np.array(sorted(keys))
    for ts, v in soft.items():  # phrase boundaries are zero unless a stroke is near
        if not len(hard) or np.min(np.abs(hard - ts)) >= _SOFT_GAP_S:
            keys[ts] = v
    times = np.array(sorted(keys))
    values = np.array([keys[k] for k in times])
    keep = np.concatenate([[True], np.diff(times) > 0.5 / MOTION_FPS])
    curve = PchipInterpolator(times[keep], values[keep], axis=0, extrapolate=False)(t)
    return np.nan_to_num(curve)


def _wobble(rng, spans: list, t: np.ndarray, speaking: np.ndarray,
            speed_deg_s: np.ndarray) -> np.ndarray:
    """Return the small quick motion of a gesturing arm while it speaks [shape=(n, 12), deg].

    Four random sinusoids of 1.5–3.5 Hz per channel, WOBBLE_DEG in all for a joint whose
    target speed is 100°/s (in proportion otherwise), faded in and out (σ = 0.1 s) inside
    the sentences (``speaking``), in the phrases in which the arm gestures: the fine
    movement that gives a real arm its speed and acceleration between strokes without
    widening its range, and none of it in the pauses.
    """
    active = np.zeros((len(t), 2))
    for span in spans:
        on = (t >= span.start_s) & (t < span.end_s) & speaking
        for arm in (0, 1):
            active[on, arm] = float(CLASS_STYLE[span.label]['beat'][arm] > 0)
    active = gaussian_filter1d(active, 0.1 * MOTION_FPS, axis=0, mode='nearest')
    f = rng.uniform(1.5, 3.5, (4, 12))
    ph = rng.uniform(0, 2 * np.pi, (4, 12))
    w = 0.5 * WOBBLE_DEG * np.sin(2 * np.pi * f[None] * t[:, None, None] + ph[None]).sum(axis=1)
    return w * np.repeat(active, 6, axis=1) * np.repeat(speed_deg_s / 100.0, 3)


def _drift(rng, t: np.ndarray, m: int, amp_deg: float) -> np.ndarray:
    """Return a slow smooth wander: three random sinusoids (0.05–0.4 Hz) per channel [deg]."""
    f = rng.uniform(0.05, 0.4, (3, m))
    ph = rng.uniform(0, 2 * np.pi, (3, m))
    return amp_deg * np.sin(2 * np.pi * f[None] * t[:, None, None] + ph[None]).sum(axis=1)
