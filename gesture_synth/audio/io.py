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

"""Reading speech audio, checking that it is usable, and decoding raw PCM.

Every stage downstream works on mono float audio in [-1, 1] at ``WORKING_SR``:
:func:`load_audio` reads WAV/FLAC (anything libsndfile reads) at any rate, mixes channels
down and resamples with a polyphase filter (``scipy.signal.resample_poly``: deterministic,
no state), :func:`check_speech` refuses audio that would give meaningless prosody, and
:func:`pcm_to_float` turns the raw bytes of an ``audio_common_msgs`` message into samples.
"""

from collections.abc import Iterator
import concurrent.futures
from fractions import Fraction
import logging
import math
import os
import warnings

import numpy as np
import soundfile

from gesture_synth.errors import AudioError, ClippedAudioWarning, ParameterError
from gesture_synth.timing import FRAME_LENGTH_S, WORKING_SR

logger = logging.getLogger(__name__)

#: Shortest usable speech [s]: one prosody analysis window (§2.1). Nothing downstream needs
#: more (deltas replicate the edges, both HMMs decode a single frame, the HSMM's duration
#: floor makes any phrase length possible); below it there is no frame to decode at all.
MIN_SPEECH_S = FRAME_LENGTH_S
#: RMS level below which audio counts as silent [dBFS].
SILENCE_DBFS = -60.0
#: |sample| at or above which a sample counts as clipped.
CLIP_LEVEL = 0.999
#: Fraction of clipped samples above which check_speech warns.
CLIP_FRACTION = 1e-3

#: Sample rates accepted from any source (a file, audio_info, a say goal's PCM), and so the
#: rates the nodes may publish at (mic_source, speech_gestures) [Hz]: below 4 kHz the
#: 75-500 Hz pitch range and the intensity of speech are not there to measure; above
#: 384 kHz no recorder writes.
MIN_RATE_HZ = 4000
MAX_RATE_HZ = 384000
#: Most interleaved channels accepted in raw PCM (audio_info, a say goal, mic_source): the
#: microphone arrays robots carry have 4-8.
MAX_CHANNELS = 8

#: What soundfile raises on a file it cannot decode.
_DECODE_ERRORS = (soundfile.LibsndfileError, RuntimeError, TypeError, ValueError)

#: Data-chunk sizes from this up are placeholders of a WAV written to a pipe (espeak-ng
#: --stdout writes 0x7ffff000, others 0xffffffff): the length is unknown, not truncated.
_STREAMED_SIZE = 0x7FFF0000

#: Frames read from a sound file at once (load_audio): 1 s at 1 MHz, a few MB.
READ_BLOCK_FRAMES = 1 << 20

_CONVERT = 'convert it with: ffmpeg -i INPUT -ac 1 -ar 16000 speech.wav'
#: Leading bytes of the containers libsndfile reads, to tell "corrupt" from "not audio".
_MAGIC = (b'RIFF', b'RIFX', b'RF64', b'fLaC', b'OggS', b'FORM', b'.snd', b'caff', b'wvpk')
#: Raw PCM layouts: format name -> (numpy dtype, scale to [-1, 1], offset).
_PCM = {
    'U8': ('u1', 1 / 128, -128.0),
    'S8': ('i1', 1 / 128, 0.0),
    'S16LE': ('<i2', 1 / 2 ** 15, 0.0),
    'S16BE': ('>i2', 1 / 2 ** 15, 0.0),
    'S24LE': (None, 1 / 2 ** 23, 0.0),
    'S32LE': ('<i4', 1 / 2 ** 31, 0.0),
    'S32BE': ('>i4', 1 / 2 ** 31, 0.0),
    'F32LE': ('<f4', 1.0, 0.0),
    'F32BE': ('>f4', 1.0, 0.0),
    'F64LE': ('<f8', 1.0, 0.0),
}
#: Raw PCM formats that pcm_to_float accepts (GStreamer / audio_common names).
PCM_FORMATS = tuple(_PCM)


