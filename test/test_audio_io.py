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

"""Loading, checking and decoding speech audio: rates, channels and a bad-input table."""

import os
import threading
import warnings

import numpy as np
import pytest
import soundfile
from numpy.testing import assert_allclose

from conftest import espeak
from gesture_synth import cli
from gesture_synth.audio.io import (audio_blocks, check_speech, load_audio, load_speech,
                                    PCM_FORMATS, pcm_to_float, read_ahead, reblock,
                                    SpeechCheck)
from gesture_synth.errors import AudioError


def tone(f, seconds, sr, amp=0.5):
    """Return a sine of f Hz [shape=(seconds·sr,)]."""
    return amp * np.sin(2 * np.pi * f * np.arange(int(seconds * sr)) / sr)


def peak_hz(y, sr):
    """Return the frequency of the largest spectral peak of y."""
    spectrum = np.abs(np.fft.rfft(y * np.hanning(len(y))))
    return np.fft.rfftfreq(len(y), 1 / sr)[np.argmax(spectrum)]


@pytest.mark.parametrize('native', [8000, 16000, 22050, 44100, 48000])
@pytest.mark.parametrize('channels', [1, 2])
def test_load_any_rate_and_channels(tmp_path, native, channels):
    y = tone(440.0, 1.5, native)
    data = np.column_stack([y] * channels) if channels > 1 else y
    path = tmp_path / 'a.wav'
    soundfile.write(path, data, native, subtype='PCM_16')
    out, sr = load_audio(path)
    assert sr == 16000 and out.dtype == np.float32 and out.ndim == 1
    assert abs(len(out) - 1.5 * 16000) <= 1
    assert_allclose(peak_hz(out, sr), 440.0, atol=1.0)
    assert_allclose(np.abs(out[1000:-1000]).max(), 0.5, atol=0.02)


def test_stereo_is_mixed_down(tmp_path):
    left, right = tone(300.0, 1.2, 16000), np.zeros(int(1.2 * 16000))
    soundfile.write(tmp_path / 's.flac', np.column_stack([left, right]), 16000)
    out, _ = load_audio(tmp_path / 's.flac')
    assert_allclose(out, left / 2, atol=1e-4)


def write_bad(tmp_path, kind):
    """Write a bad input file of the given kind and return its path."""
    path = tmp_path / f'{kind}.wav'
    if kind == 'silent':
        soundfile.write(path, np.zeros(32000), 16000)
    elif kind == 'quiet':
        soundfile.write(path, tone(200.0, 2.0, 16000, amp=1e-4), 16000, subtype='FLOAT')
    elif kind == 'nan':
        y = tone(200.0, 2.0, 16000).astype(np.float32)
        y[5000] = np.nan
        soundfile.write(path, y, 16000, subtype='FLOAT')
    elif kind == 'short':
        soundfile.write(path, tone(200.0, 0.03, 16000), 16000)
    elif kind == 'empty':
        soundfile.write(path, np.zeros(0), 16000)
    elif kind == 'text':
        path.write_text('this is not a sound file\n' * 20)
    elif kind == 'truncated':
        soundfile.write(path, tone(200.0, 2.0, 16000), 16000)
        path.write_bytes(path.read_bytes()[:30])
    elif kind == 'missing':
        pass
    return path


@pytest.mark.parametrize('kind,match', [
    ('silent', 'silent.*dBFS'),
    ('quiet', 'silent'),
    ('nan', 'NaN or infinite.*sample 5000'),
    ('short', r'0\.030 s long.*at least 0\.05 s of speech \(one prosody analysis window\)'),
    ('empty', 'audio is empty'),
    ('text', 'not an audio file.*ffmpeg'),
    ('truncated', 'corrupt or truncated'),
    ('missing', 'no such audio file'),
])
def test_bad_input_table(tmp_path, kind, match):
    path = write_bad(tmp_path, kind)
    with pytest.raises(AudioError, match=match):
        load_speech(path)


