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

"""The speech of a bag or a video, held as an array or read from its file block by block.

``export_bag`` and ``render_video`` need the speech's length before they write and its
samples in order while they write (the /audio messages, the video's sound track). A
:class:`FileSpeech` gives both without holding the recording (2 h at 16 kHz is 0.46 GB in
float32): the samples of :func:`audio_io.audio_blocks`, which are :func:`load_audio`'s.
"""

import os
import warnings

import numpy as np

from gesture_synth.audio import io as audio_io
from gesture_synth.errors import ParameterError
from gesture_synth.timing import WORKING_SR


class ArraySpeech:
    """Speech held as an array: its length, rate and consecutive chunks of it."""

    def __init__(self, y: np.ndarray, sr: int):
        self.y, self.sr, self.n_samples = y, int(sr), len(y)

    def chunks(self, step: int):
        """Yield the samples in consecutive pieces of step (the last one may be shorter)."""
        return audio_io.blocks(self.y, step)


class FileSpeech:
    """A speech file read block by block at WORKING_SR (:func:`audio_io.audio_blocks`).

    Only one read block (2^20 samples) and one chunk are held at once. The length is
    given (``Plan.audio_s`` times WORKING_SR) or counted by a first pass over the file;
    :meth:`chunks` raises ParameterError if the file no longer holds that many samples.
    """

    def __init__(self, path, n_samples: int = None):
        self.path, self.sr = os.fspath(path), WORKING_SR
        audio_io.audio_blocks(self.path)                  # missing / not audio: AudioError
        if n_samples is None:
            n_samples = sum(len(b) for b in self._blocks())
        self.n_samples = int(n_samples)
        if self.n_samples <= 0:
            raise ParameterError(f'{self.path} holds no samples; give a speech file.')

    def _blocks(self):
        """Yield audio_blocks' blocks, without repeating its truncation warning."""
        it = audio_io.audio_blocks(self.path, sr=self.sr)
        while True:
            with warnings.catch_warnings():   # the analysis' own read warned already
                warnings.simplefilter('ignore')
                block = next(it, None)
            if block is None:
                return
            yield block

    def chunks(self, step: int):
        """Yield the samples in consecutive pieces of step (the last one may be shorter)."""
        n = 0
        for chunk in audio_io.reblock(self._blocks(), step):
            n += len(chunk)
            yield chunk
        if n != self.n_samples:
            raise ParameterError(f'{self.path} changed while it was read: {n} samples '
                                 f'read, {self.n_samples} expected.')


def speech_source(audio, n_samples: int = None, dtype=None):
    """Return audio, ``(samples, rate)`` or a speech file's path, as an Array/FileSpeech.

    An ArraySpeech or FileSpeech is returned as it is.

    Raises ParameterError for samples that are not one non-empty channel at a positive
    rate; ``dtype`` converts the samples of an array (None: kept as they are).
    """
    if isinstance(audio, (ArraySpeech, FileSpeech)):
        return audio
    if isinstance(audio, (str, os.PathLike)):
        return FileSpeech(audio, n_samples)
    y, sr = audio
    y = np.asarray(y, dtype=dtype)
    if y.ndim != 1 or not len(y) or not int(sr) > 0:
        raise ParameterError(f'audio must be (mono samples, rate); got shape {y.shape} at '
                             f'{sr!r} Hz.')
    return ArraySpeech(y, int(sr))
