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

"""YIN's faster forms (issue 22) give the old one's numbers to the bit, on one thread or two.

The old difference function and per-frame decisions are kept in ``yin_reference``. Every
field of the track (f0, lag, confidence, strength, voicing) must be the same bytes on real
speech (the examples, the ZEGGS take), on noise and silence, in float64 and float32, split
over two threads or not, whole or block by block; and the kernels that the analyses of a
file run on two threads must release the GIL, in their compiled and their JIT forms. The
intensity (eq. 1), summed the same way now, is checked against its old kernel too.
"""

import pathlib
import threading
import time

import numpy as np
import pytest

import yin_reference
from gesture_synth.audio import pitch, rhythm
from gesture_synth.audio.io import load_audio, resample
from gesture_synth.audio.prosody import ProsodyFrames, extract_frames
from gesture_synth.audio.streaming import StreamingProsody
from gesture_synth.timing import FRAME_LENGTH, HOP_LENGTH, n_prosody_frames

SR = 16000
EXAMPLES = sorted((pathlib.Path(__file__).resolve().parents[1] / 'examples').glob('*.wav'))
FIELDS = ('f0_hz', 'lag', 'confidence', 'strength', 'voiced')


def same_bits(got, want) -> None:
    """Assert that two pitch tracks hold the same bytes in every field."""
    for name in FIELDS:
        a, b = getattr(got, name), getattr(want, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), f'{name} differs in {np.sum(a != b)} frames'


def speech_16k(path) -> np.ndarray:
    """Return a file's speech at 16 kHz, float64."""
    y, sr = load_audio(path)
    return np.asarray(y if sr == SR else resample(y, sr, SR), np.float64)


@pytest.fixture(scope='module')
def zeggs_speech(zeggs):
    return speech_16k(zeggs['wav'])


@pytest.fixture(scope='module')
def noises():
    rng = np.random.default_rng(22)
    n = 40 * SR
    t = np.arange(n) / SR
    gliding = 0.3 * np.sin(2 * np.pi * (120 * t + 40 * np.sin(0.5 * t))) * (t % 3 < 2)
    return {'white': 0.1 * rng.standard_normal(n),
            'loud white': rng.standard_normal(n),
            'quiet white': 1e-4 * rng.standard_normal(n),
            'glide and pauses': gliding + 0.01 * rng.standard_normal(n),
            'silence': np.zeros(n),
            'clicks': np.where(rng.random(n) < 1e-3, 0.9, 0.0)}


