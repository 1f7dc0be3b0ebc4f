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

"""A say request (goal or say_text) is checked at once, without touching a sample (no ROS)."""

import shutil

import numpy as np
import pytest

from gesture_synth.audio.say_request import check_request, SayRequest, speak
from gesture_synth.audio.tts import EspeakNG
from gesture_synth.errors import GestureSynthError


@pytest.mark.parametrize('fields, match', [
    (dict(), 'neither text nor audio'),
    (dict(text='   '), 'neither text nor audio'),
    (dict(text='Hello.', voice='../x'), 'not a voice name'),
    (dict(text='y' * 5001), 'at most 5000'),
    (dict(audio=bytes(40_000), sample_rate=3), 'sample_rate=3 Hz'),
    (dict(audio=bytes(40_000), sample_rate=4294967295), 'sample_rate=4294967295 Hz'),
    (dict(audio=bytes(40_000), sample_rate=16000, channels=200), 'channels=200'),
    (dict(audio=bytes(40_000), sample_rate=16000, sample_format='S16LE; rm -rf /'),
     'unknown PCM sample format'),
    (dict(audio=bytes(3), sample_rate=16000), 'not a whole number'),
    (dict(audio=bytes(2 * 16000 * 2), sample_rate=16000), 'lasts 2.0 s; at most 1 s'),
])
def test_bad_requests_are_one_line(fields, match):
    with pytest.raises(GestureSynthError, match=match) as err:
        check_request(**fields, max_duration_s=1.0)
    assert len(str(err.value).splitlines()) == 1


def test_a_text_wins_over_audio_and_defaults_are_filled():
    assert check_request('Hi.', audio=b'\0\0', max_duration_s=1.0) == SayRequest(text='Hi.')
    pcm = check_request(audio=b'\0\0' * 100, sample_rate=16000, max_duration_s=1.0)
    assert (pcm.sample_rate, pcm.channels, pcm.sample_format) == (16000, 1, 'S16LE')


def test_speak_holds_tts_speech_to_the_longest_utterance():
    y = (0.3 * np.sin(np.arange(8000) / 3.0) * 32767).astype('<i2').tobytes()
    speech = speak(check_request(audio=y, sample_rate=8000, max_duration_s=5.0), None,
                   rate=22050, max_duration_s=5.0)
    assert speech.sample_rate == 22050 and speech.duration_s == pytest.approx(1.0, abs=1e-3)
    if shutil.which('espeak-ng') is None:
        pytest.skip('espeak-ng is not installed')
    request = check_request('Hello, I am your robot, and I say a long sentence.',
                            max_duration_s=60.0)
    with pytest.raises(GestureSynthError, match=r'lasts \d+\.\d s; at most 1 s'):
        speak(request, EspeakNG(), rate=22050, max_duration_s=1.0)
