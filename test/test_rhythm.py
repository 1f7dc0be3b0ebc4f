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

"""Speech-rhythm vector (eq. 8): known modulation rates, filters, degenerate spans, streaming."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gesture_synth.errors import ParameterError
from gesture_synth.audio.iir import butter_sos, sosfilt
from gesture_synth.audio.rhythm import (BAND_RANGE_HZ, RhythmEnvelope, rhythm_envelope,
                                        rhythm_vector, rhythm_vectors)

SR = 16000


def am_tone(rate_hz, seconds=4.0, carrier=1000.0, depth=0.8):
    """Return a carrier amplitude-modulated at rate_hz."""
    t = np.arange(int(seconds * SR)) / SR
    return 0.5 * (1 + depth * np.sin(2 * np.pi * rate_hz * t)) * np.sin(2 * np.pi * carrier * t)


@pytest.mark.parametrize('rate_hz', [1.0, 2.0, 4.0, 6.0, 8.0])
def test_modulation_rate_lands_in_its_band(rate_hz):
    env, rate = rhythm_envelope(am_tone(rate_hz))
    assert rate == 80 and len(env) == 4 * 80
    v = rhythm_vector(env, rate, 0.5, 3.5)
    lo, hi = BAND_RANGE_HZ
    band = int((rate_hz - lo) // ((hi - lo) / 8))
    assert np.argmax(v) == band
    assert v[band] > 0.8
    assert_allclose(v.sum(), 1.0)


def test_band_pass_attenuates_out_of_band_tones():
    t = np.arange(2 * SR) / SR
    level = {f: np.sqrt(np.mean(rhythm_envelope(0.5 * np.sin(2 * np.pi * f * t))[0][40:] ** 2))
             for f in (200.0, 1000.0, 4000.0)}
    assert level[200.0] < 0.01 * level[1000.0]
    assert level[4000.0] < 0.01 * level[1000.0]


def test_degenerate_spans_are_uniform_and_finite(rng):
    env, rate = rhythm_envelope(rng.standard_normal(2 * SR))
    spans = rhythm_vectors(env, rate, [0.0, 1.0, 1.0, 5.0, -1.0], [2.0, 1.0, 1.02, 6.0, 0.1])
    assert np.isfinite(spans).all() and (spans >= 0).all()
    assert_allclose(spans.sum(axis=1), 1.0)
    assert_allclose(spans[[1, 3]], 1 / 8)
    assert_allclose(rhythm_vector(np.zeros(200), 80, 0.0, 2.0), 1 / 8)
    assert_allclose(rhythm_vector(np.ones(200), 80, 0.0, 2.0), 1 / 8)


def test_batch_equals_one_by_one(rng, sentence_wav):
    import soundfile
    y, _ = soundfile.read(sentence_wav)
    env, rate = rhythm_envelope(y)
    starts = rng.uniform(0, len(env) / rate, 200)
    ends = starts + rng.uniform(0.05, 20.0, 200)
    batch = rhythm_vectors(env, rate, starts, ends)
    assert_allclose(batch.sum(axis=1), 1.0)
    for i in range(0, 200, 37):
        assert_allclose(batch[i], rhythm_vector(env, rate, starts[i], ends[i]), rtol=1e-12)


@pytest.mark.parametrize('chunk', [1, 37, 199, 200, 4001])
def test_stream_equals_batch(rng, chunk):
    y = rng.standard_normal(SR // 2 if chunk == 1 else 2 * SR)
    env, _ = rhythm_envelope(y)
    stream = RhythmEnvelope(sr=SR)
    got = np.concatenate([stream.push(y[i:i + chunk]) for i in range(0, len(y), chunk)])
    assert_allclose(got, env, rtol=1e-12, atol=1e-15)


def test_bad_arguments():
    with pytest.raises(ParameterError, match='multiple of 80'):
        RhythmEnvelope(sr=11025)
    with pytest.raises(ParameterError, match='one shape'):
        rhythm_vectors(np.zeros(10), 80, [0, 1], [1])


class ReferenceEnvelope(RhythmEnvelope):
    """RhythmEnvelope with push as it was before its fused kernel: two scipy sosfilt calls."""

    def push(self, samples):
        import scipy.signal
        x = np.asarray(samples, dtype=np.float64).reshape(-1)
        if self._n_pending + len(x) < self._step:
            self._pending.append(x)
            self._n_pending += len(x)
            return np.zeros(0)
        if self._pending:
            x = np.concatenate(self._pending + [x])
            self._pending, self._n_pending = [], 0
        band, self._zi_band = scipy.signal.sosfilt(self._band, x, zi=self._zi_band)
        low, self._zi_low = scipy.signal.sosfilt(self._low, np.abs(band), zi=self._zi_low)
        first = (-self._phase) % self._step
        self._phase = (self._phase + len(x)) % self._step
        return low[first::self._step].copy()


def test_fused_kernel_is_bit_identical_to_two_sosfilt_calls(rng, sentence_wav):
    import soundfile
    speech, _ = soundfile.read(str(sentence_wav), dtype='float64')
    for y in (rng.normal(scale=0.3, size=30_000), speech[:40_000] * 7.0):
        sizes = rng.integers(1, 2_000, 100)
        edges = np.cumsum(sizes)[np.cumsum(sizes) < len(y)]
        new, ref = RhythmEnvelope(sr=16000), ReferenceEnvelope(sr=16000)
        for chunk in np.split(y, edges):
            np.testing.assert_array_equal(new.push(chunk), ref.push(chunk))
        np.testing.assert_array_equal(new._zi_low, ref._zi_low)


@pytest.mark.parametrize('order,cutoff,btype,fs', [
    (4, (700.0, 1300.0), 'bandpass', 16000), (4, 10.0, 'lowpass', 16000),
    (2, 100.0, 'lowpass', 8000), (6, (300.0, 3400.0), 'bandpass', 16000)])
def test_butterworth_sections_match_scipy(rng, order, cutoff, btype, fs):
    """The own design (no scipy.signal at import, issue 22) is scipy's filter."""
    signal = pytest.importorskip('scipy.signal')
    ours = butter_sos(order, cutoff, fs=fs, btype=btype)
    ref = signal.butter(order, cutoff, btype=btype, fs=fs, output='sos')
    assert ours.shape == ref.shape
    _, h_ours = signal.sosfreqz(ours, 2048, fs=fs)
    _, h_ref = signal.sosfreqz(ref, 2048, fs=fs)
    assert_allclose(h_ours, h_ref, rtol=0, atol=1e-10)
    x = rng.standard_normal(8000)
    zi = np.zeros((len(ours), 2))
    head, state = sosfilt(ours, x[:3001], zi)
    tail, _ = sosfilt(ours, x[3001:], state)
    want = signal.sosfilt(ref, x)
    assert_allclose(np.concatenate([head, tail]), want, rtol=0,
                    atol=1e-9 * np.abs(want).max())
    assert not zi.any()   # the caller's state is not modified


