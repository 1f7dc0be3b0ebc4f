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
import re
import shutil
import tempfile
import threading
from typing import Protocol, runtime_checkable

import numpy as np

from gesture_synth.audio.io import (bounded_resampler, check_pcm_format, float_to_pcm16,
                                    pcm_blocks, pcm_frames)
from gesture_synth.audio.process_group import check_timeout, run_group
from gesture_synth.audio.tts_defaults import DEFAULT_VOICE, MAX_TEXT_CHARS, TIMEOUT_S
from gesture_synth.audio.tts_template import CommandTemplate
from gesture_synth.errors import AudioError, Cancelled, ParameterError

log = logging.getLogger(__name__)

_VOICE = re.compile(r'[A-Za-z0-9][A-Za-z0-9_+.-]{0,63}')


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
    """Return ``text`` stripped; ParameterError if it is empty, too long or not passable.

    A NUL character or a lone surrogate cannot be an argument or UTF-8 on a pipe: refused
    here with a line, instead of an exception from the process call.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError('The text to say is empty; give some words, e.g. "Hello, I am '
                             'your robot."')
    text = text.strip()
    if len(text) > MAX_TEXT_CHARS:
        raise ParameterError(f'The text has {len(text)} characters; at most {MAX_TEXT_CHARS} '
                             'in one utterance (split it into several).')
    try:
        text.encode('utf-8')
    except UnicodeEncodeError:
        raise ParameterError('The text is not valid Unicode (a lone surrogate); send it as '
                             'UTF-8.') from None
    if '\x00' in text:
        raise ParameterError('The text contains a NUL character; remove it.')
    return text


def check_voice(voice) -> str:
    """Return ``voice`` if it is a voice name; ParameterError otherwise.

    A name is 1-64 letters, digits and ``_ + . -``, starting with a letter or digit, without
    ``..``: never a path (espeak-ng loads a voice given as a path from anywhere; a crafted
    file made it crash) and never an option. espeak-ng's names (``en-us``, ``en-gb+f3``,
    ``mb-en1``) and Piper's (``en_US-lessac-medium``) are such names.
    """
    if not isinstance(voice, str) or not _VOICE.fullmatch(voice) or '..' in voice:
        shown = repr(voice if not isinstance(voice, str) or len(voice) <= 40
                     else voice[:40] + '...')
        raise ParameterError(f'voice={shown} is not a voice name (letters, digits, _ + . -; '
                             'no path, no leading -), e.g. en-us (`espeak-ng --voices` lists '
                             'espeak-ng\'s).')
    return voice


def _one_line(message: str) -> str:
    """Return an engine's message on one line (its lines joined by ' / ')."""
    return ' / '.join(line.strip() for line in message.strip().splitlines() if line.strip())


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


def check_duration(duration_s: float, max_duration_s: float) -> float:
    """Return ``duration_s`` [s]; ParameterError if an utterance is longer than the most."""
    if duration_s > max_duration_s:
        raise ParameterError(f'The utterance lasts {duration_s:.1f} s; at most '
                             f'{max_duration_s:g} s in one (split it into several).')
    return duration_s


def speech_from_pcm(data, sample_rate, channels, sample_format, *, rate: int,
                    max_duration_s: float, cancel: threading.Event = None) -> Speech:
    """Return raw PCM (a say goal's audio) as Speech at ``rate`` Hz; checked before decoding.

    The header is checked first (:func:`~gesture_synth.audio.io.check_pcm_format`, a whole
    number of frames, at most ``max_duration_s`` of audio by its rate), so no claim of the
    sender is allocated: a rate of 3 Hz over 40 kB ("hours") or of 4294967295 Hz is refused
    in a line. The samples are then decoded and resampled block by block
    (:func:`~gesture_synth.audio.io.bounded_resampler`): memory is the mono float32 output
    at ``rate`` plus a block. ``cancel`` is looked at between blocks.
    """
    raw = np.frombuffer(data, dtype=np.uint8)
    native, channels, name = check_pcm_format(sample_rate, channels, sample_format or 'S16LE')
    check_duration(pcm_frames(len(raw), name, channels) / native, max_duration_s)
    resampler = bounded_resampler(native, rate)
    parts = []
    for _, block in pcm_blocks(raw, name, channels):
        if cancel is not None and cancel.is_set():
            raise Cancelled('the decoding of the audio was cancelled.')
        parts.append(resampler.push(block))
    parts.append(resampler.flush())
    return Speech(np.concatenate(parts), rate)


