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

"""The live timing: chunked audio in, committed gestures out, within a bounded lag."""

import os
import pathlib

import numpy as np
import pytest

from gesture_synth.synthesis.animation import TrajectoryBuilder
from gesture_synth.audio.io import load_speech
from gesture_synth.errors import ParameterError
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.synthesis.live import (hop_pieces, LiveSynthesizer, median_durations,
                                          split_lag, split_lag_aligned)
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import HOP_LENGTH, WORKING_SR
from gesture_synth.motion.trajectory import join_trajectories
from live_twin import offline_twin


@pytest.fixture(scope='module')
def synth():
    return Synthesizer.load(None)


@pytest.fixture(scope='module')
def level_synth():
    """Return the shipped model with recorded speech levels, matched by level alone (λ = 1)."""
    model = GestureModel.load(None)
    model.pool.speech_level = np.random.default_rng(5).uniform(-30.0, 0.0, len(model.pool))
    return Synthesizer(model, level_share=1.0)


@pytest.fixture(scope='module')
def speech(sentence_wav):
    y, _ = load_speech(sentence_wav)
    return y


def stream(synth, y, chunk, lag_s):
    """Push y in chunks; return the live object, the pieces and the audio time of each."""
    live = LiveSynthesizer(synth, lag_s)
    pieces, pushed = [], []
    for i in range(0, len(y), chunk):
        pieces.append(live.push(y[i:i + chunk]))
        pushed.append(min(i + chunk, len(y)) / WORKING_SR)
    pieces.append(live.flush())
    pushed.append(len(y) / WORKING_SR)
    return live, pieces, pushed


def test_chunk_size_does_not_change_anything(synth, speech):
    y = speech[:4 * WORKING_SR]
    results = []
    for chunk in (1, 37, 400, 16000):
        live, pieces, _ = stream(synth, y, chunk, 1.0)
        results.append((live.labels, live.segments,
                        join_trajectories(pieces, synth.model.channel_names)))
    for labels, segments, traj in results[1:]:
        assert list(labels) == list(results[0][0])
        assert list(segments) == list(results[0][1])
        np.testing.assert_array_equal(traj.positions, results[0][2].positions)
        np.testing.assert_array_equal(traj.times, results[0][2].times)


HELLO = pathlib.Path(__file__).resolve().parents[1] / 'examples' / 'hello.wav'


def test_hop_pieces_cut_a_chunk_at_the_streams_hop_grid():
    assert hop_pieces(0, 0) == [(0, 0)]
    assert hop_pieces(0, HOP_LENGTH) == [(0, HOP_LENGTH)]
    assert hop_pieces(0, HOP_LENGTH + 1) == [(0, HOP_LENGTH), (HOP_LENGTH, HOP_LENGTH + 1)]
    h = HOP_LENGTH
    assert hop_pieces(37, 2 * h) == [(0, h - 37), (h - 37, 2 * h - 37), (2 * h - 37, 2 * h)]
    assert hop_pieces(HOP_LENGTH - 1, 2) == [(0, 1), (1, 2)]


def test_chunks_longer_than_a_hop_give_what_a_25_ms_feed_gives(synth):
    """Every chunking gives what a 25 ms feed gives (the known truth), on examples/hello.wav.

    Pushed whole, a 50 ms or 1 s chunk of it used to move the joints up to 0.18 rad away
    from the 25 ms feed: the rest stage and unit selection saw envelope beyond the hop of
    the labels being decoded.
    """
    y, _ = load_speech(HELLO)
    rng = np.random.default_rng(3)
    expected = None
    for chunk in (HOP_LENGTH, 2 * HOP_LENGTH, 3 * HOP_LENGTH + 37, WORKING_SR):
        live, pieces, _ = stream(synth, y, chunk, 1.0)
        traj = join_trajectories(pieces, synth.model.channel_names)
        if expected is None:
            expected = (list(live.segments), traj)
            continue
        assert list(live.segments) == expected[0]
        np.testing.assert_array_equal(traj.positions, expected[1].positions)
        np.testing.assert_array_equal(traj.times, expected[1].times)
    live = LiveSynthesizer(synth, 1.0)
    cuts = np.sort(rng.choice(np.arange(1, len(y)), 40, replace=False))
    pieces = [live.push(p) for p in np.split(y, cuts)] + [live.flush()]
    traj = join_trajectories(pieces, synth.model.channel_names)
    np.testing.assert_array_equal(traj.positions, expected[1].positions)