def load_audio(path, *, sr: int = WORKING_SR) -> tuple[np.ndarray, int]:
    """Read a sound file as mono float32 at sr.

    Parameters
    ----------
    path : str or os.PathLike
        WAV, FLAC or any other format libsndfile reads; any rate, any number of channels.
    sr : int
        Rate to resample to [Hz].

    Returns
    -------
    y : np.ndarray [shape=(n_samples,), float32]
        Channels averaged, in [-1, 1] for integer files (float files keep their values).
    sr : int
        The rate of y [Hz].

    Raises
    ------
    AudioError
        The file is missing, is not an audio file, or is corrupt.
    """
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise ParameterError(f'sr={sr!r} must be a positive integer rate, e.g. {WORKING_SR}')
    return _read(os.fspath(path), int(sr)), int(sr)


def resample(y: np.ndarray, native: int, sr: int) -> np.ndarray:
    """Resample mono samples from ``native`` to ``sr`` Hz (polyphase) as float32."""
    if native != sr and len(y):
        import scipy.signal   # here: 0.8 s to import, and 16 kHz input never needs it
        g = math.gcd(int(native), int(sr))
        y = scipy.signal.resample_poly(np.asarray(y, dtype=np.float64), sr // g, native // g)
        logger.debug('resampled from %d Hz to %d Hz', native, sr)
    return np.asarray(y, dtype=np.float32)


def audio_blocks(path, *, sr: int = WORKING_SR,
                 block_frames: int = READ_BLOCK_FRAMES) -> Iterator[np.ndarray]:
    """Read a sound file as consecutive mono float32 blocks at sr, for inputs of any length.

    The blocks, laid end to end, are exactly :func:`load_audio`'s samples; each holds
    ``block_frames`` samples (the last one fewer), so an analysis that runs block by block
    (:meth:`Synthesizer.plan_stream <gesture_synth.synthesis.synthesizer.Synthesizer>`)
    never holds the whole recording (2 h at 16 kHz is 460 MB in float32). The file is
    checked here (missing, not audio, impossible rate: AudioError), before the first
    block; decoding errors and the truncation warning come while iterating.
    """
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise ParameterError(f'sr={sr!r} must be a positive integer rate, e.g. {WORKING_SR}')
    if not (isinstance(block_frames, (int, np.integer)) and block_frames > 0):
        raise ParameterError(f'block_frames={block_frames!r} must be a positive integer')
    path = os.fspath(path)
    _check_file(path)
    return _file_blocks(path, int(sr), int(block_frames))


def _check_file(path: str) -> None:
    """Raise AudioError unless path is a readable sound file at a speech sample rate."""
    if not os.path.isfile(path):
        raise AudioError(f'no such audio file: {path!r}; give the path of a WAV or FLAC file')
    try:
        _check_rate(path, _sample_rate(path))
    except AudioError:
        raise
    except _DECODE_ERRORS as exc:
        raise _undecodable(path, exc) from None


def _file_blocks(path: str, sr: int, block_frames: int) -> Iterator[np.ndarray]:
    """Yield the resampled samples of a checked file in blocks of block_frames."""
    try:
        with soundfile.SoundFile(path) as sf:
            frames, native = sf.frames, sf.samplerate
            yield from read_ahead(reblock(_resampled_parts(sf, sr), block_frames))
    except AudioError:
        raise
    except _DECODE_ERRORS as exc:
        raise _undecodable(path, exc) from None
    _warn_if_truncated(path, frames, native)


def read_ahead(items: Iterator) -> Iterator:
    """Yield the items of an iterator, the next one made on a reader thread meanwhile.

    The file's next block is read and resampled while its caller analyses this one
    (soundfile and the resampler release the GIL): in the offline hour the 0.3 s of reading
    ran alone on one core, beside the analysis's idle share of the other (issue 22). The
    same items in the same order; an exception of the iterator is raised here, in turn.
    The thread is gone when this generator ends or is closed, so the file it reads may be
    closed after it.
    """
    end = object()
    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix='read_ahead') as reader:
        pending = reader.submit(next, items, end)
        try:
            while (item := pending.result()) is not end:
                pending = reader.submit(next, items, end)
                yield item
        finally:                       # closed early: let the read in flight finish
            concurrent.futures.wait([pending])


