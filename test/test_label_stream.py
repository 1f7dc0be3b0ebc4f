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

"""decoder_node's core without rclpy: segments, gaps, stream ends, the motion of the core."""

from dataclasses import dataclass

import numpy as np
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.synthesis.label_stream import LabelStreamDecoder
from gesture_synth.synthesis.live import LiveDecoder, split_lag
from gesture_synth.timing import HOP_S

START, LAG_S = 2000.0, 1.0


@dataclass
class Labels:
    """The fields of a prosody_labels chunk the decoder reads."""

    first: int
    start_s: float
    labels: np.ndarray
    lag_s: float = None


@dataclass
class Envelope:
    """The fields of a rhythm_envelope chunk the decoder reads."""

    first: int
    start_s: float
    samples: np.ndarray


@pytest.fixture(scope='module')
def synth():
    from gesture_synth.synthesis.synthesizer import Synthesizer
    return Synthesizer.load(None)


@pytest.fixture
def labels(synth):
    """400 frames of labels in runs, as a labeller makes them."""
    rng = np.random.default_rng(7)
    n = int(synth.model.hsmm.n_labels)
    runs = [np.full(int(rng.integers(3, 12)), int(rng.integers(n))) for _ in range(60)]
    return np.concatenate(runs)[:400]


def _decoder(synth, **kw):
    args = dict(max_gap_frames=40, end_idle_s=0.5)
    args.update(kw)
    return LabelStreamDecoder(synth, split_lag(0.85)[1], LAG_S, **args)


def _feed(dec, chunks, now_s=0.0):
    """Give the decoder label chunks; return the emissions and the warnings."""
    out, warnings = [], []
    for chunk in chunks:
        warning = dec.check(chunk)
        step, gap = dec.take(chunk, now_s)
        warnings += [w for w in (warning, gap) if w]
        dec.apply(step, chunk, out.append)
    return out, warnings


def _chunks(labels, start_s=START, size=10, skip=()):
    return [Labels(f, start_s, labels[f:f + size]) for f in range(0, len(labels), size)
            if f not in skip]


def test_one_stream_is_the_live_decoders_motion_stamped_lag_s_after_its_speech(synth, labels):
    dec = _decoder(synth)
    out, warnings = _feed(dec, _chunks(labels) + [Labels(len(labels), START, labels[:0])])
    assert warnings == [] and dec.start_s is None
    assert dec.stats == {'frames': 400, 'gaps': 0, 'bad_messages': 0, 'streams': 1,
                         'idle_ends': 0}
    ref = LiveDecoder(synth.model, synth.realiser, dec.decode_lag, keep_s=LAG_S,
                      rest_in_pauses=synth.rest_in_pauses)
    want = [ref.push(labels[f:f + 10], np.zeros(0)) for f in range(0, 400, 10)]
    want.append(ref.flush(end_s=400 * HOP_S))
    assert len(out) == len(want) == 41
    for e, w in zip(out, want):
        assert e.stamp_s == START + LAG_S and e.origin == 0
        np.testing.assert_array_equal(e.trajectory.times, w.times)
        np.testing.assert_array_equal(e.trajectory.positions, w.positions)
    assert [e.begins for e in out] == [True] + [False] * 40
    assert out[-1].segments == list(ref.segments)


def test_a_short_gap_is_filled_with_the_last_label(synth, labels):
    dec = _decoder(synth)
    out, warnings = _feed(dec, _chunks(labels[:200], skip=(100, 110)))
    assert warnings == ['20 frames of prosody labels are missing (frames 100..119): filled '
                        'with the last label']
    assert dec.stats['gaps'] == 1 and dec.stats['frames'] == 200 and dec.stats['streams'] == 1
    assert dec.start_s == START


