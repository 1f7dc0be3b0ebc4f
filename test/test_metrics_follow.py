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

"""Known-answer tests of the speech-following scores (motion that moves when a tone is on)."""

import numpy as np
from numpy.testing import assert_allclose
import pytest

from gesture_synth.evaluation import metrics
from gesture_synth.evaluation import follow as mf
from gesture_synth.errors import ParameterError

SR = 16000
FPS = 30.0


def _tone_bursts(on_spans, duration_s, *, amplitude=0.3):
    """Return a 220 Hz tone that sounds during the (start_s, end_s) spans, silent elsewhere."""
    t = np.arange(int(duration_s * SR)) / SR
    on = np.zeros_like(t, dtype=bool)
    for a, b in on_spans:
        on |= (t >= a) & (t < b)
    return amplitude * np.sin(2 * np.pi * 220 * t) * on


def _moving_when(on_spans, duration_s, *, n_joints=4, rate_hz=2.0, amplitude=0.3):
    """Return joints that swing (rate_hz) during the spans and hold still elsewhere [rad]."""
    t = np.arange(int(duration_s * FPS)) / FPS
    gate = np.zeros_like(t)
    for a, b in on_spans:
        gate[(t >= a) & (t < b)] = 1.0
    # integrate a gated velocity so the pose is continuous across the gate edges
    vel = gate * np.cos(2 * np.pi * rate_hz * t) * amplitude * 2 * np.pi * rate_hz
    pose = np.cumsum(vel) / FPS
    return np.repeat(np.repeat(pose[:, None, None], n_joints, axis=1), 3, axis=2)


SPANS = [(0.5, 2.5), (3.5, 5.0), (6.5, 9.0), (10.0, 11.5)]   # pauses of 1–1.5 s between


def test_motion_that_moves_only_while_the_tone_sounds_follows_it():
    audio = _tone_bursts(SPANS, 12.0)
    angles = _moving_when(SPANS, 12.0)
    scores = mf.evaluate_follow(audio, SR, angles, FPS)
    assert scores['intensity_logke_r'] > 0.8
    assert scores['pause_ke_ratio'] < 0.05      # only the ±2-frame derivative leaks in
    assert 0.2 < scores['pause_fraction'] < 0.5
    # the same motion against speech with the bursts elsewhere follows it far less
    shifted = _tone_bursts([(a + 1.0, b + 1.0) for a, b in SPANS], 12.0)
    other = mf.evaluate_follow(shifted, SR, angles, FPS)
    assert other['intensity_logke_r'] < 0.5 * scores['intensity_logke_r']
    assert other['pause_ke_ratio'] > 10 * scores['pause_ke_ratio']


def test_a_still_motion_is_all_still_and_has_no_correlation():
    audio = _tone_bursts(SPANS, 12.0)
    angles = np.full((360, 4, 3), 0.2)
    scores = mf.evaluate_follow(audio, SR, angles, FPS)
    assert scores['still_fraction'] == 1.0 and scores['still_fraction_speaking'] == 1.0
    assert scores['mean_ke'] == 0.0 and scores['mean_joint_speed_deg_s'] == 0.0
    assert scores['joint_range_4s_deg'] == 0.0
    assert np.isnan(scores['intensity_logke_r']) and np.isnan(scores['pause_ke_ratio'])


def test_constant_speed_gives_known_speed_energy_and_range():
    # one joint turns at 20°/s about one axis, the other stands still: 120 frames = 4 s
    t = np.arange(120) / FPS
    angles = np.zeros((120, 2, 3))
    angles[:, 0, 1] = np.deg2rad(20.0) * t
    speeds = mf.joint_speeds(angles, fps=FPS)
    assert_allclose(speeds[2:-2, 0], 20.0, rtol=1e-9)
    assert_allclose(speeds[:, 1], 0.0, atol=1e-12)
    assert_allclose(mf.kinetic_energy(angles, fps=FPS)[2:-2], np.deg2rad(20.0) ** 2, rtol=1e-9)
    assert_allclose(mf.joint_range(angles, fps=FPS), [20.0 * 119 / FPS, 0.0], rtol=1e-9)
    # joint 0 moves at 20°/s > 10°/s everywhere but the flattened ends: no still frame inside
    assert mf.still_fraction(angles[2:-2], fps=FPS) < 0.1
    assert mf.mean_joint_speed(angles, fps=FPS) == pytest.approx(10.0, rel=0.05)


