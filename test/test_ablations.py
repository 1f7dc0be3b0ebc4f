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

"""The ablations destroy the learned mapping and keep every post-decoding rule (issue 20)."""

from collections import Counter

import numpy as np
import pytest

from gesture_synth.audio.io import load_speech
from gesture_synth.errors import ParameterError
from gesture_synth.evaluation import ablations as ab
from gesture_synth.synthesis import synthesizer as synthesizer_module
from gesture_synth.synthesis.synthesizer import Synthesizer
from gesture_synth.timing import WORKING_SR

SEGMENTS = [(2, 0, 30), (0, 30, 12), (2, 42, 50), (1, 92, 7), (3, 99, 21)]


@pytest.fixture(scope='module')
def speech(sentence_wav):
    """Return an espeak-ng sentence at the working rate."""
    return load_speech(sentence_wav, sr=WORKING_SR)[0]


def test_permuted_segments_keep_the_multiset_and_tile_the_same_span(rng):
    out = ab.permuted_segments(SEGMENTS, rng)
    assert Counter((s, n) for s, _, n in out) == Counter((s, n) for s, _, n in SEGMENTS)
    starts = [a for _, a, _ in out]
    ends = [a + n for _, a, n in out]
    assert starts[0] == 0 and starts[1:] == ends[:-1] and ends[-1] == 120
    orders = {tuple(s for s, _, _ in ab.permuted_segments(SEGMENTS, np.random.default_rng(k)))
              for k in range(20)}
    assert len(orders) > 1                            # it does permute


def test_random_classes_keep_the_boundaries_and_draw_from_the_classes(rng):
    out = ab.random_classes(SEGMENTS * 20, [4, 7], rng)
    assert [(a, n) for _, a, n in out] == [(a, n) for _, a, n in SEGMENTS * 20]
    drawn = Counter(s for s, _, _ in out)
    assert set(drawn) == {4, 7} and min(drawn.values()) > 30     # both, about evenly
    with pytest.raises(ParameterError, match='at least one class'):
        ab.random_classes(SEGMENTS, [], rng)


@pytest.mark.parametrize('n', [1, 2, 7, 10])
def test_shifted_labels_are_a_circular_shift_by_half(n):
    labels = list(range(100, 100 + n))
    half = n // 2
    assert list(ab.shifted_labels(labels)) == labels[n - half:] + labels[:n - half]


def test_every_ablation_goes_through_the_synthesizers_rules(speech, monkeypatch, rng):
    synth = Synthesizer.load()
    decoded = synth.decode(speech, WORKING_SR)
    calls = Counter()

    def spying(name, original):
        def spy(*args, **kwargs):
            calls[name] += 1
            return original(*args, **kwargs)
        return spy
    for name in ('follow_speech', 'rest_in_pauses_of', 'phrase_requests'):
        monkeypatch.setattr(synth, name, spying(name, getattr(synth, name)))
    for module in (synthesizer_module, ab):        # the stroke retiming, wherever it is called
        monkeypatch.setattr(module, 'align_strokes',
                            spying('align_strokes', module.align_strokes))
    n = int(np.floor(len(speech) / WORKING_SR * synth.fps))
    for name in ab.ABLATIONS:
        calls.clear()
        motion = ab.ablation_motion(synth, name, speech, decoded, rng)
        assert abs(len(motion) - n) <= 1 and np.all(np.isfinite(motion)), name
        assert calls['rest_in_pauses_of'] == 1, name          # rest in the pauses, once
        assert calls['align_strokes'] == 1, name              # strokes retimed, once
        if name in ('random_classes', 'permuted_segments', 'shifted_labels'):
            assert calls['phrase_requests'] == 1, name        # unit splitting, rhythm
    with pytest.raises(ParameterError, match='use one of'):
        ab.ablation_motion(synth, 'no_such', speech, decoded, rng)


def test_the_no_model_system_decodes_nothing(speech, monkeypatch, rng):
    synth = Synthesizer.load()
    decoded = synth.decode(speech, WORKING_SR)

    def refuse(*args, **kwargs):
        raise AssertionError('the no-model system decoded with the model')
    monkeypatch.setattr(synth.model.hsmm, 'decode', refuse)
    monkeypatch.setattr(synth.model.prosody_hmm, 'predict', refuse)
    motion = ab.ablation_motion(synth, 'gated_clips', speech, decoded, rng)
    assert len(motion) > 0
    # every pose comes from the training motion's range (clips of it, smoothed and bounded)
    lo, hi = synth.model.pool.joint_range()
    assert np.all(motion >= lo - 1e-9) and np.all(motion <= hi + 1e-9)