def test_clipping_warns(tmp_path):
    y = np.clip(tone(200.0, 2.0, 16000, amp=3.0), -1, 1)
    soundfile.write(tmp_path / 'c.wav', y, 16000)
    with pytest.warns(UserWarning, match='clipped'):
        load_speech(tmp_path / 'c.wav')


def test_normal_speech_passes(sentence_wav):
    y, sr = load_speech(sentence_wav)
    check_speech(y, sr)
    assert len(y) / sr > 2.0


@pytest.mark.parametrize('seconds', [0.05, 0.3, 0.9])
def test_short_speech_passes(seconds):
    check_speech(tone(200.0, seconds, 16000), 16000)


@pytest.mark.parametrize('text', ['Yes.', 'Thank you.'])
def test_short_utterances_synthesize(tmp_path, capsys, text):
    """0.3–1 s of espeak-ng speech gives a short motion as long as the speech (issue 11)."""
    wav = espeak(tmp_path / 'short.wav', text)
    y, sr = load_speech(wav)
    assert 0.3 <= len(y) / sr <= 1.0
    out = tmp_path / 'short.npz'
    assert cli.main(['synthesize', str(wav), '--npz', str(out)]) == 0
    assert 'gesture phrases' in capsys.readouterr().out
    with np.load(out) as z:
        times = z['times']
    assert abs(times[-1] - len(y) / sr) <= 2 / 30


def test_check_speech_refuses_stereo():
    with pytest.raises(AudioError, match='mono'):
        check_speech(np.zeros((16000, 2)), 16000)


@pytest.mark.parametrize('fmt,dtype,scale,offset', [
    ('S16LE', '<i2', 2 ** 15, 0), ('S16BE', '>i2', 2 ** 15, 0), ('S32LE', '<i4', 2 ** 31, 0),
    ('U8', 'u1', 128, 128), ('S8', 'i1', 128, 0), ('F32LE', '<f4', 1, 0),
    ('F64LE', '<f8', 1, 0),
])
@pytest.mark.parametrize('channels', [1, 2])
def test_pcm_to_float(rng, fmt, dtype, scale, offset, channels):
    x = rng.uniform(-0.9, 0.9, size=(100, channels))
    ints = np.rint(x * scale + offset) if scale != 1 else x
    data = ints.astype(dtype).tobytes()
    got = pcm_to_float(data, fmt, channels)
    assert got.dtype == np.float32 and got.shape == (100,)
    want = ((ints.astype(float) - offset) / scale).mean(axis=1)
    assert_allclose(got, want, atol=1e-6)


def test_pcm_s24le(rng):
    ints = rng.integers(-2 ** 23, 2 ** 23, size=50)
    data = b''.join(int(v).to_bytes(3, 'little', signed=True) for v in ints)
    assert_allclose(pcm_to_float(data, 'S24LE', 1), ints / 2 ** 23, atol=1e-7)


def test_pcm_errors():
    with pytest.raises(AudioError, match='unknown PCM sample format.*S16LE'):
        pcm_to_float(b'\0\0', 'MP3', 1)
    with pytest.raises(AudioError, match='not a whole number'):
        pcm_to_float(b'\0\0\0', 'S16LE', 1)
    with pytest.raises(AudioError, match='channels'):
        pcm_to_float(b'\0\0', 'S16LE', 0)
    assert 'F32LE' in PCM_FORMATS


def test_truncated_wav_warns(tmp_path):
    """A WAV cut to half its header's length is read, with one warning naming both lengths."""
    full, half = tmp_path / 'full.wav', tmp_path / 'half.wav'
    soundfile.write(full, tone(200, 10.0, 16000), 16000, subtype='PCM_16')
    raw = full.read_bytes()
    half.write_bytes(raw[:len(raw) - 5 * 16000 * 2])
    with pytest.warns(UserWarning, match=r'half\.wav.*10\.00 s.*5\.00 s'):
        y, sr = load_audio(half)
    assert len(y) == 5 * sr