@runtime_checkable
class TTSEngine(Protocol):
    """What a TTS engine is to the say surface: a default voice, a rate it may take, speech.

    The seam that the command line and the say node speak through (:func:`make_engine` makes
    one); an engine of another kind implements these three and nothing else is asked of it.
    """

    voice: str

    def synthesize(self, text: str, *, voice: str = None,
                   cancel: threading.Event = None) -> 'Speech':
        """Speak ``text`` (a voice name, default the engine's); ``cancel`` stops the call."""

    def set_rate(self, rate_wpm: int) -> bool:
        """Take a speaking rate [words/min]; False where the engine has none to set."""


#: Speaking rates espeak-ng takes [words per minute].
ESPEAK_RATE_WPM = (80, 450)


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
    timeout_s : float
        Longest time one call may take [s] (:func:`~gesture_synth.audio.process_group.
        run_group`: then it and every process it started are killed).
    """

    def __init__(self, voice: str = DEFAULT_VOICE, *, rate_wpm: int = 160, pitch: int = 50,
                 exe: str = None, timeout_s: float = TIMEOUT_S):
        self.voice, self.rate_wpm, self.pitch, self.exe = voice, rate_wpm, pitch, exe
        self.timeout_s = check_timeout(timeout_s)

    def _exe(self) -> str:
        exe = self.exe or shutil.which('espeak-ng')
        if not exe:
            raise AudioError('espeak-ng is not installed (it is the built-in voice): install '
                             'it (Debian/Ubuntu: `sudo apt-get install espeak-ng`), or give a '
                             'WAV of another TTS (--wav) or another engine (--tts).')
        return exe

    def synthesize(self, text: str, *, voice: str = None,
                   cancel: threading.Event = None) -> Speech:
        """Speak ``text`` (with ``voice``, default the engine's) and return the utterance.

        The text follows ``--``, so espeak-ng never reads it as an option; ``cancel`` (set
        from another thread) stops the call with :class:`~gesture_synth.errors.Cancelled`.
        """
        text = check_text(text)
        voice = check_voice(voice or self.voice)
        lo, hi = ESPEAK_RATE_WPM
        if not (lo <= int(self.rate_wpm) <= hi and 0 <= int(self.pitch) <= 99):
            raise ParameterError(f'rate_wpm={self.rate_wpm} must be in {lo}..{hi} and '
                                 f'pitch={self.pitch} in 0..99.')
        cmd = [self._exe(), '-v', voice, '-s', str(int(self.rate_wpm)), '-p',
               str(int(self.pitch)), '--stdout', '--', text]
        try:
            res = run_group(cmd, timeout_s=self.timeout_s, cancel=cancel)
        except OSError as exc:
            raise AudioError(f'espeak-ng could not run: {exc}.') from exc
        err = res.stderr.decode(errors='replace').strip()
        if res.returncode != 0 or len(res.stdout) <= 44:
            if 'voice' in err.lower():
                raise ParameterError(f'espeak-ng has no voice {voice!r}; e.g. en-us, en-gb, '
                                     'de (`espeak-ng --voices` lists them).')
            raise AudioError(f'espeak-ng failed (exit {res.returncode}): '
                             f'{_one_line(err) or "no audio"}.')
        y, sr = read_wav_bytes(res.stdout, 'espeak-ng')
        return Speech(y, sr, text)

    def set_rate(self, rate_wpm: int) -> bool:
        """Speak at ``rate_wpm`` from the next call on; ParameterError outside 80..450."""
        lo, hi = ESPEAK_RATE_WPM
        if not lo <= int(rate_wpm) <= hi:
            raise ParameterError(f'rate_wpm={rate_wpm} must be in {lo}..{hi}, e.g. 160.')
        self.rate_wpm = int(rate_wpm)
        return True


class CommandTTS:
    """Any TTS with a command line that writes a WAV file (or a WAV stream to stdout).

    Parameters
    ----------
    template : str
        The command, split like a shell line (no shell runs it), with fields ``{text}``
        (the text), ``{wav}`` (the WAV file to write; without it the WAV is read from stdout)
        and ``{voice}``, checked here (:class:`~gesture_synth.audio.tts_template.
        CommandTemplate`: the text stays data). When ``{text}`` is absent the text goes to
        the command's standard input. Examples: ``pico2wave -l en-US -w {wav} {text}``;
        ``piper --model en_US-lessac-medium.onnx --output_file {wav}`` (text on stdin);
        ``text2wave -o {wav}`` (Festival).
    voice : str
        Substituted for ``{voice}`` when a call names none (a name: :func:`check_voice`).
    timeout_s : float
        Longest time the command may take [s]; then its whole process group is killed.
    """

    def __init__(self, template: str, *, voice: str = '', timeout_s: float = TIMEOUT_S):
        self.template = CommandTemplate(template)
        self.voice, self.timeout_s = voice, check_timeout(timeout_s)

    def synthesize(self, text: str, *, voice: str = None,
                   cancel: threading.Event = None) -> Speech:
        """Run the command on ``text`` and read the WAV it wrote."""
        text = check_text(text)
        voice = voice or self.voice
        if voice or self.template.uses_voice:
            voice = check_voice(voice)
        program = self.template.program
        if shutil.which(program) is None and not os.path.isfile(program):
            raise AudioError(f'The TTS command {program!r} is not installed (not on PATH).')
        with tempfile.TemporaryDirectory() as tmp:
            wav = os.path.join(tmp, 'utterance.wav')
            cmd = self.template.fill(text, wav, voice)
            try:
                res = run_group(cmd, stdin=None if self.template.uses_text else text.encode(),
                                timeout_s=self.timeout_s, cancel=cancel)
            except OSError as exc:
                raise AudioError(f'The TTS command {program!r} could not run: {exc}.') from exc
            if res.returncode != 0:
                err = _one_line(res.stderr.decode(errors='replace'))
                raise AudioError(f'The TTS command {program!r} failed (exit {res.returncode}): '
                                 f'{err[-300:] or "no message"}.')
            if self.template.uses_wav:
                if not os.path.isfile(wav):
                    raise AudioError(f'The TTS command {program!r} wrote no file at {{wav}}.')
                with open(wav, 'rb') as f:
                    raw = f.read()
            else:
                raw = res.stdout
            y, sr = read_wav_bytes(raw, f'The TTS command {program!r}')
        return Speech(y, sr, text)

    def set_rate(self, rate_wpm: int) -> bool:
        """Return False: a command's template has no rate field (the rate is its own)."""
        return False


def make_engine(spec: str = 'espeak-ng', *, voice: str = DEFAULT_VOICE, rate_wpm: int = 160,
                timeout_s: float = TIMEOUT_S) -> TTSEngine:
    """Return the TTS engine named by ``spec``, checked (a bad template fails here, once).

    ``'espeak-ng'`` (or ``''``) is the built-in voice; ``'command:<template>'`` runs another
    engine (:class:`CommandTTS`). ``voice`` is the default voice (a name:
    :func:`check_voice`), ``timeout_s`` the longest one call may take [s].
    """
    spec = (spec or 'espeak-ng').strip()
    if voice:
        check_voice(voice)
    if spec in ('espeak-ng', 'espeak'):
        return EspeakNG(voice or DEFAULT_VOICE, rate_wpm=rate_wpm, timeout_s=timeout_s)
    if spec.startswith('command:'):
        return CommandTTS(spec[len('command:'):], voice=voice, timeout_s=timeout_s)
    raise ParameterError(f'tts={spec!r} is not an engine; use "espeak-ng" or '
                         '"command:<a command line with {wav} and {text}>".')
