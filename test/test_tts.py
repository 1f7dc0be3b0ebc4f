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

"""The TTS front end: espeak-ng, any command-line engine, WAVs of other engines."""

import shutil
import subprocess
import sys
import threading

import numpy as np
import pytest
import soundfile

from gesture_synth.errors import AudioError, Cancelled, GestureSynthError, ParameterError
from gesture_synth.audio.process_group import run_group
from gesture_synth.audio.tts import CommandTTS, EspeakNG, load_wav, make_engine, Speech
from processes import all_dead, alive, hung_engine, logged_pids

needs_espeak = pytest.mark.skipif(shutil.which('espeak-ng') is None,
                                  reason='espeak-ng is not installed')


@needs_espeak
def test_espeak_speaks_text():
    speech = EspeakNG('en-us').synthesize('Hello, I am your robot.')
    assert speech.sample_rate == 22050
    assert 0.8 < speech.duration_s < 4.0
    assert speech.samples.dtype == np.float32 and np.abs(speech.samples).max() > 0.1
    assert speech.text == 'Hello, I am your robot.'


@needs_espeak
def test_errors_are_one_clear_line(monkeypatch):
    with pytest.raises(ParameterError, match='empty'):
        EspeakNG().synthesize('   ')
    with pytest.raises(ParameterError, match="no voice 'xx-nope'"):
        EspeakNG('xx-nope').synthesize('Hello.')
    import gesture_synth.audio.tts as tts
    monkeypatch.setattr(tts.shutil, 'which', lambda name: None)
    with pytest.raises(AudioError, match='espeak-ng is not installed'):
        EspeakNG().synthesize('Hello.')


def test_command_engine_plugs_in_without_code(tmp_path):
    script = tmp_path / 'fake_tts.py'
    script.write_text('import sys, numpy as np, soundfile\n'
                      'text = sys.stdin.read()\n'
                      'y = 0.2 * np.sin(np.arange(800 * len(text)) / 5.0)\n'
                      'soundfile.write(sys.argv[1], y, 16000)\n')
    engine = make_engine(f'command:{sys.executable} {script} {{wav}}')
    speech = engine.synthesize('Four words of text.')
    assert isinstance(engine, CommandTTS)
    assert speech.sample_rate == 16000
    assert speech.duration_s == pytest.approx(800 * len('Four words of text.') / 16000)
    with pytest.raises(AudioError, match='not installed'):
        CommandTTS('no-such-tts-binary -w {wav} {text}').synthesize('Hello.')
    with pytest.raises(ParameterError, match='field'):
        CommandTTS(f'{sys.executable} {{nope}}').synthesize('Hello.')
    with pytest.raises(ParameterError, match='not an engine'):
        make_engine('festival')


def test_any_wav_is_accepted(tmp_path):
    path = tmp_path / 'other_tts.wav'
    y = 0.3 * np.sin(np.arange(24000) / 7.0)
    soundfile.write(path, np.stack([y, y], axis=1), 24000, subtype='PCM_16')
    speech = load_wav(path)
    assert speech.sample_rate == 24000 and speech.duration_s == pytest.approx(1.0)
    assert len(speech.pcm16()) == 2 * 24000
    with pytest.raises(AudioError, match='no such audio file'):
        load_wav(tmp_path / 'missing.wav')
    with pytest.raises(AudioError, match='non-empty'):
        Speech(np.zeros(0), 16000)


# -- issue 24: text is data, a voice is a name, nothing of an engine outlives its call ------
def _espeak_literal(tmp_path, text: str) -> int:
    """Return the samples espeak-ng (default settings) gives for text after '--'."""
    wav = tmp_path / 'literal.wav'
    subprocess.run(['espeak-ng', '-w', str(wav), '--', text], check=True, capture_output=True)
    return soundfile.info(wav).frames


@needs_espeak
def test_a_text_that_looks_like_an_option_is_spoken_literally(tmp_path):
    # issue 24: with {text} before any '--', espeak-ng read "-f/etc/hostname" as "speak the
    # file /etc/hostname" (0.73 s of audio instead of the text's 2.18 s)
    text = '-f/etc/hostname'
    literal = _espeak_literal(tmp_path, text)
    for template in ('espeak-ng -w {wav} {text}', 'espeak-ng --stdout {text}',
                     'espeak-ng -w {wav} -- {text}', 'espeak-ng -w {wav}'):
        speech = make_engine(f'command:{template}').synthesize(text)
        assert len(speech.samples) == literal, template
    assert EspeakNG().synthesize(text).duration_s > 0.5 * literal / 22050


def _recorder(tmp_path):
    """Return a command engine template prefix that logs its argv and stdin, writes a WAV."""
    script = tmp_path / 'record_tts.py'
    log = tmp_path / 'argv.json'
    script.write_text('import json, sys, numpy as np, soundfile\n'
                      f'json.dump([sys.argv[2:], sys.stdin.read()], open({str(log)!r}, "w"))\n'
                      'soundfile.write(sys.argv[1], 0.2 * np.sin(np.arange(8000) / 5.0), '
                      '16000)\n')
    return f'{sys.executable} {script} {{wav}}', log