def test_truncated_wav_warns_in_one_line_on_the_command_line(tmp_path):
    import subprocess
    import sys
    full, half = tmp_path / 'full.wav', tmp_path / 'half.wav'
    soundfile.write(full, tone(200, 2.0, 16000), 16000, subtype='PCM_16')
    half.write_bytes(full.read_bytes()[:-16000 * 2])
    exe = os.path.join(os.path.dirname(sys.executable), 'gesture-synth')
    proc = subprocess.run([exe, 'features', str(half), '-o', str(tmp_path / 'f.csv')],
                          capture_output=True, text=True, timeout=300)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 0 and len(err) == 1, proc.stderr
    assert 'warning' in err[0] and 'half.wav' in err[0] and '2.00 s' in err[0]


def test_streamed_wav_does_not_warn(tmp_path):
    """espeak-ng --stdout writes a placeholder length: not a truncation."""
    import subprocess
    import warnings
    path = tmp_path / 'streamed.wav'
    path.write_bytes(subprocess.run(['espeak-ng', '--stdout', 'hello there'],
                                    capture_output=True, check=True).stdout)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        load_audio(path)


@pytest.mark.parametrize('rate', [1, 100])
def test_absurd_sample_rate_is_refused(tmp_path, rate):
    path = tmp_path / 'slow.wav'
    soundfile.write(path, tone(0.1, 20 / rate, rate), rate, subtype='PCM_16')
    with pytest.raises(AudioError, match=f'sample rate is {rate} Hz'):
        load_audio(path)


def test_integer_arrays_scale_as_libsndfile_reads_their_file(tmp_path, rng):
    """to_working_rate of int16 / uint8 arrays = libsndfile's float read of the same WAV."""
    from gesture_synth.audio.io import to_working_rate
    from gesture_synth.timing import WORKING_SR
    pcm16 = rng.integers(-32768, 32768, size=4000).astype(np.int16)
    pcm8 = rng.integers(0, 256, size=4000).astype(np.uint8)
    # (int16 written to PCM_16 / PCM_U8 lands as exactly these integers / bytes)
    for pcm, as16, subtype in ((pcm16, pcm16, 'PCM_16'),
                               (pcm8, ((pcm8.astype(np.int16) - 128) * 256), 'PCM_U8')):
        path = tmp_path / f'{subtype}.wav'
        soundfile.write(str(path), as16.astype(np.int16), WORKING_SR, subtype=subtype)
        expected, _ = soundfile.read(str(path), dtype='float64')
        assert_allclose(to_working_rate(pcm, WORKING_SR), expected, atol=1e-12)


def test_float_to_pcm16_inverts_pcm_to_float(rng):
    from gesture_synth.audio.io import float_to_pcm16
    pcm = rng.integers(-32768, 32768, size=5000).astype('<i2')
    assert np.array_equal(float_to_pcm16(pcm_to_float(pcm.tobytes(), 'S16LE', 1)), pcm)
    assert list(float_to_pcm16(np.array([-2.0, -1.0, 1.0, 2.0]))) == [-32768, -32768, 32767, 32767]


def test_audio_blocks_are_load_audio_cut_in_blocks(tmp_path, rng):
    # the long-input path (issue 12) reads a file block by block: the same samples as
    # load_audio's whole read, for a rate that needs resampling and two channels
    path = tmp_path / 'st.wav'
    n = 3 * 22050
    x = 0.3 * np.sin(np.linspace(0, 2000, n))[:, None] + 0.01 * rng.normal(size=(n, 2))
    soundfile.write(path, x, 22050, subtype='PCM_16')
    whole, _ = load_audio(path)
    parts = list(audio_blocks(path, block_frames=10000))
    assert all(len(p) == 10000 for p in parts[:-1]) and 0 < len(parts[-1]) <= 10000
    assert np.array_equal(np.concatenate(parts), whole)
    with pytest.raises(AudioError, match='no such audio file'):
        audio_blocks(tmp_path / 'missing.wav')      # refused before the first block