def reblock(parts, block_frames: int) -> Iterator[np.ndarray]:
    """Yield the samples of consecutive arrays again in blocks of block_frames (float32).

    Each block is a new array (the last one may be shorter); the same samples in the same
    order, so sums taken block by block do not depend on how the input was cut. A whole
    block at the start of a part is copied out of it once (a file at the working rate:
    every block), the rest through a buffer.
    """
    buf, fill = np.empty(block_frames, dtype=np.float32), 0
    for part in parts:
        part = np.asarray(part).reshape(-1)
        while len(part):
            if fill == 0 and len(part) >= block_frames:
                yield np.array(part[:block_frames], dtype=np.float32)
                part = part[block_frames:]
                continue
            take = min(block_frames - fill, len(part))
            buf[fill:fill + take] = part[:take]
            fill += take
            part = part[take:]
            if fill == block_frames:
                yield buf.copy()
                fill = 0
    if fill:
        yield buf[:fill].copy()


def _read(path: str, sr: int) -> np.ndarray:
    """Read a file as mono float32 at sr, or raise AudioError."""
    _check_file(path)
    try:
        with soundfile.SoundFile(path) as sf:
            y = _read_resampled(sf, sr)
            frames, native = sf.frames, sf.samplerate
    except AudioError:
        raise
    except _DECODE_ERRORS as exc:
        raise _undecodable(path, exc) from None
    _warn_if_truncated(path, frames, native)
    return y


def _resampled_parts(sf: soundfile.SoundFile, sr: int) -> Iterator[np.ndarray]:
    """Yield an open file's samples mixed down and resampled to sr, block by block.

    The same samples as resampling the whole file at once (StreamResampler is exact across
    blocks), with memory of a block: reading a 2 h file whole in float64 for
    ``resample_poly`` took about 6x the output.
    """
    stream = StreamResampler(sf.samplerate, sr)
    # read into one buffer, of the size that soundfile would make, without the copy of each
    # block out of it that soundfile would make: push copies what it returns
    out = np.zeros((min(READ_BLOCK_FRAMES, max(sf.frames, 0)), sf.channels), np.float32)
    for block in (sf.blocks(out=out) if len(out) else ()):
        yield stream.push(block.mean(axis=1) if block.shape[1] > 1 else block[:, 0])
    yield stream.flush()


