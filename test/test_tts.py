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
import sys

import numpy as np
import pytest
import soundfile

from gesture_synth.errors import AudioError, ParameterError
from gesture_synth.audio.tts import CommandTTS, EspeakNG, load_wav, make_engine, Speech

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