def test_a_long_gap_restarts_the_decoder_at_the_new_frame(synth, labels):
    dec = _decoder(synth, max_gap_frames=5)
    end = Labels(200, START, labels[:0])
    out, warnings = _feed(dec, _chunks(labels[:200], skip=(100,)) + [end])
    assert warnings == ['10 frames of prosody labels are missing: restarting the decoder at '
                        'frame 110']
    assert dec.stats['streams'] == 2 and dec.stats['frames'] == 190
    restart = [k for k, e in enumerate(out) if e.begins]
    assert restart == [0, 11]                     # 10 chunks, the flush, then the new one
    assert out[10].origin == 0 and out[11].origin == 110
    first = next(e.trajectory for e in out[11:] if len(e.trajectory))
    assert first.times[0] >= 110 * HOP_S - 1e-9                  # times from the start


def test_a_new_stream_commits_the_old_one_and_starts_afresh(synth, labels):
    dec = _decoder(synth)
    out, _ = _feed(dec, _chunks(labels[:50]) + _chunks(labels[:50], START + 10.0))
    assert dec.stats['streams'] == 2 and dec.start_s == START + 10.0
    assert [e.stamp_s for e in out] == [START + LAG_S] * 6 + [START + 10.0 + LAG_S] * 5
    assert [e.begins for e in out].count(True) == 2


def test_a_new_stream_goes_on_with_the_voices_level_reference(synth, labels):
    assert synth.model.level is not None                    # the shipped model levels frames
    dec = _decoder(synth, remember_voice=True)
    _feed(dec, _chunks(labels[:50]))
    meter = dec.live.levels.meter
    _feed(dec, _chunks(labels[:50], START + 10.0))
    assert dec.stats['streams'] == 2 and dec.live.levels.meter is meter
    fresh = _decoder(synth)
    _feed(fresh, _chunks(labels[:50]))
    first = fresh.live.levels.meter
    _feed(fresh, _chunks(labels[:50], START + 10.0))
    assert fresh.live.levels.meter is not first


def test_an_idle_segment_is_committed_after_end_idle_s(synth, labels):
    dec = _decoder(synth, end_idle_s=0.5)
    _feed(dec, _chunks(labels[:50]), now_s=100.0)
    out = []
    assert not dec.idle(100.5, out.append) and out == []
    assert dec.idle(100.51, out.append) and len(out) == 1
    assert dec.start_s is None and dec.stats['idle_ends'] == 1
    assert not dec.idle(200.0, out.append)                  # nothing open
    more, _ = _feed(dec, [Labels(50, START, labels[50:60])])  # later labels: a new segment
    assert more[0].begins and more[0].origin == 50 and dec.stats['streams'] == 2


def test_envelope_chunks_reach_the_decoder_realigned(synth, labels):
    dec = _decoder(synth)
    envelope = np.random.default_rng(3).random(80)
    dec.envelope(Envelope(0, START, envelope))
    out, _ = _feed(dec, _chunks(labels[:40]))
    ref = LiveDecoder(synth.model, synth.realiser, dec.decode_lag, keep_s=LAG_S,
                      rest_in_pauses=synth.rest_in_pauses)
    want = ref.push(labels[:10], envelope)
    np.testing.assert_array_equal(out[0].trajectory.positions, want.positions)


def test_labels_beyond_the_model_are_refused_and_another_lag_is_warned_about(synth, labels):
    dec = _decoder(synth)
    n = int(synth.model.hsmm.n_labels)
    with pytest.raises(ParameterError, match=rf'has the label {n}; the model has labels '
                                             rf'0..{n - 1}'):
        dec.check(Labels(0, START, np.array([0, n])))
    assert dec.check(Labels(0, START, labels[:5], lag_s=LAG_S + 4e-4)) == ''
    assert dec.check(Labels(0, START, labels[:5])) == ''
    warning = dec.check(Labels(0, START, labels[:5], lag_s=0.5))
    assert 'made for lag_s=0.5 s' in warning and '+0.500 s off its budget' in warning


def test_abandon_drops_the_segment(synth, labels):
    dec = _decoder(synth)
    _feed(dec, _chunks(labels[:30]))
    dec.abandon()
    assert dec.start_s is None
    out, _ = _feed(dec, [Labels(30, START, labels[30:40])])
    assert out[0].begins and out[0].origin == 30 and dec.stats['streams'] == 2
