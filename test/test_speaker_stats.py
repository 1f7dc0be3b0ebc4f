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

"""Speaker statistics: known-answer motion and speech, the files, the shipped ZEGGS numbers."""

import numpy as np
import pytest
from scipy.io import wavfile
from scipy.special import erf

from gesture_synth import cli
from gesture_synth.corpus import speaker_stats as ss
from gesture_synth.motion.bvh import Bvh, write_bvh
from gesture_synth.corpus.synthetic_motion import skeleton
from gesture_synth.errors import ParameterError

SR, FPS = 16000, 30.0


def syllables(times, duration_s, rng, *, width_s=0.45):
    """Return speech-like audio: a 200 Hz burst with a Hann envelope centred on each time."""
    n = int(duration_s * SR)
    y = rng.normal(0.0, 1e-4, n)
    w = int(width_s * SR)
    burst = 0.3 * np.hanning(w) * np.sin(2 * np.pi * 200 * np.arange(w) / SR)
    for t in times:
        i = int(t * SR) - w // 2
        y[i:i + w] += burst
    return y


def strokes(times, duration_s, *, amp_deg=20.0, sigma_s=0.06):
    """Return arm angles [shape=(T, 4, 3), deg] whose speed peaks exactly at the given times.

    The left forearm makes smooth steps (erf) of alternating sign, so its speed is a
    Gaussian bump centred on each time.
    """
    t = np.arange(int(duration_s * FPS)) / FPS
    ang = np.zeros((len(t), 4, 3))
    ang[:, 0, 0] = -80.0
    ang[:, 2, 0] = 80.0
    for k, tk in enumerate(times):
        ang[:, 1, 1] += (-1) ** k * amp_deg * 0.5 * (1 + erf((t - tk) / (np.sqrt(2) * sigma_s)))
    return ang


@pytest.fixture
def sentence():
    """Two sentences of five syllables 0.6 s apart, with pauses between and after them."""
    times = np.concatenate([1.0 + 0.6 * np.arange(5), 6.0 + 0.6 * np.arange(5)])
    return times, 10.0


def test_speech_activity_finds_sentences_and_pauses(rng, sentence):
    times, dur = sentence
    t, speech = ss.speech_activity(syllables(times, dur, rng), SR)
    assert speech[(t > 1.2) & (t < 3.6)].all()  # gaps between syllables are filled
    assert not speech[(t > 4.3) & (t < 5.6)].any()  # the pause
    assert not speech[t > 9.5].any()


def test_strokes_on_the_syllables_are_recovered(rng, sentence):
    times, dur = sentence
    take = ss.Take(strokes(times, dur), FPS, syllables(times, dur, rng), SR)
    idx = ss.stroke_peaks(take.angles, FPS)
    np.testing.assert_allclose(idx / FPS, times, rtol=0, atol=1.5 / FPS)
    stats = ss.measure([take])
    speech_s = stats['speech']['speech_fraction'] * stats['duration_s']
    assert stats['strokes']['per_second_speaking'] == pytest.approx(10 / speech_s, rel=1e-3)
    assert abs(stats['strokes']['offset_to_prosodic_peak_median_s']) <= 1 / FPS
    assert stats['strokes']['within_tolerance_fraction'] == 1.0
    assert stats['strokes']['hands'] == {'left': 1.0, 'right': 0.0, 'both': 0.0}
    assert stats['strokes']['interval_s']['q50'] == pytest.approx(0.6, abs=1 / FPS)
    # a 20 deg step every 0.6 s: the forearm's 4 s windows span one step
    assert stats['ranges']['median_deg'][1] == pytest.approx(20.0, abs=0.5)


def test_strokes_off_the_syllables_are_not_aligned(rng, sentence):
    times, dur = sentence
    take = ss.Take(strokes(times + 0.25, dur), FPS, syllables(times, dur, rng), SR)
    s = ss.measure([take])['strokes']
    assert s['within_tolerance_fraction'] < 0.2
    assert s['offset_to_prosodic_peak_median_s'] == pytest.approx(0.25, abs=1.5 / FPS)


def test_still_motion_is_still(rng, sentence):
    times, dur = sentence
    ang = np.tile([[-80.0, -10, 0], [0, -15, 0], [80, 10, 0], [0, 15, 0]], (int(dur * FPS), 1, 1))
    stats = ss.measure([ss.Take(ang, FPS, syllables(times, dur, rng), SR)])
    assert stats['speed']['still_fraction_speaking'] == 1.0
    assert stats['speed']['mean_deg_s'] == 0.0
    assert stats['strokes']['per_second_speaking'] == 0.0
    assert stats['energy']['pause_to_speech_ke'] is None  # 0 / 0
    assert stats['ranges']['median_deg'] == [0.0] * 4