def test_the_prosody_halfs_hops_decoded_apart_give_the_same_motion(synth):
    """The split chain's core gives the motion of the whole chain fed 25 ms chunks.

    What the prosody node publishes per hop of a 1 s chunk (``LiveProsody.push_by_hop``),
    pushed into a decoder of its own, against the 25 ms feed (the known truth).
    """
    y, _ = load_speech(HELLO)
    ref, pieces, _ = stream(synth, y, HOP_LENGTH, 1.0)
    want = join_trajectories(pieces, synth.model.channel_names)
    live = LiveSynthesizer(synth, 1.0)
    prosody, decoder = live.prosody, live.decoder          # the two halves, used apart
    parts = []
    for i in range(0, len(y), WORKING_SR):
        for labels, envelope, intensity in prosody.push_by_hop(y[i:i + WORKING_SR]):
            parts.append(decoder.push(labels, envelope, intensity))
    parts.append(decoder.push(prosody.flush()))
    parts.append(decoder.flush(end_s=prosody.n_samples / WORKING_SR))
    got = join_trajectories(parts, synth.model.channel_names)
    assert list(decoder.segments) == list(ref.segments)
    np.testing.assert_array_equal(got.positions, want.positions)


def assert_unbounded_lag_is_offline(synth, speech) -> list:
    """Stream ``speech`` at an unbounded lag; check it against offline_twin; return phrases."""
    live, pieces, _ = stream(synth, speech, 800, 1e4)
    labels, segments, offline = offline_twin(synth, speech)
    assert list(live.labels) == list(labels)
    assert list(live.segments) == [tuple(s) for s in segments]
    traj = join_trajectories(pieces, synth.model.channel_names)
    np.testing.assert_allclose(traj.positions, offline.positions, rtol=0, atol=1e-12)
    return [tuple(s) for s in segments]


def test_unbounded_lag_equals_offline(synth, speech):
    assert_unbounded_lag_is_offline(synth, speech)


def test_the_level_match_is_the_same_in_both_timings(synth, level_synth, speech):
    """At an unbounded lag the live units see the utterance's levels; chunking is moot."""
    live, pieces, _ = stream(level_synth, speech, 800, 1e4)
    _, _, offline = offline_twin(level_synth, speech)
    traj = join_trajectories(pieces, synth.model.channel_names)
    np.testing.assert_allclose(traj.positions, offline.positions, rtol=0, atol=1e-12)
    _, _, plain = offline_twin(synth, speech)
    assert not np.allclose(offline.positions, plain.positions)      # the term chose otherwise
    y = speech[:4 * WORKING_SR]
    first = join_trajectories(stream(level_synth, y, 37, 1.0)[1], synth.model.channel_names)
    other = join_trajectories(stream(level_synth, y, 16000, 1.0)[1], synth.model.channel_names)
    np.testing.assert_array_equal(first.positions, other.positions)


@pytest.mark.parametrize('lag_s', [0.25, 0.5, 1.0, 2.0, 4.0])
def test_output_is_append_only_and_within_the_lag(synth, speech, lag_s):
    live, pieces, pushed = stream(synth, speech, 320, lag_s)
    fps = synth.fps
    expected = 0
    for piece, audio_s in zip(pieces[:-1], pushed[:-1]):
        if len(piece):
            idx = np.rint(piece.times * fps).astype(int)
            assert idx[0] == expected and np.all(np.diff(idx) == 1)   # never revised, no gap
            expected = idx[-1] + 1
    # every sample up to (audio pushed - lag) has been sent by then
    sent = 0
    for piece, audio_s in zip(pieces[:-1], pushed[:-1]):
        sent += len(piece)
        assert sent / fps >= audio_s - lag_s - 2 / fps - 0.025
    total = sum(len(p) for p in pieces)
    assert total == int(np.ceil(len(speech) / WORKING_SR * fps - 1e-9))


def test_the_public_live_path_push_and_flush(synth, speech):
    """The README's live example: gesture_synth.synthesizer.LiveSynthesizer over a Synthesizer."""
    from gesture_synth.synthesizer import LiveSynthesizer as Public
    live = Public(synth)
    parts = [live.push(speech[i:i + 1600]) for i in range(0, len(speech), 1600)]
    parts.append(live.flush())
    traj = join_trajectories(parts, synth.model.channel_names)
    assert traj.duration_s == pytest.approx(len(speech) / WORKING_SR, abs=2 / synth.fps)