@pytest.mark.parametrize('tail, argv, stdin', [
    ('{text}', [' -f/etc/hostname'], ''),                  # a leading '-' is spaced
    ('-- {text}', ['--', '-f/etc/hostname'], ''),          # after '--': as it is
    ('--text={text}', ['--text=-f/etc/hostname'], ''),     # an option's value
    ('', [], '-f/etc/hostname'),                           # on stdin
    ('-v {voice} {text}', ['-v', 'en-us', ' -f/etc/hostname'], ''),
])
def test_the_text_reaches_the_engine_as_data(tmp_path, tail, argv, stdin):
    import json
    head, log = _recorder(tmp_path)
    make_engine(f'command:{head} {tail}', voice='en-us').synthesize('-f/etc/hostname')
    assert json.loads(log.read_text()) == [argv, stdin]


@pytest.mark.parametrize('template, match', [
    ('espeak-ng -w {wav} {text.__class__}', r'field \{text.__class__\} is not allowed'),
    ('espeak-ng -w {wav} {text[0]}', r'field \{text\[0\]\} is not allowed'),
    ('espeak-ng -w {wav} {text!r}', r'field \{text!r\} is not allowed'),
    ('espeak-ng -w {wav} {0}', r'field \{0\} is not allowed'),
    ('espeak-ng -w {wav} {}', r'field \{\} is not allowed'),
    ('espeak-ng -w {wav} {nope}', r'field \{nope\} is not allowed'),
    ('espeak-ng -w {wav} {text', 'does not parse'),
    ('sh -c "espeak-ng {text}"', 'must be a word of its own'),
    ('espeak-ng -w {wav} x{text}', 'must be a word of its own'),
    ('{text} -w {wav}', 'must be fixed'),
    ('espeak-ng "unclosed', 'does not parse'),
    ('', 'is empty'),
])
def test_a_template_is_checked_once_at_start(template, match):
    with pytest.raises(ParameterError, match=match) as err:
        make_engine(f'command:{template}')
    assert len(str(err.value).splitlines()) == 1


@pytest.mark.parametrize('voice', ['../../../../tmp/x/evil', '/usr/share/espeak-ng-data/x',
                                   'en/../../x', '..', '-f/etc/hostname', 'en us', 'a' * 65,
                                   'en-us\n-x'])
def test_a_voice_is_a_name(tmp_path, voice):
    # issue 24: --voice ../../../../tmp/x/evil made espeak-ng load a crafted voice file
    head, log = _recorder(tmp_path)
    for engine in (EspeakNG(), make_engine(f'command:{head} -v {{voice}}', voice='en-us')):
        with pytest.raises(ParameterError, match='not a voice name') as err:
            engine.synthesize('Hello.', voice=voice)
        assert len(str(err.value).splitlines()) == 1
    with pytest.raises(ParameterError, match='not a voice name'):
        make_engine('espeak-ng', voice=voice)
    with pytest.raises(ParameterError, match='not a voice name'):      # no voice for {voice}
        make_engine(f'command:{head} -v {{voice}}', voice='').synthesize('Hello.')
    assert not log.exists()                                 # nothing ran


def test_a_hung_engine_is_stopped_with_its_children(tmp_path):
    # issue 24: the timeout killed the script, and its `sleep` lived on, reparented to PID 1
    script, log = hung_engine(tmp_path)
    engine = make_engine(f'command:{script} {{wav}}', timeout_s=1.0)
    with pytest.raises(AudioError, match='no answer within 1 s') as err:
        engine.synthesize('Hello.')
    assert len(str(err.value).splitlines()) == 1
    pids = logged_pids(log)
    assert len(pids) == 2 and all_dead(pids)


def test_a_cancel_stops_the_engine_and_its_children(tmp_path):
    script, log = hung_engine(tmp_path)
    cancel = threading.Event()
    engine = make_engine(f'command:{script} {{wav}}', timeout_s=600.0)
    watcher = threading.Thread(target=lambda: (_wait_for(log), cancel.set()))
    watcher.start()
    with pytest.raises(Cancelled):
        engine.synthesize('Hello.', cancel=cancel)
    watcher.join()
    pids = logged_pids(log)
    assert len(pids) == 2 and all_dead(pids)


def _wait_for(path, bound_s: float = 30.0) -> None:
    import time
    deadline = time.monotonic() + bound_s
    while not (path.exists() and path.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.01)


def test_a_child_left_behind_by_an_engine_that_ends_is_stopped(tmp_path):
    pid_file = tmp_path / 'child.txt'
    res = run_group(['sh', '-c', f'sleep 300 >/dev/null 2>&1 & echo $! > {pid_file}; echo ok'],
                    timeout_s=30.0)
    assert res.returncode == 0 and res.stdout == b'ok\n'
    assert all_dead([int(pid_file.read_text())])
    assert not alive(10 ** 8)