def _read_resampled(sf: soundfile.SoundFile, sr: int) -> np.ndarray:
    """Read, mix down and resample an open file into one float32 array (output + a block)."""
    up_down = StreamResampler(sf.samplerate, sr)
    out = np.empty(-(-sf.frames * up_down.up // up_down.down), dtype=np.float32)
    filled = 0
    for part in _resampled_parts(sf, sr):
        out[filled:filled + len(part)] = part
        filled += len(part)
    return out[:filled]


def _undecodable(path: str, exc: Exception) -> AudioError:
    """Return the error for a file libsndfile cannot decode: corrupt audio, or not audio."""
    with open(path, 'rb') as fh:
        head = fh.read(4)
    if head in _MAGIC:
        return AudioError(f'{path!r} looks like audio but cannot be decoded (corrupt or '
                          f'truncated: {exc}); re-export it, or {_CONVERT}')
    return AudioError(f'{path!r} is not an audio file that can be read (need WAV or '
                      f'FLAC): {exc}; {_CONVERT}')


def _sample_rate(path: str) -> int:
    """Return the rate a sound file's header states [Hz] (header only, no samples read)."""
    return soundfile.info(path).samplerate


def _check_rate(path: str, rate: int) -> None:
    """Refuse a file whose sample rate cannot be that of recorded speech."""
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise AudioError(f'{path!r} says its sample rate is {rate} Hz, outside the '
                         f'{MIN_RATE_HZ}-{MAX_RATE_HZ} Hz of recorded speech: its '
                         f'header is wrong or it is not speech; {_CONVERT}')


def wav_claimed_frames(path: str) -> int | None:
    """Return the frame count a RIFF/WAVE header claims for its data chunk, if it says one.

    libsndfile reads the frames that are there and says nothing when a file is shorter
    than its header: this walks the chunk headers (no sample data is read) to compare.
    None for other formats, and for the 0 or 0xFFFFFFFF sizes of streamed WAVs.
    """
    with open(path, 'rb') as fh:
        if fh.read(4) != b'RIFF' or (fh.read(4), fh.read(4))[1] != b'WAVE':
            return None
        block_align = None
        while len(chunk := fh.read(8)) == 8:
            size = int.from_bytes(chunk[4:], 'little')
            if chunk[:4] == b'fmt ':
                block_align = int.from_bytes(fh.read(16)[12:14], 'little')
                size -= 16
            elif chunk[:4] == b'data':
                streamed = size == 0 or size >= _STREAMED_SIZE    # written before the end
                return None if streamed or not block_align else size // block_align
            fh.seek(size + (size & 1), os.SEEK_CUR)
    return None


def _warn_if_truncated(path: str, frames: int, rate: int) -> None:
    """Warn in one line when a WAV holds fewer frames than its header claims."""
    try:
        claimed = wav_claimed_frames(path)
    except OSError:
        return
    if claimed is not None and claimed > frames:
        warnings.warn(f'{path} is truncated: its header claims {claimed / rate:.2f} s of audio '
                      f'but the file holds {frames / rate:.2f} s; using the '
                      f'{frames / rate:.2f} s there (re-export it if the rest matters)',
                      stacklevel=4)


def check_speech(y: np.ndarray, sr: int, *, min_duration_s: float = MIN_SPEECH_S) -> None:
    """Raise AudioError unless y is usable speech; warn when it is clipped.

    Checks, in order: mono shape, finite samples, length >= min_duration_s (default one
    50 ms analysis window, so "Yes." of 0.3 s is accepted; only empty input is refused),
    RMS above ``SILENCE_DBFS``. Warns (:class:`ClippedAudioWarning`, a UserWarning) when
    more than ``CLIP_FRACTION`` of the samples are at full scale (|y| >= ``CLIP_LEVEL``):
    the pitch and intensity of clipped speech are distorted but still usable.
    :class:`SpeechCheck` is the same check taken block by block.
    """
    y = np.asarray(y)
    if y.ndim != 1:
        raise AudioError(f'audio must be mono [shape=(n_samples,)], got shape {y.shape}; '
                         'load it with load_audio, which mixes channels down')
    check = SpeechCheck(sr, min_duration_s=min_duration_s)
    for b in blocks(y):
        check.push(b)
    check.finish(stacklevel=3)


class SpeechCheck:
    """:func:`check_speech` of audio that arrives in consecutive blocks (any length).

    Push the blocks, then :meth:`finish` raises or warns exactly as :func:`check_speech` on
    their concatenation (same order of checks, same messages). The RMS is summed in
    float64 per pushed block, so blocks of ``READ_BLOCK_FRAMES`` samples (as
    :func:`blocks` and :func:`audio_blocks` cut them) give check_speech's very sum.
    """

    def __init__(self, sr: int, *, min_duration_s: float = MIN_SPEECH_S):
        self.sr, self.min_duration_s = sr, min_duration_s
        self.n_samples = 0
        self.n_bad = 0
        self.first_bad = -1
        self._energy = 0.0
        self._clipped = 0
        self._f64 = self._flags = self._mag = None

    @property
    def finite(self) -> bool:
        """Whether no sample so far is NaN or infinite; finish refuses the audio otherwise."""
        return self.n_bad == 0

    def push(self, block: np.ndarray) -> None:
        """Account for the next samples [shape=(n,)].

        The temporaries (finite flags, float64 copy, magnitudes) go into buffers kept from
        block to block: fresh ones, 14 bytes a sample, are page faults each time (in the
        offline hour 0.1-0.3 s). The same values and the same dot product as fresh arrays.
        """
        b = np.asarray(block).reshape(-1)
        n = len(b)
        if self._f64 is None or len(self._f64) < n or self._mag.dtype != b.dtype:
            self._f64, self._flags = np.empty(n), np.empty(n, dtype=bool)
            self._mag = np.empty(n, dtype=np.abs(b[:0]).dtype)
        ok = np.isfinite(b, out=self._flags[:n])
        bad = n - int(np.count_nonzero(ok))
        if bad and self.n_bad == 0:
            self.first_bad = self.n_samples + int(np.argmax(~ok))
        self.n_bad += bad
        b64 = self._f64[:n]
        np.copyto(b64, b, casting='unsafe')
        self._energy += float(np.dot(b64, b64))
        mag = np.abs(b, out=self._mag[:n])
        self._clipped += int(np.count_nonzero(np.greater_equal(mag, CLIP_LEVEL,
                                                               out=self._flags[:n])))
        self.n_samples += n

    def finish(self, *, stacklevel: int = 2) -> None:
        """Raise AudioError unless the audio pushed is usable speech; warn if clipped."""
        if self.n_bad:
            raise AudioError(f'audio has {self.n_bad} NaN or infinite samples (first at '
                             f'sample {self.first_bad}); re-export the file, or {_CONVERT}')
        n, sr, min_duration_s = self.n_samples, self.sr, self.min_duration_s
        duration = n / sr
        if n == 0 or duration < min_duration_s:
            what = ('empty' if n == 0 else f'{duration:.3f} s long, shorter than the '
                    f'{min_duration_s:g} s needed')
            why = ' (one prosody analysis window)' if min_duration_s == MIN_SPEECH_S else ''
            raise AudioError(f'audio is {what}; give at least {min_duration_s:g} s of '
                             f'speech{why}')
        rms = math.sqrt(self._energy / n)
        level = 20 * np.log10(rms) if rms > 0 else -np.inf
        if level < SILENCE_DBFS:
            raise AudioError(f'audio is silent: RMS {level:.1f} dBFS is below {SILENCE_DBFS} '
                             'dBFS; check the microphone or the file (is it the right one?)')
        clipped = self._clipped / n
        if clipped > CLIP_FRACTION:
            warnings.warn(f'{100 * clipped:.2f}% of the samples are at full scale: the '
                          'recording is clipped, pitch and intensity will be distorted; '
                          'record with a lower input gain', ClippedAudioWarning,
                          stacklevel=stacklevel)


def blocks(y: np.ndarray, block_frames: int = READ_BLOCK_FRAMES) -> Iterator[np.ndarray]:
    """Yield consecutive slices (views) of y of block_frames samples (bounded temporaries)."""
    for lo in range(0, len(y), block_frames):
        yield y[lo:lo + block_frames]


def load_speech(path, *, sr: int = WORKING_SR,
                min_duration_s: float = MIN_SPEECH_S) -> tuple[np.ndarray, int]:
    """Return :func:`load_audio` after :func:`check_speech` has accepted it."""
    y, sr = load_audio(path, sr=sr)
    check_speech(y, sr, min_duration_s=min_duration_s)
    return y, sr


def float_to_pcm16(y: np.ndarray) -> np.ndarray:
    """Return float samples in [-1, 1] as int16 PCM: the inverse of :func:`pcm_to_float`.

    Scaled by 32768 like the decoding side (and libsndfile), rounded, clipped to int16, so
    float -> int16 -> float gives back every sample within half a step.
    """
    x = np.asarray(y, dtype=np.float64) * 32768.0
    return np.clip(np.rint(x), -32768, 32767).astype('<i2')


def to_working_rate(audio: np.ndarray, sample_rate: int) -> np.ndarray:
    """Return speech as mono float at the working rate.

    Integer PCM is scaled by 2^(bits − 1) (int16 by 32768), as :func:`pcm_to_float` and
    libsndfile scale it, so an array and the file it came from give the same samples.
    """
    y = np.asarray(audio)
    if np.issubdtype(y.dtype, np.unsignedinteger):          # (offset binary, as WAV's 8 bit)
        half = float(np.iinfo(y.dtype).max // 2 + 1)
        y = (y.astype(np.float64) - half) / half
    elif np.issubdtype(y.dtype, np.integer):
        y = y / -float(np.iinfo(y.dtype).min)
    y = y.astype(np.float64)
    if y.ndim == 2:
        y = y.mean(axis=1)
    return resample(y, int(sample_rate), WORKING_SR)


def check_pcm_format(sample_rate, channels, sample_format) -> tuple:
    """Return (rate, channels, FORMAT) of a raw PCM stream; AudioError naming a bad field.

    The one check of a PCM header (audio_info, a say goal): a rate in
    MIN_RATE_HZ..MAX_RATE_HZ, 1..MAX_CHANNELS channels, a format of ``PCM_FORMATS``.
    """
    if not (isinstance(sample_rate, (int, np.integer)) and
            MIN_RATE_HZ <= sample_rate <= MAX_RATE_HZ):
        raise AudioError(f'sample_rate={sample_rate!r} Hz is outside the {MIN_RATE_HZ}-'
                         f'{MAX_RATE_HZ} Hz of recorded speech; give the audio\'s real rate, '
                         'e.g. 22050')
    return int(sample_rate), *_pcm_layout(sample_format, channels)[:2]


def _pcm_layout(sample_format, channels) -> tuple:
    """Return (channels, FORMAT, bytes per frame); AudioError for an unknown layout."""
    name = str(sample_format).upper()
    if name not in _PCM:
        raise AudioError(f'unknown PCM sample format {str(sample_format)[:40]!r}; supported: '
                         f'{", ".join(PCM_FORMATS)}')
    if not (isinstance(channels, (int, np.integer)) and 1 <= channels <= MAX_CHANNELS):
        raise AudioError(f'channels={channels!r} must be an integer in 1..{MAX_CHANNELS}')
    dtype = _PCM[name][0]
    return int(channels), name, (3 if dtype is None else np.dtype(dtype).itemsize) * channels


def pcm_frames(n_bytes: int, sample_format: str, channels: int) -> int:
    """Return the frames in n_bytes of interleaved PCM; AudioError unless a whole number."""
    channels, name, frame = _pcm_layout(sample_format, channels)
    if n_bytes % frame:
        raise AudioError(f'{n_bytes} bytes of {name} is not a whole number of '
                         f'{channels}-channel frames of {frame} bytes; the '
                         'message is truncated or sample_format/channels are wrong')
    return n_bytes // frame


def pcm_to_float(data, sample_format: str, channels: int) -> np.ndarray:
    """Decode interleaved raw PCM into mono float32 samples in [-1, 1].

    Parameters
    ----------
    data : bytes or any buffer of bytes
        Interleaved samples (e.g. ``audio_common_msgs/AudioData.data``).
    sample_format : str
        One of ``PCM_FORMATS`` (GStreamer names as in ``AudioInfo.sample_format``).
    channels : int
        Number of interleaved channels (1..MAX_CHANNELS); they are averaged.

    Returns
    -------
    np.ndarray [shape=(n_frames,), float32]
    """
    raw = np.frombuffer(data, dtype=np.uint8)
    n = pcm_frames(len(raw), sample_format, channels)
    out = np.empty(n, dtype=np.float32)
    for lo, block in pcm_blocks(raw, sample_format, channels):
        out[lo:lo + len(block)] = block
    return out


def pcm_blocks(data, sample_format: str, channels: int,
               block_frames: int = READ_BLOCK_FRAMES // 4) -> Iterator[tuple]:
    """Yield (first frame, mono float32 samples) of checked raw PCM, block by block.

    The temporaries (float64 of a block's samples) stay a few MB whatever the length, so
    a long message costs its mono float32 output and no more.
    """
    raw = np.frombuffer(data, dtype=np.uint8)
    channels, name, frame = _pcm_layout(sample_format, channels)
    n = pcm_frames(len(raw), name, channels)
    dtype, scale, offset = _PCM[name]
    for lo in range(0, n, block_frames):
        part = raw[lo * frame:min(n, lo + block_frames) * frame]
        if dtype is None:
            b = part.reshape(-1, 3).astype(np.int32)
            ints = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
            values = np.where(ints >= 2 ** 23, ints - 2 ** 24, ints).astype(np.float64)
        else:
            with np.errstate(invalid='ignore'):     # a signalling NaN: the callers see NaN
                values = part.view(dtype).astype(np.float64)
        yield lo, ((values + offset) * scale).reshape(-1, channels).mean(axis=1).astype(
            np.float32)


#: Largest denominator of the rate ratio of :func:`bounded_resampler`: 2560 is the one of
#: 384 kHz to 22.05 kHz, so every standard rate pair is exact.
MAX_RATIO_TERM = 2560


def bounded_resampler(native: int, sr: int) -> 'StreamResampler':
    """Return a StreamResampler from ``native`` to about ``sr`` Hz with a filter of bounded size.

    The filter of an exact ratio grows with its terms: 383,983 Hz (a prime) to 22,050 Hz
    needs 7.7 M taps (50 MB, 0.4 s to design). Here the ratio is the nearest fraction with a
    denominator up to :data:`MAX_RATIO_TERM`: exact for every standard pair (8 to 384 kHz
    to 16, 22.05, 44.1 or 48 kHz), else within 2e-4 of it (measured over every rate of
    4-384 kHz), a pitch and length change nobody hears, with at most about 1 M taps.
    """
    ratio = Fraction(int(sr), int(native)).limit_denominator(MAX_RATIO_TERM)
    return StreamResampler(ratio.denominator, ratio.numerator)


class StreamResampler:
    """Rational-rate resampling of a stream in chunks, exact across chunk borders.

    Output sample n is the one ``scipy.signal.resample_poly`` gives for the whole stream
    (Kaiser-windowed FIR of half length 10·max(up, down), beta 5, zero-phase): the filter's
    history is carried from chunk to chunk. The outputs that need samples not yet seen wait
    for the next chunk (about 10 input samples: under a millisecond of delay). A chunk of
    any length is filtered in blocks of about :attr:`BLOCK_ELEMENTS` products, so memory
    beyond input and output stays a few MB.
    """

    #: Filter products (outputs x taps) computed at once.
    BLOCK_ELEMENTS = 1 << 18

    def __init__(self, native: int, sr: int = WORKING_SR):
        g = math.gcd(int(native), int(sr))
        self.up, self.down = int(sr) // g, int(native) // g
        self.half = 10 * max(self.up, self.down)
        self.n_in = self.n_out = 0
        if self.up == self.down:
            return
        import scipy.signal   # here: 0.8 s to import, and 16 kHz input never needs it
        h = scipy.signal.firwin(2 * self.half + 1, 1.0 / max(self.up, self.down),
                                window=('kaiser', 5.0)) * self.up
        self.taps = -(-len(h) // self.up)
        poly = np.zeros(self.taps * self.up)
        poly[:len(h)] = h
        self.poly = poly.reshape(self.taps, self.up).T      # [phase, k] = h[phase + k·up]
        self.buffer = np.zeros(self.taps)                   # x[first .. n_in - 1]
        self.first = -self.taps

    def push(self, x: np.ndarray) -> np.ndarray:
        """Feed input samples; return every output sample that is now complete (a new array).

        At one rate the output is the input in float32: float32 samples are copied as they
        are (their trip through float64 was exact, and 0.1 s of the offline hour); a NaN
        among them takes that trip still, which quiets a signalling one.
        """
        if self.up == self.down:
            x = np.asarray(x).reshape(-1)
            if x.dtype == np.float32 and not np.isnan(x.min(initial=0.0)):
                return x.copy()
            return x.astype(np.float64).astype(np.float32)
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        self.buffer = np.concatenate([self.buffer, x])
        self.n_in += len(x)
        return self._emit(self.n_in)

    def flush(self) -> np.ndarray:
        """End the stream: return the last outputs (the input continued by zeros)."""
        if self.up == self.down:
            return np.zeros(0, dtype=np.float32)
        total = -(-self.n_in * self.up // self.down)
        pad = self.half // self.up + 2
        self.buffer = np.concatenate([self.buffer, np.zeros(pad)])
        return self._emit(self.n_in + pad, limit=total)

    def _emit(self, available: int, limit: int = None) -> np.ndarray:
        # output n needs input q = floor((n·down + half) / up) <= available - 1
        last = ((available - 1) * self.up - self.half) // self.down
        if limit is not None:
            last = min(last, limit - 1)
        if last < self.n_out:
            return np.zeros(0, dtype=np.float32)
        y = np.empty(last + 1 - self.n_out, dtype=np.float32)
        block = max(1, self.BLOCK_ELEMENTS // self.taps)     # outputs per block
        k = np.arange(self.taps)[None, :]
        for lo in range(self.n_out, last + 1, block):        # memory bounded by the block
            n = np.arange(lo, min(lo + block, last + 1))
            p = n * self.down + self.half
            q, phase = p // self.up, p % self.up
            idx = q[:, None] - k - self.first
            y[lo - self.n_out:lo - self.n_out + len(n)] = np.einsum(
                'nk,nk->n', self.poly[phase], self.buffer[idx])
        self.n_out = int(last) + 1
        drop = max(int(q[-1]) - self.taps + 1 - self.first, 0)   # no later output needs it
        self.buffer = self.buffer[drop:]
        self.first += drop
        return y