def test_lag_budget_is_split_and_bounded():
    for lag in (0.1, 0.25, 1.0, 4.0):
        label, decode = split_lag(lag)
        assert label >= 1 and decode >= 0
        assert (label + decode + 2) * 0.025 + 0.05 <= max(lag, 0.15) + 1e-9
    with pytest.raises(ParameterError, match='lag_s'):
        Synthesizer.load(None, lag_s=0)


def test_random_chunkings_with_stroke_retiming_give_one_trajectory(synth, speech, rng):
    y = speech[:4 * WORKING_SR]
    assert LiveSynthesizer(synth, 4.0).align_shift_s > 0.1        # the retiming is on
    want = None
    for _ in range(3):
        cuts = np.sort(rng.integers(0, len(y), 40))
        live = LiveSynthesizer(synth, 4.0)
        parts = [live.push(c) for c in np.split(y, cuts)] + [live.flush()]
        traj = join_trajectories(parts, synth.model.channel_names)
        if want is None:
            want = traj
        np.testing.assert_array_equal(traj.positions, want.positions)


def test_the_retiming_hold_comes_out_of_the_motion_lag():
    for lag in (0.25, 0.5, 1.0, 2.0, 4.0):
        label, motion, hold, shift = split_lag_aligned(lag, 30.0)
        assert (label, motion + hold) == split_lag(lag) and 0 <= shift <= 0.25
        assert hold <= motion                    # the decoder keeps half its lookahead or more
    assert split_lag_aligned(4.0, 30.0)[3] == 0.25 and split_lag_aligned(1.0, 30.0)[3] == 0


@pytest.mark.parametrize('lag_s', [0.25, 1.0])
def test_short_lag_does_not_cut_phrases(synth, speech, lag_s):
    # phrase decisions keep a lag of D_max frames whatever the motion's lag, so a stream
    # shorter than D_max is never forced: its phrases are exactly the offline decoding
    live, pieces, _ = stream(synth, speech, 320, lag_s)
    assert len(live.labels) < synth.model.hsmm.d_max
    from gesture_synth.audio.rhythm import rhythm_envelope
    seen = synth.model.observations_of(np.asarray(live.labels),    # (with the level stream)
                                       rhythm_envelope(speech, sr=WORKING_SR))
    offline, _ = synth.model.decoding_hsmm.decode(seen)
    assert list(live.segments) == [tuple(s) for s in offline]
    traj = join_trajectories(pieces, synth.model.channel_names)
    assert np.all(np.abs(np.diff(traj.positions, axis=0))
                  <= synth.model.pool.max_step()[None, :] + 1e-12)


def test_median_durations_by_brute_force(rng):
    """Each open phrase's aim against the weighted median of the lengths it may still take."""
    D = rng.dirichlet(np.ones(12), size=3)
    D[1, 7:] = 0.0
    D[1] /= D[1].sum()
    D[2] = 0.0
    D[2, 4] = 1.0                                   # one length only: known truth 5 frames
    got = median_durations(D)
    for j in range(3):
        for n in range(1, 13):
            lengths, p = np.arange(n, 13), D[j, n - 1:]
            if p.sum() == 0:
                want = n
            else:                                   # the smallest length holding half the mass
                want = next(L for L, c in zip(lengths, np.cumsum(p)) if c >= 0.5 * p.sum())
            assert got[j, n - 1] == want, (j, n)
    assert list(got[2, :5]) == [5.0] * 5 and list(got[2, 5:]) == list(range(6, 13))


def test_progressive_builder_equals_append(rng, synth):
    pool = synth.model.pool
    phrases, t = [], 0.0
    for _ in range(6):
        d = float(rng.uniform(0.3, 2.0))
        phrases.append((pool.phrase(int(rng.integers(len(pool)))), t, d, int(rng.integers(5))))
        t += d + float(rng.uniform(0, 0.2))
    ref = synth.new_builder()
    want = join_trajectories([ref.append(*p) for p in phrases], pool.channel_names)
    builder, parts = synth.new_builder(), []
    for frames, start, dur, label in phrases:
        builder.begin(frames, start, dur, label)
        for cut in np.sort(rng.uniform(start, start + dur, 3)):
            parts.append(builder.extend(cut))
        parts.append(builder.extend(start + dur))
    got = join_trajectories(parts, pool.channel_names)
    np.testing.assert_array_equal(got.times, want.times)
    np.testing.assert_array_equal(got.positions, want.positions)
    np.testing.assert_array_equal(got.labels, want.labels)


