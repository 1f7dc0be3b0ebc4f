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

"""A decoded phrase much longer than its class's phrases is realised by several units.

The count is checked against a brute-force search of the rule it states (the least log
warp), the cut against the decoded phrases, and the live timing against its offline twin on
a model whose units are short enough that every phrase is cut.
"""

import dataclasses

import numpy as np
import pytest

from gesture_synth.audio.io import load_speech
from gesture_synth.model.pool import GesturePool
from gesture_synth.motion.trajectory import join_trajectories
from gesture_synth.synthesis.live import LiveSynthesizer
from live_twin import offline_twin
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.synthesis.unit_selection import split_span, unit_count
from gesture_synth.timing import HOP_S, WORKING_SR


def test_unit_count_is_the_least_log_warp(rng):
    for x in np.concatenate([rng.uniform(0.05, 12.0, 500), np.sqrt([2.0, 6.0, 12.0]) * 1.001,
                             np.sqrt([2.0, 6.0, 12.0]) * 0.999]):
        k = np.arange(1, 40)
        best = int(k[np.argmin(np.abs(np.log(x / k)))])
        assert unit_count(2.0 * x, 2.0) == best, x


def test_unit_count_of_degenerate_lengths_is_one():
    for duration, typical in ((0.0, 1.0), (1.0, 0.0), (np.nan, 1.0), (1.0, np.inf)):
        assert unit_count(duration, typical) == 1


def test_split_span_tiles_the_phrase_in_equal_parts():
    spans = split_span(3, 1.5, 6.5, 1.2)        # 5 s of 1.2 s phrases: 4 units
    assert [s[0] for s in spans] == [3] * 4
    assert spans[0][1] == 1.5 and spans[-1][2] == 6.5
    assert all(a[2] == b[1] for a, b in zip(spans, spans[1:]))
    np.testing.assert_allclose([b - a for _, a, b in spans], 1.25)


def short_unit_synth(**kwargs) -> Synthesizer:
    """Return the shipped model with every pool phrase cut to its first quarter (≥ 3 frames)."""
    model = Synthesizer.load(None).model
    pool = model.pool
    phrases = [pool.phrase(i)[:max(3, len(pool.phrase(i)) // 4)] for i in range(len(pool))]
    short = GesturePool.from_phrases(pool.channel_names, pool.fps, pool.labels, phrases,
                                     pool.rhythm)
    return Synthesizer(dataclasses.replace(model, pool=short), **kwargs)


@pytest.fixture(scope='module')
def speech(sentence_wav):
    y, _ = load_speech(sentence_wav)
    return y


def test_long_phrases_become_units_of_typical_length(speech):
    synth = short_unit_synth()
    decoded = synth.decode(speech, WORKING_SR)
    whole = short_unit_synth(split_phrases=False).decode(speech, WORKING_SR)
    assert decoded.segments == whole.segments               # the decoding is untouched
    assert len(decoded.requests) > len(decoded.segments)    # and the phrases were cut
    ends = [(start + n) * HOP_S for _, start, n in decoded.segments]
    ends[-1] = len(speech) / WORKING_SR
    cuts = {round(e, 9) for e in ends}
    for req, nxt in zip(decoded.requests, decoded.requests[1:] + [None]):
        typical = synth.candidates.typical_s(req.label)
        assert req.duration_s <= np.sqrt(2.0) * typical + 1e-9
        if nxt is not None:
            assert nxt.start_s == pytest.approx(req.start_s + req.duration_s)
            if round(nxt.start_s, 9) not in cuts:             # inside one decoded phrase
                assert nxt.label == req.label
    assert decoded.requests[-1].start_s + decoded.requests[-1].duration_s == \
        pytest.approx(len(speech) / WORKING_SR)


def stream(synth, y, chunk, lag_s):
    live = LiveSynthesizer(synth, lag_s)
    parts = [live.push(y[i:i + chunk]) for i in range(0, len(y), chunk)]
    parts.append(live.flush())
    return live, join_trajectories(parts, synth.model.channel_names)


def test_live_cuts_the_units_as_the_utterance_timing(speech):
    synth = short_unit_synth()
    live, traj = stream(synth, speech, 800, 1e4)
    labels, segments, offline = offline_twin(synth, speech)
    assert list(live.segments) == [tuple(s) for s in segments]
    np.testing.assert_allclose(traj.positions, offline.positions, rtol=0, atol=1e-12)


@pytest.mark.parametrize('lag_s', [0.5, 1.0])
def test_live_with_cut_phrases_is_chunk_invariant_and_complete(speech, lag_s):
    synth = short_unit_synth()
    _, first = stream(synth, speech, 37, lag_s)
    _, second = stream(synth, speech, 1600, lag_s)
    np.testing.assert_array_equal(first.positions, second.positions)
    assert len(first) == int(np.ceil(len(speech) / WORKING_SR * synth.fps - 1e-9))
    assert np.all(np.isfinite(first.positions))


def test_cutting_plays_the_units_nearer_their_recorded_speed(speech):
    cut = short_unit_synth().plan(speech, WORKING_SR)
    whole = short_unit_synth(split_phrases=False).plan(speech, WORKING_SR)
    assert len(cut.units) > len(whole.units)
    assert cut.unit_log_warp() < 0.5 * whole.unit_log_warp()
    span = np.array([r.duration_s for r in whole.requests])      # the metric, by hand
    expected = np.sum(span * np.abs(np.log(span / whole.unit_durations_s))) / span.sum()
    assert whole.unit_log_warp() == pytest.approx(expected)


@pytest.mark.parametrize('lag_s', [0.25, 1.0, 4.0])
def test_live_with_cut_phrases_is_append_only_and_within_the_lag(speech, lag_s):
    synth = short_unit_synth()
    live, chunk, expected, sent = LiveSynthesizer(synth, lag_s), 320, 0, 0
    for i in range(0, len(speech), chunk):
        piece = live.push(speech[i:i + chunk])
        if len(piece):
            idx = np.rint(piece.times * synth.fps).astype(int)
            assert idx[0] == expected and np.all(np.diff(idx) == 1)    # never revised
            expected = idx[-1] + 1
        sent += len(piece)
        heard_s = min(i + chunk, len(speech)) / WORKING_SR
        assert sent / synth.fps >= heard_s - lag_s - 2 / synth.fps - 0.025
