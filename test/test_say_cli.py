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

"""``gesture-synth say``: text or another TTS's WAV in; video with sound, BVH, CSV out."""

import csv
import json
import shutil
import subprocess

import numpy as np
import pytest
import soundfile

from conftest import espeak, unavailable
from gesture_synth.cli import main

pytestmark = pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                reason='espeak-ng is not installed')


def _csv(path):
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_say_text_to_video_with_sound(tmp_path, capsys):
    from gesture_synth.outputs.video import ffmpeg_exe
    out = tmp_path / 'hello.mp4'
    assert main(['say', 'Hello, I am your robot.', '--voice', 'en-us', '-o', str(out),
                 '--audio-out', str(tmp_path / 'hello.wav'), '--quiet']) == 0
    assert '1 utterance(s)' in capsys.readouterr().out
    y, sr = soundfile.read(tmp_path / 'hello.wav')
    probe = shutil.which('ffprobe') or unavailable('ffprobe is not installed')
    streams = json.loads(subprocess.run(
        [probe, '-v', 'error', '-show_streams', '-of', 'json', str(out)],
        capture_output=True, text=True, check=True).stdout)['streams']
    kinds = {s['codec_type']: float(s['duration']) for s in streams}
    assert set(kinds) == {'video', 'audio'}
    assert kinds['video'] == pytest.approx(len(y) / sr, abs=0.05)
    assert kinds['audio'] == pytest.approx(len(y) / sr, abs=0.05)
    assert ffmpeg_exe()


def test_say_csv_bvh_motion_starts_with_the_speech(tmp_path):
    args = ['say', 'Hello, I am your robot.', 'Nice to meet you.', '--csv',
            str(tmp_path / 'm.csv'), '--bvh', str(tmp_path / 'm.bvh'), '--audio-out',
            str(tmp_path / 's.wav'), '--gap', '0.5']
    assert main(args) == 0
    header, rows = _csv(tmp_path / 'm.csv')
    assert header[:2] == ['time_s', 'label'] and 'left_elbow' in header
    y, sr = soundfile.read(tmp_path / 's.wav')
    loud = np.flatnonzero(np.abs(y) > 0.01) / sr
    from gesture_synth.robot.rest_pose import load_rest_pose, rest_vector
    rest = rest_vector(header[2:], load_rest_pose())    # the nodes' rest pose
    assert np.abs(rest).max() > 0
    away = np.abs(rows[:, 2:] - rest).max(axis=1)
    moving = rows[away > 1e-6, 0]
    # motion leaves rest at the first frame after time 0, where the speech starts
    assert moving[0] <= 1 / 30 + 1e-6 and loud[0] < 0.1
    np.testing.assert_allclose(rows[0, 2:], rest, atol=1e-12)
    # rest between the two utterances (the 0.5 s gap): somewhere all joints at rest
    silent = (rows[:, 0] > 0.5) & (rows[:, 0] < rows[-1, 0] - 0.5)
    assert np.any(away[silent] < 1e-9)
    assert rows[-1, 0] == pytest.approx(len(y) / sr, abs=0.04)
    from gesture_synth.motion.bvh import read_bvh
    bvh = read_bvh(tmp_path / 'm.bvh')
    assert bvh.n_frames * bvh.frame_time == pytest.approx(len(y) / sr, abs=0.1)


def test_say_takes_another_tts_wav(tmp_path, capsys):
    wav = espeak(tmp_path / 'other.wav', 'Spoken by another engine.', voice='en-gb')
    assert main(['say', '--wav', str(wav), '--csv', str(tmp_path / 'm.csv')]) == 0
    _, rows = _csv(tmp_path / 'm.csv')
    info = soundfile.info(wav)
    assert rows[-1, 0] == pytest.approx(info.frames / info.samplerate, abs=0.04)


@pytest.mark.parametrize('argv, message', [
    (['say', '   ', '--csv', 'x.csv'], 'text to say is empty'),
    (['say', 'Hello.', '--voice', 'xx-nope', '--csv', 'x.csv'], "no voice 'xx-nope'"),
    (['say', '--csv', 'x.csv'], 'Nothing to say'),
    (['say', 'Hello.'], 'Say where to write it'),
    (['say', 'Hello.', '--tts', 'festival', '--csv', 'x.csv'], 'not an engine'),
])
def test_bad_input_is_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err


def test_missing_espeak_is_one_line(capsys, tmp_path, monkeypatch):
    import gesture_synth.audio.tts as tts
    monkeypatch.setattr(tts.shutil, 'which', lambda name: None)
    assert main(['say', 'Hello.', '--csv', str(tmp_path / 'x.csv')]) == 2
    err = capsys.readouterr().err.strip()
    assert 'espeak-ng is not installed' in err and len(err.splitlines()) == 1