def test_kinetic_energy_is_eq_23_summed_over_joints(rng):
    angles = np.cumsum(rng.normal(0, 0.01, size=(200, 4, 3)), axis=0)
    per_joint = metrics.kinetic_energy(angles, fps=FPS)          # the package's eq. 23
    assert_allclose(mf.kinetic_energy(angles, fps=FPS), per_joint.sum(axis=1), rtol=1e-10)


def test_flat_channel_layout_reads_as_joints_of_three(rng):
    angles = rng.normal(0, 0.1, size=(90, 4, 3))
    assert_allclose(mf.joint_speeds(angles.reshape(90, 12), fps=FPS),
                    mf.joint_speeds(angles, fps=FPS))
    assert mf.joint_speeds(angles.reshape(90, 12)[:, :5], fps=FPS).shape == (90, 5)


def test_pause_rule_needs_half_a_second_and_keeps_a_hangover():
    level = np.full(300, -20.0)
    level[60:72] = -80.0          # 0.4 s gap: not a pause
    level[150:180] = -80.0        # 1.0 s gap: a pause, minus the 0.2 s hangover
    pauses = mf.pause_mask(level, fps=FPS)
    assert not pauses[60:72].any()
    assert pauses[156:180].all() and not pauses[:156].any() and not pauses[180:].any()
    assert mf.speech_activity(level, fps=FPS)[150:156].all()


def test_intensity_envelope_is_the_frame_rms_in_db():
    audio = _tone_bursts([(0.0, 2.0)], 4.0, amplitude=0.5)
    level = mf.intensity_db(audio, SR, 120, fps=FPS)
    assert_allclose(level[5:55], 20 * np.log10(0.5 / np.sqrt(2)), atol=0.05)
    assert_allclose(level[65:], level.max() - mf.FLOOR_DB)
    assert np.all(np.isfinite(mf.intensity_envelope(audio, SR, 120, fps=FPS)))


@pytest.mark.parametrize('audio, sr, angles, fps, match', [
    (np.zeros(SR), SR, np.zeros((30, 4, 3)), 0.0, 'fps'),
    (np.zeros(SR), -1, np.zeros((30, 4, 3)), FPS, 'sample rate'),
    (np.zeros(SR), SR, np.zeros((30, 4, 3, 1)), FPS, 'shape'),
    (np.zeros(SR), SR, np.full((30, 4, 3), np.nan), FPS, 'NaN'),
    (np.zeros(SR), SR, np.zeros((3, 4, 3)), FPS, 'at least 5'),
    (np.zeros(5 * SR), SR, np.zeros((30, 4, 3)), FPS, 'differ by at most'),
    (np.zeros((SR, 2, 2)), SR, np.zeros((30, 4, 3)), FPS, 'audio has shape'),
])
def test_bad_input_is_refused_with_a_reason(audio, sr, angles, fps, match):
    with pytest.raises(ParameterError, match=match):
        mf.evaluate_follow(audio, sr, angles, fps)


def test_integer_stereo_speech_is_accepted():
    audio = (_tone_bursts(SPANS, 12.0) * 32767).astype(np.int16)
    stereo = np.stack([audio, audio], axis=1)
    a = mf.evaluate_follow(stereo, SR, _moving_when(SPANS, 12.0), FPS)
    b = mf.evaluate_follow(audio / 32767.0, SR, _moving_when(SPANS, 12.0), FPS)
    assert a['intensity_logke_r'] == pytest.approx(b['intensity_logke_r'], abs=1e-3)
    assert all(isinstance(v, float) for v in a.values())