def test_read_ahead_gives_the_items_in_turn_and_their_error_in_its_place():
    # the next block is read on a thread while the caller analyses this one (issue 22):
    # the caller sees the same items, the iterator's error after the items before it, and
    # no reader thread is left once the generator ends or is closed
    def items():
        yield from range(5)
        raise AudioError('bad block 5')

    got = []
    with pytest.raises(AudioError, match='bad block 5'):
        for item in read_ahead(items()):
            got.append(item)
    assert got == list(range(5))
    early = read_ahead(iter(range(100)))
    assert [next(early), next(early)] == [0, 1]
    early.close()
    assert list(read_ahead(iter(()))) == []
    assert not [t for t in threading.enumerate() if t.name.startswith('read_ahead')]


def test_reblock_keeps_every_sample_in_order(rng):
    parts = [rng.normal(size=n).astype(np.float32) for n in (0, 5, 17, 3, 40, 1)]
    out = list(reblock(parts, 8))
    assert [len(b) for b in out] == [8] * 8 + [2]
    assert np.array_equal(np.concatenate(out), np.concatenate(parts))


def old_reblock(parts, block_frames):
    """Return reblock's blocks as it made them before its one-copy path for whole blocks."""
    buf, fill, out = np.empty(block_frames, dtype=np.float32), 0, []
    for part in parts:
        part = np.asarray(part).reshape(-1)
        while len(part):
            take = min(block_frames - fill, len(part))
            buf[fill:fill + take] = part[:take]
            fill += take
            part = part[take:]
            if fill == block_frames:
                out.append(buf.copy())
                fill = 0
    return out + ([buf[:fill].copy()] if fill else [])


def _bits(blocks):
    return [(b.dtype.str, b.tobytes()) for b in blocks]


def test_reblock_gives_the_bits_it_gave_before(rng):
    special = np.array([np.nan, -0.0, np.inf, -np.inf, 1e-40, 3e38, 2.0 ** -149])
    for dtype in (np.float32, np.float64, np.int16):
        for sizes in ((8, 8, 8), (0, 20, 3, 8, 17), (30,), (5, 3, 16, 1)):
            parts = [(rng.normal(size=n) * 1e4).astype(dtype) for n in sizes]
            if dtype != np.int16:
                parts[-1][:len(special)] = special[:len(parts[-1])]
            got = list(reblock(parts, 8))
            assert _bits(got) == _bits(old_reblock(parts, 8))
            got[0][0] = 7.0                         # each block is its own array
            assert all(not np.shares_memory(got[0], p) for p in parts)


@pytest.mark.parametrize('n, channels', [(2000, 1), ((1 << 20) + 5, 1), ((1 << 20) - 3, 2)])
def test_blocks_at_the_working_rate_are_the_files_samples(tmp_path, rng, n, channels):
    from gesture_synth.audio.io import READ_BLOCK_FRAMES
    path = tmp_path / 'speech.wav'
    soundfile.write(path, (0.3 * rng.normal(size=(n, channels))).clip(-1, 1), 16000,
                    subtype='PCM_16')
    y = soundfile.read(path, dtype='float32', always_2d=True)[0]
    want = (y.mean(axis=1) if channels > 1 else y[:, 0]).astype(np.float64).astype(np.float32)
    for block_frames in (READ_BLOCK_FRAMES, 1000, 3 * READ_BLOCK_FRAMES):
        blocks = list(audio_blocks(path, block_frames=block_frames))
        assert [len(b) for b in blocks[:-1]] == [block_frames] * (len(blocks) - 1)
        assert np.concatenate(blocks).tobytes() == want.tobytes()
        assert len({id(b) for b in blocks}) == len(blocks)
        assert not any(np.shares_memory(a, b) for a, b in zip(blocks, blocks[1:]))
    assert load_audio(path)[0].tobytes() == want.tobytes()


