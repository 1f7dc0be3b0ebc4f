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

"""A request to say something (a say goal, a say_text message): checked at once, spoken later.

:func:`check_request` takes a goal's fields as they came off the network and refuses, in one
line, anything that is not a text and a voice name, or PCM whose header is possible (rate,
channels, format, whole frames, at most ``max_duration_s`` by its rate). It is cheap (no
sample is touched), so the node answers a bad goal at once, before it waits for the TTS of
another. :func:`speak` then does the slow part: the engine for a text, block decoding and
resampling for PCM, each stoppable through a cancel event.
"""

from dataclasses import dataclass
import threading
from typing import Optional

from gesture_synth.audio.io import check_pcm_format, pcm_frames
from gesture_synth.audio.tts import (check_duration, check_text, check_voice, Speech,
                                     speech_from_pcm)
from gesture_synth.errors import ParameterError


@dataclass(frozen=True)
class SayRequest:
    """A checked request: a text (with a voice name or '') or a PCM utterance."""

    text: str = ''
    voice: str = ''
    audio: bytes = b''
    sample_rate: int = 0
    channels: int = 1
    sample_format: str = 'S16LE'


def check_request(text: str = '', voice: str = '', audio=b'', sample_rate: int = 0,
                  channels: int = 0, sample_format: str = '', *,
                  max_duration_s: float) -> SayRequest:
    """Return the checked request of a goal's fields; GestureSynthError in one line otherwise.

    A text wins over audio (as the Say action says); ``channels`` 0 means 1 and
    ``sample_format`` '' means S16LE, the defaults of an unset goal field.
    """
    if isinstance(text, str) and text.strip():
        return SayRequest(text=check_text(text), voice=check_voice(voice) if voice else '')
    if not len(audio):
        raise ParameterError('The goal has neither text nor audio; give one.')
    rate, channels, name = check_pcm_format(sample_rate, int(channels) or 1,
                                            sample_format or 'S16LE')
    check_duration(pcm_frames(len(audio), name, channels) / rate, max_duration_s)
    return SayRequest(audio=audio, sample_rate=rate, channels=channels, sample_format=name)


def speak(request: SayRequest, engine, *, rate: int, max_duration_s: float,
          cancel: Optional[threading.Event] = None) -> Speech:
    """Return the speech of a checked request: PCM at ``rate`` Hz, or the engine's speech.

    The engine's speech is held to ``max_duration_s`` as PCM is (a long text is refused
    after its synthesis, before it is planned).
    """
    if request.text:
        speech = engine.synthesize(request.text, voice=request.voice or None, cancel=cancel)
        check_duration(speech.duration_s, max_duration_s)
        return speech
    return speech_from_pcm(request.audio, request.sample_rate, request.channels,
                           request.sample_format, rate=rate, max_duration_s=max_duration_s,
                           cancel=cancel)