def test_ablations_are_seeded(speech):
    synth = Synthesizer.load()
    decoded = synth.decode(speech, WORKING_SR)
    for name in ab.ABLATIONS:
        a = ab.ablation_motion(synth, name, speech, decoded, np.random.default_rng(3))
        b = ab.ablation_motion(synth, name, speech, decoded, np.random.default_rng(3))
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize('lag_s', [1.0, 4.0])
def test_the_live_timings_ablations_keep_the_rules_the_live_timing_has(speech, monkeypatch,
                                                                       rng, lag_s):
    from gesture_synth.synthesis.live import LiveSynthesizer
    synth = Synthesizer.load(lag_s=lag_s)
    retimes_live = LiveSynthesizer(synth).align_shift_s > 0     # what the live timing does
    rules = ab.live_rules(synth)
    assert rules.align_beats == retimes_live and synth.align_beats    # synth unchanged
    assert rules.rest_in_pauses == synth.rest_in_pauses and rules.model is synth.model
    calls = Counter()
    for module in (synthesizer_module, ab):

        def spy(*args, _original=module.align_strokes, **kwargs):
            calls['align_strokes'] += 1
            return _original(*args, **kwargs)
        monkeypatch.setattr(module, 'align_strokes', spy)
    decoded = synth.decode(speech, WORKING_SR)
    for name in ab.ABLATIONS:
        calls.clear()
        ab.ablation_motion(rules, name, speech, decoded, rng)
        assert calls['align_strokes'] == int(retimes_live), name


def test_scripted_phrases_are_known_from_their_start_and_final_at_their_end():
    script = ab.ScriptedPhrases([(2, 0, 3), (0, 3, 2), (1, 5, 4)])
    assert script.tentative_since(0) == []                      # nothing heard yet
    done = [script.push(0) for _ in range(4)]                   # frames 0..3 heard
    assert done == [[], [], [(2, 0, 3)], []]                    # committed at its last frame
    assert script.n_pushed == 4
    assert script.tentative_since(0) == [(0, 3, 1)]             # open: its length so far
    assert script.push(0) == [(0, 3, 2)]
    assert script.tentative_since(0) == []                      # the next one starts at 5
    script.push(0)
    assert script.tentative_since(0) == [(1, 5, 1)] and script.tentative_since(9) == []
    assert script.flush() == [(1, 5, 4)] and script.flush() == []


def test_the_live_chain_plays_scripted_phrases_as_given(speech):
    synth = Synthesizer.load()
    classes = ab.pool_classes(synth)
    n_frames = len(speech) // int(WORKING_SR * 0.025)
    segments, t, k = [], 0, 0
    while t < n_frames:                                         # 1 s phrases, classes in turn
        n = min(40, n_frames - t)
        segments.append((int(classes[k % len(classes)]), t, n))
        t, k = t + n, k + 1
    from gesture_synth.synthesis.live import stream_utterance
    traj, committed = stream_utterance(synth, speech, decisions=ab.ScriptedPhrases(segments))
    assert [tuple(s) for s in committed] == segments            # every phrase, in order
    frame = (np.asarray(traj.times) / 0.025).astype(int)
    script = np.concatenate([np.full(n, s) for s, _, n in segments])
    inside = frame < len(script)
    agree = np.mean(np.asarray(traj.labels)[inside] == script[frame[inside]])
    assert agree > 0.9                                          # blends at the joins only


def test_the_live_timings_phrase_ablations_are_realised_by_the_live_chain(speech, monkeypatch,
                                                                          rng):
    synth = Synthesizer.load()
    decoded = synth.decode(speech, WORKING_SR)
    calls = Counter()
    original = ab.stream_utterance

    def spy(*args, **kwargs):
        calls[type(kwargs.get('decisions')).__name__] += 1
        return original(*args, **kwargs)
    monkeypatch.setattr(ab, 'stream_utterance', spy)
    monkeypatch.setattr(synth, 'realise', lambda *a, **k: pytest.fail('utterance realiser'))
    for name in ('random_classes', 'permuted_segments', 'shifted_labels'):
        calls.clear()
        motion = ab.ablation_motion(synth, name, speech, decoded, rng, live=True)
        assert calls == {'ScriptedPhrases': 1} and np.all(np.isfinite(motion)), name