@pytest.mark.parametrize('path', EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_examples_match_the_old_yin(path):
    y = speech_16k(path)
    for x in (y, y.astype(np.float32), 0.2 * y):
        same_bits(pitch.yin(x), yin_reference.yin(x))
    same_bits(pitch.yin(y, running_peak=0.5), yin_reference.yin(y, running_peak=0.5))


def test_the_zeggs_take_matches_the_old_yin(zeggs_speech):
    y = zeggs_speech
    n = n_prosody_frames(len(y), frame_length=FRAME_LENGTH, hop_length=HOP_LENGTH)
    assert n >= pitch.SPLIT_FRAMES                                  # on two threads
    want = yin_reference.yin(y)
    same_bits(pitch.yin(y), want)
    same_bits(pitch.yin(y.astype(np.float32)), yin_reference.yin(y.astype(np.float32)))
    same_bits(pitch.yin(y, running_peak=0.05), yin_reference.yin(y, running_peak=0.05))


def test_the_zeggs_take_on_one_thread_is_the_two_threads(zeggs_speech, monkeypatch):
    two = pitch.yin(zeggs_speech)
    monkeypatch.setattr(pitch, 'SPLIT_FRAMES', 1 << 62)
    same_bits(pitch.yin(zeggs_speech), two)
    monkeypatch.setattr(pitch, 'SPLIT_FRAMES', 8)          # short analyses split too
    for n in (FRAME_LENGTH + 7 * HOP_LENGTH, FRAME_LENGTH + 8 * HOP_LENGTH + 17):
        same_bits(pitch.yin(zeggs_speech[:n]), yin_reference.yin(zeggs_speech[:n]))


@pytest.mark.parametrize('what', ['white', 'loud white', 'quiet white', 'glide and pauses',
                                  'silence', 'clicks'])
def test_noise_and_silence_match_the_old_yin(noises, what):
    y = noises[what]
    same_bits(pitch.yin(y), yin_reference.yin(y))
    same_bits(pitch.yin(y.astype(np.float32)), yin_reference.yin(y.astype(np.float32)))


def test_other_arguments_match_the_old_yin(noises):
    y = noises['glide and pauses'][:20 * SR]
    for kwargs in ({'fmin': 75.0, 'fmax': 400.0}, {'threshold': 0.2},
                   {'voicing_threshold': 0.3, 'silence_threshold': 0.0},
                   {'frame_length': 600, 'hop_length': 250, 'win_length': 320},
                   {'sr': 8000, 'frame_length': 400, 'hop_length': 200}):
        same_bits(pitch.yin(y, **kwargs), yin_reference.yin(y, **kwargs))


def test_a_nan_sample_gives_what_it_gave(noises):
    """The running peak skips a NaN as the one serial maximum did, split or not."""
    y = noises['glide and pauses'].copy()
    y[[30_000, 400_123]] = np.nan
    same_bits(pitch.yin(y), yin_reference.yin(y))


def test_the_difference_function_matches_the_old_one(zeggs_speech, noises, monkeypatch):
    y = np.concatenate([zeggs_speech[:20 * SR], noises['white'][:5 * SR]])
    n = n_prosody_frames(len(y), frame_length=FRAME_LENGTH, hop_length=HOP_LENGTH)
    want = yin_reference.difference_function(y, n, tau_max=267)
    for batch in (pitch._BATCH, 1, 7, 512, n):
        monkeypatch.setattr(pitch, '_BATCH', batch)
        for k in (n, n - 1, 130, 129, 128, 5, 1):
            got = pitch.difference_function(y, k, tau_max=267)
            assert got.tobytes() == want[:k].tobytes(), (batch, k)
    grid = {'frame_length': 600, 'hop_length': 250, 'win_length': 320}
    m = n_prosody_frames(len(y), frame_length=600, hop_length=250)
    assert pitch.difference_function(y, m, tau_max=150, **grid).tobytes() == \
        yin_reference.difference_function(y, m, tau_max=150, **grid).tobytes()


def test_the_side_by_side_sums_are_the_serial_ones(rng):
    """Each lane of the interleaved kernels is the serial sum of its lag or frame."""
    dot, dots = yin_reference._dot, pitch._dots
    x = rng.standard_normal(800) * np.hanning(800)
    out = np.empty(pitch._LAGS)
    for tau in list(range(0, 40)) + list(range(250, 800 - pitch._LAGS + 1)):
        dots(x, tau, out)
        assert [dot(x, tau + i) for i in range(pitch._LAGS)] == out.tolist(), tau
    window, _ = pitch.hann_window(FRAME_LENGTH)
    y = rng.standard_normal(20 * HOP_LENGTH + FRAME_LENGTH)
    four, one = np.empty((4, 3)), np.empty((1, 3))
    xw = np.empty(FRAME_LENGTH)
    for k in range(0, 20, 4):
        pitch._window_stats(y, k * HOP_LENGTH, HOP_LENGTH, window, 134, four)
        for i in range(4):
            pitch._window_stats(y, (k + i) * HOP_LENGTH, HOP_LENGTH, window, 134, one)
            energy, peak = yin_reference._windowed_frame(y, (k + i) * HOP_LENGTH, window, xw,
                                                         134)
            assert four[i].tolist() == one[0].tolist()
            assert four[i, 1:].tolist() == [energy, peak]


def test_the_intensity_matches_the_old_one(zeggs_speech):
    from gesture_synth.audio.prosody import ENERGY_FLOOR, frame_intensity
    for y in (zeggs_speech, zeggs_speech[:FRAME_LENGTH + 6 * HOP_LENGTH]):
        n = n_prosody_frames(len(y), frame_length=FRAME_LENGTH, hop_length=HOP_LENGTH)
        assert frame_intensity(y, n, FRAME_LENGTH, HOP_LENGTH).tobytes() == \
            yin_reference._intensity(y, n, FRAME_LENGTH, HOP_LENGTH, ENERGY_FLOOR).tobytes()


def test_a_file_read_block_by_block_is_the_whole_analysis(zeggs_speech):
    """A stream of long blocks (rhythm and pitch on two threads each) equals the batch."""
    y = np.concatenate([zeggs_speech, zeggs_speech[:30 * SR]])
    stream = StreamingProsody()
    parts = [stream.push(y[i:i + (1 << 20)]) for i in range(0, len(y), 1 << 20)]
    frames = ProsodyFrames.concatenate(parts)
    batch = extract_frames(y)
    for field in ('time_s', 'intensity', 'f0_hz', 'confidence', 'voiced'):
        assert getattr(frames, field).tobytes() == getattr(batch, field).tobytes(), field
    one = rhythm.RhythmEnvelope(sr=SR)            # the same blocks, on this thread
    envelope = np.concatenate([one.push(y[i:i + (1 << 20)]) for i in range(0, len(y), 1 << 20)])
    assert stream.take_envelope().tobytes() == envelope.tobytes()
    old = yin_reference.yin(y)
    assert frames.f0_hz.tobytes() == old.f0_hz.tobytes()
    assert frames.voiced.tobytes() == old.voiced.tobytes()


def test_chunks_with_their_running_peak_are_the_whole(zeggs_speech):
    y = zeggs_speech
    whole = pitch.yin(y)
    for cut in (1 << 20, 30 * SR + 123, 5 * SR):
        tracks, peak, rest = [], 0.0, np.zeros(0)
        for i in range(0, len(y), cut):
            work = np.concatenate([rest, y[i:i + cut]])
            track = pitch.yin(work, running_peak=peak)
            tracks.append(track)
            peak = max(peak, float(np.abs(y[i:i + cut]).max()))
            rest = work[len(track.f0_hz) * HOP_LENGTH:]
        same_bits(pitch.PitchTrack(*(np.concatenate([getattr(t, f) for t in tracks])
                                     for f in FIELDS)), whole)


def test_a_live_stream_never_uses_the_helper_threads(zeggs_speech, monkeypatch):
    def refuse():
        raise AssertionError('a live push went to a helper thread')
    monkeypatch.setattr(pitch, 'helper_pool', refuse)
    import gesture_synth.audio.streaming as streaming
    monkeypatch.setattr(streaming, 'helper_pool', refuse)
    stream = StreamingProsody()
    y = zeggs_speech[:10 * SR]
    parts = [stream.push(y[i:i + 400]) for i in range(0, len(y), 400)]
    assert ProsodyFrames.concatenate(parts).f0_hz.tobytes() == extract_frames(y).f0_hz.tobytes()


def test_one_cpu_has_no_helper(monkeypatch):
    monkeypatch.setattr(pitch, '_POOL', None)
    monkeypatch.setattr(pitch.os, 'sched_getaffinity', lambda pid: {0})
    assert pitch.helper_pool() is None
    monkeypatch.setattr(pitch, '_POOL', None)
    monkeypatch.setattr(pitch.os, 'sched_getaffinity', lambda pid: {0, 1})
    pool = pitch.helper_pool()
    assert pool is not None and pitch.helper_pool() is pool
    pool.shutdown()


def spun_during(call) -> int:
    """Return how often another thread ran while ``call()`` ran on this one.

    The other thread sleeps 0.1 ms between counts, so it needs the GIL for each: a call
    that holds the GIL throughout leaves the count where it was when the call started.
    """
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1
            time.sleep(1e-4)
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    time.sleep(0.01)
    try:
        before = count[0]
        call()
        return count[0] - before
    finally:
        stop.set()
        thread.join()


@pytest.mark.parametrize('form', ['resolved', 'jit'])
def test_the_kernels_of_a_files_analysis_release_the_gil(form):
    y = np.random.default_rng(5).standard_normal(120 * SR) * 0.1
    tau_min, tau_max = pitch.lag_range(SR, pitch.FMIN_HZ, pitch.FMAX_HZ)
    n = n_prosody_frames(len(y), frame_length=FRAME_LENGTH, hop_length=HOP_LENGTH)
    diff = pitch.difference_function(y, n, tau_max=tau_max)
    window, window_ac = pitch.hann_window(FRAME_LENGTH)
    decide = pitch._yin_decide.jit() if form == 'jit' else pitch._yin_decide

    def call():
        decide(diff, y, HOP_LENGTH, tau_min, 0.1, 0.45, 0.03, 0.01, float(SR), window,
               window_ac, tau_max // 2 + 1, 3, SR / 500.0, SR / 60.0, 0.0, 0.01)
    call()                                                  # resolves (and compiles)
    assert spun_during(call) > 0
    band = np.zeros((4, 6))
    band[:, 0] = 1.0
    kernel = rhythm._envelope_kernel.jit() if form == 'jit' else rhythm._envelope_kernel
    x = np.ones(120 * SR)
    assert spun_during(lambda: kernel(band, band, x, np.zeros((4, 2)), np.zeros((4, 2)), 0,
                                      200)) > 0
