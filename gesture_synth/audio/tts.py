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

"""Text-to-speech front end: text in, a whole utterance of speech out (no ROS).

A TTS engine is anything with ``synthesize(text) -> Speech``. Three come with the package:

- :class:`EspeakNG`, the default, which works on a fresh machine (espeak-ng is a system
  dependency of the package);
- :class:`CommandTTS`, any engine with a command line that writes a WAV (Piper, Festival's
  ``text2wave``, ``pico2wave``, a vendor tool, a script calling a cloud TTS): the command is a
  template with ``{text}``, ``{wav}`` and ``{voice}`` fields, so a new engine plugs in by
  configuration, not code;
- :func:`load_wav`, for an utterance that another TTS already wrote.

:func:`make_engine` picks one from a spec string (``'espeak-ng'`` or ``'command:<template>'``),
which is what the command line and the ``speech_gestures`` node accept.
"""

from dataclasses import dataclass
import io
import logging
import os
import shlex
import shutil
import subprocess
import tempfile

import numpy as np

from gesture_synth.audio.io import float_to_pcm16
from gesture_synth.errors import AudioError, ParameterError

log = logging.getLogger(__name__)

#: Default espeak-ng voice.
DEFAULT_VOICE = 'en-us'
#: Longest text accepted in one utterance [characters] (a few minutes of speech).
MAX_TEXT_CHARS = 5000


@dataclass
class Speech:
    """One utterance of speech.

    Attributes
    ----------
    samples : np.ndarray [shape=(n,), float32]
        Mono samples in [-1, 1].
    sample_rate : int
        Their rate [Hz].
    text : str
        What was said ('' when unknown, e.g. a WAV from elsewhere).
    """

    samples: np.ndarray
    sample_rate: int
    text: str = ''

    def __post_init__(self):
        y = np.asarray(self.samples)
        if np.issubdtype(y.dtype, np.integer):
            y = y / float(np.iinfo(y.dtype).max)
        y = np.asarray(y, dtype=np.float32)
        if y.ndim == 2:
            y = y.mean(axis=1, dtype=np.float32)
        if y.ndim != 1 or not len(y):
            raise AudioError(f'speech must be a non-empty mono or (n, channels) array; got '
                             f'shape {np.shape(self.samples)}.')
        if not np.all(np.isfinite(y)):
            raise AudioError('speech contains NaN or infinite samples.')
        if int(self.sample_rate) <= 0:
            raise AudioError(f'sample_rate={self.sample_rate!r} must be a positive rate [Hz].')
        self.samples, self.sample_rate = np.clip(y, -1.0, 1.0), int(self.sample_rate)

    @property
    def duration_s(self) -> float:
        """Length of the utterance [s]."""
        return len(self.samples) / float(self.sample_rate)

    def pcm16(self) -> bytes:
        """Return the samples as S16LE bytes (what audio_common_msgs carries)."""
        return float_to_pcm16(self.samples).tobytes()


def check_text(text) -> str:
    """Return ``text`` stripped; ParameterError if it is empty or too long."""
    if not isinstance(text, str) or not text.strip():
        raise ParameterError('The text to say is empty; give some words, e.g. "Hello, I am '
                             'your robot."')
    text = text.strip()
    if len(text) > MAX_TEXT_CHARS:
        raise ParameterError(f'The text has {len(text)} characters; at most {MAX_TEXT_CHARS} '
                             'in one utterance (split it into several).')
    return text


def read_wav_bytes(raw: bytes, what: str) -> tuple:
    """Decode a WAV (any rate, PCM or float) from memory: return (samples, rate)."""
    import soundfile
    try:
        y, sr = soundfile.read(io.BytesIO(raw), dtype='float32', always_2d=False)
    except (RuntimeError, soundfile.LibsndfileError) as exc:
        raise AudioError(f'{what} did not give a readable WAV ({exc}).') from exc
    return y, int(sr)


def load_wav(path, text: str = '') -> Speech:
    """Read an utterance that another TTS wrote (WAV/FLAC, any rate, mono or stereo)."""
    import soundfile
    from gesture_synth.audio.io import load_speech
    try:
        native = int(soundfile.info(os.fspath(path)).samplerate)
    except (RuntimeError, TypeError, ValueError, soundfile.LibsndfileError):
        native = 16000                    # unreadable: load_speech says why
    y, sr = load_speech(path, sr=native)
    return Speech(y, sr, text)


