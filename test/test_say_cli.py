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
    (['say', 'Hello.', '--context', '-5', '--csv', 'x.csv'], 'is outside [0, 600] s'),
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


# -- issue 24: the reproducers through the command line ------------------------------------
def test_a_text_like_an_option_is_spoken_literally(tmp_path):
    # exited 0 with 0.73 s: espeak-ng read /etc/hostname aloud (the literal text: 2.18 s)
    out = tmp_path / 'o.wav'
    assert main(['say', '--tts', 'command:espeak-ng -w {wav} {text}', '--audio-out', str(out),
                 '--', '-f/etc/hostname']) == 0
    literal = tmp_path / 'literal.wav'
    subprocess.run(['espeak-ng', '-w', str(literal), '--', '-f/etc/hostname'], check=True)
    assert soundfile.info(out).frames == soundfile.info(literal).frames


def _wav_header(path, rate: int, n_frames: int):
    """Write a mono S16 WAV whose header says ``rate`` (any uint32) over n_frames of noise."""
    import struct
    data = np.random.default_rng(0).integers(-3000, 3000, n_frames).astype('<i2').tobytes()
    fmt = struct.pack('<HHIIHH', 1, 1, rate, (2 * rate) % 2 ** 32, 2, 16)
    path.write_bytes(b'RIFF' + struct.pack('<I', 36 + len(data)) + b'WAVEfmt '
                     + struct.pack('<I', 16) + fmt + b'data' + struct.pack('<I', len(data))
                     + data)
    return path


@pytest.mark.parametrize('argv, message', [
    (['--voice', '../../../../tmp/x/evil'], 'is not a voice name'),
    (['--tts', 'command:espeak-ng -w {wav} {text.__class__}'], r'field {text.__class__}'),
    (['--tts', 'command:sh -c "espeak-ng {text}"'], 'must be a word of its own'),
    (['--tts', 'command:espeak-ng -v {voice} -w {wav}', '--voice', '/etc/passwd'],
     'is not a voice name'),
    (['--tts-timeout', '0'], 'timeout_s=0.0 must be in'),
])
def test_unsafe_say_options_are_one_line(argv, message, capsys, tmp_path):
    out = tmp_path / 'o.wav'
    assert main(['say', 'Hello.', '--audio-out', str(out)] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not out.exists()


@pytest.mark.parametrize('rate, message', [
    (3, 'sample rate is 3 Hz'), (7, 'sample rate is 7 Hz'),
    (4294967295, 'cannot be decoded'),               # (libsndfile refuses the header itself)
])
def test_impossible_wav_rates_are_one_line(rate, message, capsys, tmp_path):
    wav = _wav_header(tmp_path / 'claims.wav', rate, 20_000)       # 40 kB: "hours" at 3 Hz
    assert main(['say', '--wav', str(wav), '--audio-out', str(tmp_path / 'o.wav')]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err


def test_a_hung_engine_fails_in_one_line_and_leaves_nothing(capsys, tmp_path):
    from processes import all_dead, hung_engine, logged_pids
    script, log = hung_engine(tmp_path)
    assert main(['say', 'Hello.', '--tts', f'command:{script} {{wav}}', '--tts-timeout', '1',
                 '--audio-out', str(tmp_path / 'o.wav')]) == 2
    err = capsys.readouterr().err.strip()
    assert 'no answer within 1 s' in err and len(err.splitlines()) == 1, err
    pids = logged_pids(log)
    assert len(pids) == 2 and all_dead(pids)


def test_context_defaults_to_the_speakers_recent_speech_and_paper_plans_alone():
    from gesture_synth.cli import build_parser
    from gesture_synth.say import context_s
    from gesture_synth.synthesis.utterance_defaults import CONTEXT_S
    parse = build_parser().parse_args
    assert context_s(parse(['say', 'Hello.'])) == CONTEXT_S
    assert context_s(parse(['say', 'Hello.', '--paper'])) == 0.0
    assert context_s(parse(['say', 'Hello.', '--paper', '--context', '12'])) == 12.0