def test_butterworth_refuses_what_it_cannot_design():
    with pytest.raises(ParameterError, match='even integer'):
        butter_sos(3, 100.0, fs=16000)
    with pytest.raises(ParameterError, match='two rising edges'):
        butter_sos(4, (1300.0, 700.0), fs=16000, btype='bandpass')
    with pytest.raises(ParameterError, match='btype'):
        butter_sos(4, 100.0, fs=16000, btype='highpass')


def test_one_span_vector_is_the_array_paths_row_to_the_bit():
    """rhythm_vector's scalar indices give what rhythm_vectors of the one span gives."""
    rng = np.random.default_rng(5)
    env = np.abs(rng.standard_normal(2000))
    env[300:400] = 0.25                                  # a flat stretch
    spans = [(0.0, 0.0), (-1.0, 0.5), (3.75, 3.7625), (4.99375, 5.00625), (2.0, 40.0),
             (24.9, 30.0), (0.0125 * 7, 0.0125 * 9), (3.8, 4.9), (0.5, 13.4), (0.1, 25.0)]
    spans += [tuple(sorted(rng.uniform(-1, 26, 2))) for _ in range(300)]
    spans += [(a, a + d) for a, d in zip(rng.uniform(0, 24, 200), rng.uniform(0, 0.1, 200))]
    for a, b in spans:
        want = rhythm_vectors(env, 80, np.array([a]), np.array([b]))[0]
        assert np.array_equal(rhythm_vector(env, 80, a, b), want), (a, b)


def test_one_span_index_rounds_half_to_even_as_rint():
    from gesture_synth.audio.rhythm import _sample_index
    from gesture_synth.audio.speech_activity import sample_index
    times = np.concatenate([(np.arange(-20, 200) + 0.5) / 80, np.linspace(-1, 3, 977)])
    want = sample_index(times, 80.0, 160)
    assert [_sample_index(float(t), 80.0, 160) for t in times] == want.tolist()