class EspeakNG:
    """espeak-ng, the built-in voice.

    Parameters
    ----------
    voice : str
        An espeak-ng voice (``espeak-ng --voices``): ``en-us``, ``en-gb``, ``de``, ``fr``, ...
    rate_wpm : int
        Speaking rate [words per minute], 80..450.
    pitch : int
        Pitch offset, 0..99 (50 = the voice's own).
    exe : str, optional
        The espeak-ng binary (default: the one on PATH).
    """

    def __init__(self, voice: str = DEFAULT_VOICE, *, rate_wpm: int = 160, pitch: int = 50,
                 exe: str = None):
        self.voice, self.rate_wpm, self.pitch, self.exe = voice, rate_wpm, pitch, exe

    def _exe(self) -> str:
        exe = self.exe or shutil.which('espeak-ng')
        if not exe:
            raise AudioError('espeak-ng is not installed (it is the built-in voice): install '
                             'it (Debian/Ubuntu: `sudo apt-get install espeak-ng`), or give a '
                             'WAV of another TTS (--wav) or another engine (--tts).')
        return exe

    def synthesize(self, text: str, *, voice: str = None) -> Speech:
        """Speak ``text`` (with ``voice``, default the engine's) and return the utterance."""
        text = check_text(text)
        voice = voice or self.voice
        if not isinstance(voice, str) or not voice.strip() or voice.startswith('-'):
            raise ParameterError(f'voice={voice!r} is not an espeak-ng voice; e.g. en-us '
                                 '(`espeak-ng --voices` lists them).')
        if not (80 <= int(self.rate_wpm) <= 450 and 0 <= int(self.pitch) <= 99):
            raise ParameterError(f'rate_wpm={self.rate_wpm} must be in 80..450 and '
                                 f'pitch={self.pitch} in 0..99.')
        cmd = [self._exe(), '-v', voice, '-s', str(int(self.rate_wpm)), '-p',
               str(int(self.pitch)), '--stdout', '--', text]
        try:
            res = subprocess.run(cmd, capture_output=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise AudioError(f'espeak-ng could not run: {exc}.') from exc
        err = res.stderr.decode(errors='replace').strip()
        if res.returncode != 0 or len(res.stdout) <= 44:
            if 'voice' in err.lower():
                raise ParameterError(f'espeak-ng has no voice {voice!r}; e.g. en-us, en-gb, '
                                     'de (`espeak-ng --voices` lists them).')
            raise AudioError(f'espeak-ng failed (exit {res.returncode}): {err or "no audio"}.')
        y, sr = read_wav_bytes(res.stdout, 'espeak-ng')
        return Speech(y, sr, text)


class CommandTTS:
    """Any TTS with a command line that writes a WAV file (or a WAV stream to stdout).

    Parameters
    ----------
    template : str
        The command, split like a shell line, with fields ``{text}`` (the text), ``{wav}``
        (the WAV file to write; without it the WAV is read from stdout) and ``{voice}``.
        When ``{text}`` is absent the text goes to the command's standard input. Examples:
        ``pico2wave -l en-US -w {wav} {text}``; ``piper --model en_US-lessac-medium.onnx
        --output_file {wav}`` (text on stdin); ``text2wave -o {wav}`` (Festival).
    voice : str
        Substituted for ``{voice}``.
    timeout_s : float
        Longest time the command may take [s].
    """

    def __init__(self, template: str, *, voice: str = '', timeout_s: float = 120.0):
        try:
            words = shlex.split(template)
        except ValueError as exc:
            raise ParameterError(f'TTS command {template!r} does not parse: {exc}.') from exc
        if not words:
            raise ParameterError('The TTS command is empty; e.g. "pico2wave -w {wav} {text}".')
        self.words, self.voice, self.timeout_s = words, voice, float(timeout_s)

    def synthesize(self, text: str, *, voice: str = None) -> Speech:
        """Run the command on ``text`` and read the WAV it wrote."""
        text = check_text(text)
        voice = voice or self.voice
        with tempfile.TemporaryDirectory() as tmp:
            wav = os.path.join(tmp, 'utterance.wav')
            fields = {'text': text, 'wav': wav, 'voice': voice}
            try:
                cmd = [w.format(**fields) for w in self.words]
            except (KeyError, IndexError, ValueError) as exc:
                raise ParameterError(f'TTS command field {exc} is unknown; use {{text}}, '
                                     '{wav} and {voice}.') from exc
            uses_text = any('{text}' in w for w in self.words)
            uses_wav = any('{wav}' in w for w in self.words)
            if shutil.which(cmd[0]) is None and not os.path.isfile(cmd[0]):
                raise AudioError(f'The TTS command {cmd[0]!r} is not installed (not on PATH).')
            try:
                res = subprocess.run(cmd, input=None if uses_text else text.encode(),
                                     capture_output=True, timeout=self.timeout_s)
            except (OSError, subprocess.TimeoutExpired) as exc:
                raise AudioError(f'The TTS command {cmd[0]!r} could not run: {exc}.') from exc
            if res.returncode != 0:
                err = res.stderr.decode(errors='replace').strip()
                raise AudioError(f'The TTS command {cmd[0]!r} failed (exit {res.returncode}): '
                                 f'{err[-300:] or "no message"}.')
            if uses_wav:
                if not os.path.isfile(wav):
                    raise AudioError(f'The TTS command {cmd[0]!r} wrote no file at {{wav}}.')
                with open(wav, 'rb') as f:
                    raw = f.read()
            else:
                raw = res.stdout
            y, sr = read_wav_bytes(raw, f'The TTS command {cmd[0]!r}')
        return Speech(y, sr, text)


def make_engine(spec: str = 'espeak-ng', *, voice: str = DEFAULT_VOICE, rate_wpm: int = 160):
    """Return the TTS engine named by ``spec``.

    ``'espeak-ng'`` (or ``''``) is the built-in voice; ``'command:<template>'`` runs another
    engine (:class:`CommandTTS`).
    """
    spec = (spec or 'espeak-ng').strip()
    if spec in ('espeak-ng', 'espeak'):
        return EspeakNG(voice or DEFAULT_VOICE, rate_wpm=rate_wpm)
    if spec.startswith('command:'):
        return CommandTTS(spec[len('command:'):], voice=voice)
    raise ParameterError(f'tts={spec!r} is not an engine; use "espeak-ng" or '
                         '"command:<a command line with {wav} and {text}>".')