def test_pause_energy_ratio(rng, sentence):
    """A forearm that sways 4 times faster in speech than in pauses (continuous phase)."""
    times, dur = sentence
    take = ss.Take(np.zeros((int(dur * FPS), 4, 3)), FPS, syllables(times, dur, rng), SR)
    freq = np.where(take.speaking, 1.0, 0.25)
    phase = 2 * np.pi * np.cumsum(freq) / FPS
    take.angles[:, 1, 1] = 10.0 * np.sin(phase)
    speed2 = (freq * np.cos(phase)) ** 2  # the analytic speed², up to a constant
    expected = np.mean(speed2[~take.speaking]) / np.mean(speed2[take.speaking])
    ratio = ss.measure([take])['energy']['pause_to_speech_ke']
    # eq. 23's ±2-frame derivative carries some speech velocity into each pause's edges
    assert expected < ratio < 1.2 * expected


def test_hand_rest_distance_known_poses():
    joints = skeleton()
    n_ch = sum(len(j.channels) for j in joints)
    frames = np.zeros((3, n_ch))
    bvh = Bvh(joints, 1 / FPS, frames)
    col = {n: bvh.rotation_index(n)[0] for n in ('LeftArm', 'RightArm')}  # Z rotation
    frames[1, col['LeftArm']], frames[1, col['RightArm']] = -90.0, 90.0  # arms hang down
    frames[2, col['LeftArm']] = 90.0  # left arm straight up
    d = ss.hand_rest_distance(Bvh(joints, 1 / FPS, frames))
    np.testing.assert_allclose(d[0], np.sqrt(2), atol=1e-9)  # T-pose
    np.testing.assert_allclose(d[1], 0.0, atol=1e-9)
    np.testing.assert_allclose(d[2], [2.0, np.sqrt(2)], atol=1e-9)


def test_command_writes_yaml_with_its_command(rng, sentence, tmp_path, capsys):
    times, dur = sentence
    wavfile.write(tmp_path / 'a.wav', SR, np.round(syllables(times, dur, rng) * 32767)
                  .astype(np.int16))
    joints = skeleton()
    cols = Bvh(joints, 1 / FPS, np.zeros((1, 6 + 3 * (len(joints) - 1))))
    frames = np.zeros((int(dur * FPS), cols.n_channels))
    ang = strokes(times, dur)
    for k, name in enumerate(('LeftArm', 'LeftForeArm', 'RightArm', 'RightForeArm')):
        frames[:, cols.rotation_index(name)] = ang[:, k]
    write_bvh(Bvh(joints, 1 / FPS, frames), tmp_path / 'a.bvh', precision=4)
    out = tmp_path / 'stats.yaml'
    assert cli.main(['measure-speaker', '--audio', str(tmp_path / 'a.wav'), '--bvh',
                     str(tmp_path / 'a.bvh'), '-o', str(out), '--quiet']) == 0
    assert 'strokes/s' in capsys.readouterr().out
    text = out.read_text()
    assert '# Made with: gesture-synth measure-speaker --audio ' in text
    stats = ss.load_stats(out)
    assert stats['rest']['n_long_pauses'] >= 1
    assert stats['strokes']['hands']['left'] == 1.0
    code = cli.main(['measure-speaker', '--audio', str(tmp_path / 'a.wav'), '--bvh',
                     str(tmp_path / 'a.bvh'), str(tmp_path / 'a.bvh'), '-o', str(out)])
    assert code == 2
    assert 'one --bvh file per --audio file' in capsys.readouterr().err


def test_bad_inputs(tmp_path, rng):
    with pytest.raises(ParameterError, match='at least one take'):
        ss.measure([])
    with pytest.raises(ParameterError, match='speech'):
        ss.measure([ss.Take(np.zeros((300, 4, 3)), FPS, rng.normal(0, 1e-4, 10 * SR), SR)])
    (tmp_path / 'x.yaml').write_text('format: 99\n')
    with pytest.raises(ParameterError, match='measure-speaker'):
        ss.load_stats(tmp_path / 'x.yaml')


def test_shipped_zeggs_statistics_are_what_the_code_measures(zeggs):
    shipped = ss.load_stats()
    again = ss.measure([ss.Take.from_files(zeggs['wav'], zeggs['bvh'])])
    assert again == shipped
    assert 60 < shipped['speed']['mean_deg_s'] < 100  # the 80 deg/s
    assert shipped['energy']['pause_to_speech_ke'] < 0.35