def loop_envelope(band, low, x, zi_band, zi_low, first, step):
    """Run the envelope kernel as it was before its unrolled form: the sections in a loop."""
    n = len(x)
    out = np.empty(max(0, (n - first + step - 1) // step))
    j, keep = 0, first
    for k in range(n):
        v = x[k]
        for s in range(band.shape[0]):
            y = band[s, 0] * v + zi_band[s, 0]
            zi_band[s, 0] = band[s, 1] * v - band[s, 4] * y + zi_band[s, 1]
            zi_band[s, 1] = band[s, 2] * v - band[s, 5] * y
            v = y
        v = abs(v)
        for s in range(low.shape[0]):
            y = low[s, 0] * v + zi_low[s, 0]
            zi_low[s, 0] = low[s, 1] * v - low[s, 4] * y + zi_low[s, 1]
            zi_low[s, 1] = low[s, 2] * v - low[s, 5] * y
            v = y
        if k == keep:
            out[j] = v
            j += 1
            keep += step
    return out


class LoopEnvelope(RhythmEnvelope):
    """RhythmEnvelope with its kernel as it was (``loop_envelope``, compiled by numba)."""

    def push(self, samples):
        import numba
        x = np.asarray(samples, dtype=np.float64).reshape(-1)
        if self._n_pending + len(x) < self._step:
            self._pending.append(x)
            self._n_pending += len(x)
            return np.zeros(0)
        if self._pending:
            x = np.concatenate(self._pending + [x])
            self._pending, self._n_pending = [], 0
        first = (-self._phase) % self._step
        self._phase = (self._phase + len(x)) % self._step
        kernel = _LOOP.setdefault('kernel', numba.njit(loop_envelope))
        return kernel(self._band, self._low, x, self._zi_band, self._zi_low, first, self._step)


_LOOP = {}


def test_the_unrolled_envelope_is_the_section_loops_to_the_bit(rng, sentence_wav):
    """Envelopes of every kind of input are the loop's to the bit, in chunks and at once.

    Speech, noise, digital silence (from the start: zero states; after speech: the states
    decay into subnormals) and subnormal input. The band-pass states may differ from the
    loop's in the sign of a zero only (the unrolled form keeps them negated); the low-pass
    states are the loop's to the bit.
    """
    import soundfile
    from gesture_synth.audio.rhythm import _envelope_kernel, _is_envelope
    speech, _ = soundfile.read(str(sentence_wav), dtype='float64')
    silence = np.zeros(40_000)                  # the band-pass state decays to subnormals
    signals = [np.concatenate([speech[:30_000], silence, speech[30_000:60_000]]),
               rng.normal(scale=0.3, size=20_000),
               np.concatenate([rng.normal(scale=1e-310, size=5_000), silence[:30_000],
                               rng.normal(scale=1e-300, size=5_000)]),
               np.zeros(3_000)]
    for y in signals:
        new, loop = RhythmEnvelope(sr=16000), LoopEnvelope(sr=16000)
        assert _is_envelope.py_func(new._band, new._low)        # the unrolled form runs
        sizes = rng.integers(0, 9_000, 200)
        edges = np.cumsum(sizes)[np.cumsum(sizes) < len(y)]
        got, want = [], []
        for chunk in np.split(y, edges):
            got.append(new.push(chunk))
            want.append(loop.push(chunk))
            assert new._zi_low.tobytes() == loop._zi_low.tobytes()
            np.testing.assert_array_equal(new._zi_band, loop._zi_band)
        got, want = np.concatenate(got), np.concatenate(want)
        assert got.tobytes() == want.tobytes()
        whole = RhythmEnvelope(sr=16000)                         # one big push
        assert whole.push(y).tobytes() == want.tobytes()
    # sections of another design take the loop, as before
    band = butter_sos(6, (300.0, 3400.0), fs=16000, btype='bandpass')
    low = butter_sos(2, 100.0, fs=16000)
    x = rng.normal(size=5_000)
    zb, zl = np.zeros((len(band), 2)), np.zeros((len(low), 2))
    zb2, zl2 = zb.copy(), zl.copy()
    assert _envelope_kernel(band, low, x, zb, zl, 3, 200).tobytes() == \
        loop_envelope(band, low, x, zb2, zl2, 3, 200).tobytes()
    assert zb.tobytes() == zb2.tobytes() and zl.tobytes() == zl2.tobytes()