def test_rewarp_goes_on_from_where_the_unit_is():
    frames = np.linspace(0.0, 1.0, 31)[:, None]            # a ramp: position = progress
    builder = TrajectoryBuilder(['j'], 30.0)
    builder.begin(frames, 0.0, 1.0)
    first = builder.extend(0.5)                           # half the unit in 0.5 s
    builder.rewarp(2.0)                                   # the rest over 1.5 s
    rest = builder.extend(2.0)
    pos = np.concatenate([first.positions[:, 0], rest.positions[:, 0]])
    assert len(pos) == 60 and np.all(np.diff(pos) >= 0)   # no jump back
    # unit position u = 31 t before; from u = 15.5 at t = 0.5 on, 15.5 more frames in 1.5 s
    np.testing.assert_allclose(np.diff(pos[1:16]), 31 / 900, rtol=1e-9)
    np.testing.assert_allclose(np.diff(pos[15:58]), 15.5 / 1.5 / 900, rtol=1e-9)
    assert pos[-1] == pytest.approx(1.0)
    with pytest.raises(ParameterError, match='end_s'):
        builder.rewarp(1.0)


def resident_bytes() -> int:
    """Resident set size of this process (Linux /proc), without tracing overhead."""
    with open('/proc/self/statm') as fh:
        return int(fh.read().split()[1]) * os.sysconf('SC_PAGE_SIZE')


@pytest.mark.slow
def test_one_hour_stream_has_flat_memory(synth, speech):
    live = LiveSynthesizer(synth, 1.0)
    chunk = speech[:WORKING_SR]
    for minute in range(60):
        for _ in range(60):
            live.push(chunk)
        if minute == 5:
            base = resident_bytes()
    grown = resident_bytes() - base
    assert grown < 10e6, f'memory grew by {grown / 1e6:.1f} MB over 55 minutes'


@pytest.fixture(scope='module')
def level_stream_synth():
    """Return the shipped model with a level stream whose E strongly prefers some classes."""
    from gesture_synth.model.level_stream import LevelStream
    model = GestureModel.load(None)
    e = np.random.default_rng(11).dirichlet(np.full(4, 0.3), model.hsmm.n_states)
    model.level = LevelStream(np.array([-20.0, -10.0, -4.0]), e, model.hsmm.emission_weight)
    return Synthesizer(model)


def test_unbounded_lag_equals_offline_with_the_level_stream(synth, level_stream_synth, speech):
    segments = assert_unbounded_lag_is_offline(level_stream_synth, speech)
    assert segments != [tuple(s) for s in offline_twin(synth, speech)[1]]


def test_chunk_size_does_not_change_anything_with_the_level_stream(level_stream_synth, speech):
    y = speech[:4 * WORKING_SR]
    names = level_stream_synth.model.channel_names
    results = []
    for chunk in (1, 37, 16000):
        live, pieces, _ = stream(level_stream_synth, y, chunk, 1.0)
        results.append((list(live.segments), join_trajectories(pieces, names).positions))
    for segments, positions in results[1:]:
        assert segments == results[0][0]
        np.testing.assert_array_equal(positions, results[0][1])


@pytest.mark.parametrize('lag_s', [1.0, 4.0])
def test_live_motion_is_bounded_with_the_rest_stage_off(synth, speech, lag_s):
    """The pool's joint ranges and per-sample step hold live as in the utterance timing."""
    free = Synthesizer(synth.model, rest_in_pauses=False, lag_s=lag_s)
    live, pieces, _ = stream(free, speech, 4000, lag_s)
    traj = join_trajectories(pieces, live.channel_names)
    low, high = free.model.pool.joint_range()
    assert np.all(traj.positions >= low - 1e-12) and np.all(traj.positions <= high + 1e-12)
    steps = np.abs(np.diff(traj.positions, axis=0))
    assert np.all(steps <= free.model.pool.max_step() + 1e-9)


def test_the_warm_up_runs_once_and_leaves_no_trace(synth, speech, monkeypatch):
    from gesture_synth.synthesis import live as live_module
    before = join_trajectories(stream(synth, speech, 400, 1.0)[1], synth.model.channel_names)
    monkeypatch.setattr(live_module, '_WARM', False)
    live_module.warm_up(synth.model, synth.realiser)       # again, between two streams
    assert live_module._WARM
    after = join_trajectories(stream(synth, speech, 400, 1.0)[1], synth.model.channel_names)
    np.testing.assert_array_equal(after.positions, before.positions)
    np.testing.assert_array_equal(after.times, before.times)