def test_one_rate_resampler_gives_the_bits_of_its_float64_trip(rng):
    from gesture_synth.audio.io import StreamResampler
    snan = np.array([0x7F800001, 0xFFA00000], dtype=np.uint32).view(np.float32)
    x = np.concatenate([rng.normal(size=1000), [np.nan, -0.0, np.inf, 1e-45, 3e38]])
    ints = [(x[:1000] * scale).clip(-top, top).astype(dtype) for dtype, scale, top in
            ((np.int16, 1e4, 3e4), (np.int32, 1e9, 2e9), (np.int64, 1e18, 9e18))]
    for y in (x.astype(np.float32), np.append(x, 1e300), *ints,
              np.concatenate([x[:5].astype(np.float32), snan]),
              x[:1000].astype(np.float32)[::3], x[:1000].astype(np.float32).reshape(-1, 1)):
        with np.errstate(over='ignore', invalid='ignore'):  # 1e300 and a signalling NaN
            got = StreamResampler(16000, 16000).push(y)
            want = np.asarray(y, dtype=np.float64).reshape(-1).astype(np.float32)
        assert got.dtype == np.float32 and got.tobytes() == want.tobytes()
        assert not np.shares_memory(got, y)


def test_speech_check_counts_as_it_did_with_fresh_temporaries(rng):
    def old_push(state, b):
        b = np.asarray(b).reshape(-1)
        ok = np.isfinite(b)
        bad = len(b) - int(np.count_nonzero(ok))
        if bad and state['n_bad'] == 0:
            state['first_bad'] = state['n'] + int(np.argmax(~ok))
        state['n_bad'] += bad
        b64 = np.asarray(b, np.float64)
        state['energy'] += float(np.dot(b64, b64))
        state['clipped'] += int(np.count_nonzero(np.abs(b) >= 0.999))
        state['n'] += len(b)

    y = rng.normal(scale=0.4, size=50_000)
    y[[7, 30_000]], y[[9, 12]] = np.nan, 1.0
    blocks = [y[:20_000].astype(np.float32), y[20_000:20_100].astype(np.float32),
              y[20_100:45_000].astype(np.float32), y[45_000:], np.zeros(0, np.float32),
              (np.nan_to_num(y[:3000]) * 3e4).clip(-32767, 32767).astype(np.int16),
              y[:5].astype(np.float32)]
    check, state = SpeechCheck(16000), dict(n=0, n_bad=0, first_bad=-1, energy=0.0, clipped=0)
    from gesture_synth.audio import io
    assert io.CLIP_LEVEL == 0.999
    for b in blocks:
        check.push(b)
        old_push(state, b)
        assert (check.n_samples, check.n_bad, check.first_bad, check._clipped) == (
            state['n'], state['n_bad'], state['first_bad'], state['clipped'])
        assert check._energy.hex() == state['energy'].hex()


@pytest.mark.parametrize('kind', ['nan', 'empty', 'short', 'silent', 'clipped', 'speech'])
def test_speech_check_in_blocks_is_check_speech(rng, kind):
    y = (0.1 * rng.normal(size=40000)).astype(np.float32)
    y = {'nan': np.where(np.arange(len(y)) % 9999 == 7000, np.nan, y), 'empty': y[:0],
         'short': y[:100], 'silent': y * 1e-5, 'clipped': np.clip(20 * y, -1, 1),
         'speech': y}[kind]

    def outcome(run):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            try:
                run()
            except AudioError as exc:
                return 'error', str(exc)
        return 'ok', [str(w.message) for w in caught]

    def in_blocks():
        check = SpeechCheck(16000)
        for lo in range(0, len(y), 3001):
            check.push(y[lo:lo + 3001])
        check.finish()

    want = outcome(lambda: check_speech(y, 16000))
    assert outcome(in_blocks) == want
    assert want[0] == ('ok' if kind in ('clipped', 'speech') else 'error')