@pytest.mark.parametrize('timeout_s', [0.0, -1.0, 601.0, float('nan')])
def test_the_timeout_is_checked(timeout_s):
    with pytest.raises(ParameterError, match='timeout_s'):
        make_engine('espeak-ng', timeout_s=timeout_s)


@pytest.mark.parametrize('text, match', [('Hello\x00-f/etc/hostname', 'NUL'),
                                         ('Hello \ud800', 'surrogate')])
def test_texts_that_cannot_be_passed_are_refused(text, match):
    with pytest.raises(ParameterError, match=match):
        CommandTTS('espeak-ng -w {wav} {text}').synthesize(text)


# -- a say goal's PCM: the header checked before anything is allocated ---------------------
@pytest.mark.parametrize('rate, channels, fmt, n_bytes, match', [
    (3, 1, 'S16LE', 40_000, r'sample_rate=3 Hz is outside the 4000-384000 Hz'),
    (7, 1, 'S16LE', 40_000, r'sample_rate=7 Hz'),
    (4294967295, 1, 'S16LE', 40_000, r'sample_rate=4294967295 Hz'),
    (0, 1, 'S16LE', 40_000, r'sample_rate=0 Hz'),
    (384001, 1, 'S16LE', 40_000, r'sample_rate=384001 Hz'),
    (16000, 0, 'S16LE', 40_000, r'channels=0 must be an integer in 1\.\.8'),
    (16000, 9, 'S16LE', 40_000, r'channels=9'),
    (16000, 1, 'MP3', 40_000, r"unknown PCM sample format 'MP3'"),
    (16000, 2, 'S16LE', 40_002, r'40002 bytes of S16LE is not a whole number of 2-channel'),
    (4000, 1, 'S16LE', 40_000, r'The utterance lasts 5\.0 s; at most 1 s'),
    (384000, 8, 'F64LE', 8 * 8 * 384000 * 2, r'lasts 2\.0 s; at most 1 s'),
])
def test_pcm_goals_are_refused_from_their_header(rate, channels, fmt, n_bytes, match):
    import tracemalloc
    from gesture_synth.audio.tts import speech_from_pcm
    data = bytes(n_bytes)
    tracemalloc.start()
    try:
        with pytest.raises(GestureSynthError, match=match) as err:
            speech_from_pcm(data, rate, channels, fmt, rate=22050, max_duration_s=1.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(str(err.value).splitlines()) == 1
    assert peak < 100_000                         # nothing of the claim was allocated [bytes]


def test_pcm_goals_are_decoded_and_resampled_block_by_block(rng):
    from gesture_synth.audio.io import pcm_to_float, resample
    from gesture_synth.audio.tts import speech_from_pcm
    pcm = (rng.uniform(-0.5, 0.5, (3 * 48000, 2)) * 32767).astype('<i2').tobytes()
    speech = speech_from_pcm(pcm, 48000, 2, 'S16LE', rate=22050, max_duration_s=60.0)
    want = resample(pcm_to_float(pcm, 'S16LE', 2), 48000, 22050)
    assert speech.sample_rate == 22050 and len(speech.samples) == len(want)
    np.testing.assert_allclose(speech.samples, np.clip(want, -1, 1), atol=1e-5)
    odd = speech_from_pcm(pcm, 44101, 2, 'S16LE', rate=22050, max_duration_s=60.0)
    assert len(odd.samples) == pytest.approx(3 * 48000 * 22050 / 44101, rel=2e-4)
    with pytest.raises(AudioError, match='NaN'):
        speech_from_pcm(np.full(1000, np.nan, '<f4').tobytes(), 16000, 1, 'F32LE', rate=22050,
                        max_duration_s=60.0)
    with pytest.raises(Cancelled):
        speech_from_pcm(pcm, 48000, 2, 'S16LE', rate=22050, max_duration_s=60.0,
                        cancel=_set(threading.Event()))


def _set(event):
    event.set()
    return event


def test_both_engines_are_tts_engines_and_take_a_rate_as_they_can():
    """The seam the say surface speaks through: voice, synthesize, set_rate (no hasattr)."""
    from gesture_synth.audio.tts import (CommandTTS, EspeakNG, ESPEAK_RATE_WPM, make_engine,
                                         TTSEngine)
    espeak, command = make_engine('espeak-ng'), make_engine('command:espeak-ng -w {wav} {text}')
    assert isinstance(espeak, EspeakNG) and isinstance(command, CommandTTS)
    assert isinstance(espeak, TTSEngine) and isinstance(command, TTSEngine)
    assert espeak.set_rate(200) is True and espeak.rate_wpm == 200
    assert command.set_rate(200) is False
    with pytest.raises(ParameterError, match='must be in 80..450'):
        espeak.set_rate(ESPEAK_RATE_WPM[1] + 1)
    assert espeak.rate_wpm == 200                    # a refused rate leaves the old one
