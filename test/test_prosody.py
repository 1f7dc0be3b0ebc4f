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

"""Raw prosody frames (eq. 1-3) and the normalised eq. 4 vector, against direct formulas."""

import numpy as np
import pytest

from gesture_synth import cli
from numpy.testing import assert_allclose

from gesture_synth.audio.io import load_speech
from gesture_synth.errors import ParameterError
from gesture_synth.audio.prosody import (ENERGY_FLOOR, NormStats, ProsodyFrames, extract_frames,
                                         prosody_features, raw_matrix, regression_delta,
                                         write_features_csv)
from gesture_synth.timing import prosody_frame_times


def make_frames(f0, voiced, rng):
    """Return ProsodyFrames with the given f0/voicing and random intensity/confidence."""
    n = len(f0)
    return ProsodyFrames(time_s=prosody_frame_times(n), intensity=rng.normal(-8, 2, n),
                         f0_hz=np.where(voiced, f0, 0.0), confidence=rng.uniform(0, 1, n),
                         voiced=np.asarray(voiced, bool))


def test_intensity_is_eq1(rng):
    y = rng.standard_normal(16000) * np.linspace(0.01, 1, 16000)
    frames = extract_frames(y)
    for k in range(len(frames)):
        s = y[k * 400:k * 400 + 800]
        assert_allclose(frames.intensity[k], np.log(np.sum(s ** 2) / 800 + ENERGY_FLOOR),
                        rtol=1e-12)


def test_frames_on_the_shared_grid(sentence_wav):
    y, sr = load_speech(sentence_wav)
    frames = extract_frames(y, sr=sr)
    assert len(frames) == 1 + (len(y) - 800) // 400
    assert_allclose(frames.time_s, prosody_frame_times(len(frames)))
    assert 0.2 < frames.voiced.mean() < 0.95
    voiced_f0 = frames.f0_hz[frames.voiced]
    assert ((voiced_f0 >= 60) & (voiced_f0 <= 500)).all()
    assert (frames.f0_hz[~frames.voiced] == 0).all()
    assert np.isfinite(frames.intensity).all() and np.isfinite(frames.confidence).all()


def test_other_rate_keeps_the_time_grid(rng):
    t = np.arange(22050) / 22050
    frames = extract_frames(np.sin(2 * np.pi * 150 * t), sr=22050)
    assert_allclose(np.diff(frames.time_s), 0.025, atol=1e-4)
    assert_allclose(frames.f0_hz, 150.0, rtol=0.01)


def test_unvoiced_frames_hold_the_last_voiced_log_f0(rng):
    voiced = np.array([0, 0, 1, 1, 0, 0, 1, 0], bool)
    f0 = np.array([0, 0, 100, 200, 0, 0, 150, 0.0])
    raw = raw_matrix(make_frames(f0, voiced, rng))
    want = np.log([np.nan, np.nan, 100, 200, 200, 200, 150, 150])
    assert_allclose(raw[:, 1], want)
    feats = prosody_features(make_frames(f0, voiced, rng))
    assert_allclose(feats[:2, 1], 0.0)
    assert_allclose(feats[4, 1], feats[5, 1])


def test_utterance_normalisation(rng):
    frames = make_frames(rng.uniform(100, 300, 200), rng.uniform(size=200) < 0.6, rng)
    feats = prosody_features(frames)
    assert feats.shape == (200, 6)
    assert_allclose(feats[:, [0, 2]].mean(axis=0), 0.0, atol=1e-12)
    assert_allclose(feats[:, [0, 2]].std(axis=0), 1.0, rtol=1e-12)
    v = frames.voiced
    assert_allclose(feats[v, 1].mean(), 0.0, atol=1e-12)
    assert_allclose(feats[v, 1].std(), 1.0, rtol=1e-12)


def test_given_stats_are_used(rng):
    frames = make_frames(np.full(50, 200.0), np.ones(50, bool), rng)
    stats = NormStats(mean=np.array([-8.0, np.log(100.0), 0.5]), std=np.array([2, 0.5, 0.25]))
    feats = prosody_features(frames, stats=stats)
    assert_allclose(feats[:, 0], (frames.intensity + 8) / 2)
    assert_allclose(feats[:, 1], np.log(2.0) / 0.5)
    assert_allclose(feats[:, 5], regression_delta((frames.confidence - 0.5) / 0.25))


@pytest.mark.parametrize('width', [1, 2, 3])
def test_regression_delta_by_loop(rng, width):
    x = rng.standard_normal((30, 3))
    got = regression_delta(x, width)
    denom = 2 * sum(n * n for n in range(1, width + 1))
    for k in range(30):
        want = sum(n * (x[min(k + n, 29)] - x[max(k - n, 0)])
                   for n in range(1, width + 1)) / denom
        assert_allclose(got[k], want, rtol=1e-12, atol=1e-12)
    assert_allclose(regression_delta(np.arange(20.0)[:, None], width)[width:-width], 1.0)
    with pytest.raises(ParameterError, match='delta width'):
        regression_delta(x, 0)


def test_csv_and_command_line(tmp_path, sentence_wav):
    out = tmp_path / 'f.csv'
    assert cli.main(['features', str(sentence_wav), '-o', str(out), '--eq4']) == 0
    header = out.read_text().splitlines()[0].split(',')
    assert header[:5] == ['time_s', 'intensity', 'f0_hz', 'confidence', 'voiced']
    table = np.loadtxt(out, delimiter=',', skiprows=1)
    y, sr = load_speech(sentence_wav)
    frames = extract_frames(y, sr=sr)
    assert table.shape == (len(frames), 11)
    assert_allclose(table[:, 2], frames.f0_hz, atol=1e-3)
    assert_allclose(table[:, 5:], prosody_features(frames), atol=1e-6)
    write_features_csv(tmp_path / 'g.csv', frames)
    assert np.loadtxt(tmp_path / 'g.csv', delimiter=',', skiprows=1).shape == (len(frames), 5)


def test_concatenate_empty():
    empty = ProsodyFrames.concatenate([])
    assert len(empty) == 0 and empty.voiced.dtype == bool


def test_voicing_thresholds_reach_the_tracker(rng):
    t = np.arange(16000) / 16000
    quiet = 0.01 * np.sin(2 * np.pi * 150 * t)    # 1 % of the peak before it: below 3 %
    assert extract_frames(quiet).voiced.all()     # alone, it is its own peak
    assert not extract_frames(quiet, running_peak=1.0).voiced.any()
    frames = extract_frames(quiet, running_peak=1.0, silence_threshold=0.0)
    assert frames.voiced.all()
    assert_allclose(frames.f0_hz, 150.0, rtol=0.01)
    assert extract_frames(quiet, running_peak=0.2).voiced.all()             # 5 % > 3 %
    assert not extract_frames(quiet, running_peak=0.2, silence_threshold=0.1).voiced.any()
    noisy = 10 * quiet + 0.05 * rng.standard_normal(len(t))   # strength 0.6-0.75
    assert extract_frames(noisy).voiced.all()
    assert not extract_frames(noisy, voicing_threshold=0.95).voiced.any()
    with pytest.raises(ParameterError, match='voicing_threshold'):
        extract_frames(quiet, voicing_threshold=0.0)
    with pytest.raises(ParameterError, match='running_peak'):
        extract_frames(quiet, running_peak=np.nan)
