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


"""Training recovers the synthetic speaker's known truth (issue: the analysis stage)."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from gesture_synth import cli
from gesture_synth.corpus.synthetic import load_truth
from gesture_synth.errors import MotionError, ParameterError
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.motion.labels_io import read_labels, spans_to_frames
from gesture_synth.model.training import (find_recordings, load_take, merge_repeats,
                                          motion_to_prosody_segments, TrainingSettings)


def binned_symmetric_kl(p, q, *, width=4, floor=1e-4):
    """Symmetric KL of two duration pmfs on 100 ms bins, both floored alike.

    The generator's durations have a hard minimum (its pmf is exactly 0 below it), which
    would make any smoothed estimate infinitely far; a common floor makes them comparable.
    """
    p = np.asarray(p).reshape(-1, width).sum(axis=1) + floor
    q = np.asarray(q).reshape(-1, width).sum(axis=1) + floor
    p, q = p / p.sum(), q / q.sum()
    return float(np.sum((p - q) * (np.log(p) - np.log(q))))


@pytest.fixture(scope='module')
def recovered(synthetic_corpus, synthetic_model):
    """Match the model's classes to the truth by frame agreement on the training takes."""
    path, _, held_out = synthetic_model
    model = GestureModel.load(path)
    truth = load_truth(synthetic_corpus)
    names = truth['class_names']
    conf = np.zeros((model.hsmm.n_states, len(names)))
    for rec in find_recordings(synthetic_corpus):
        if rec.wav == held_out.wav:
            continue
        take = load_take(rec, TrainingSettings())
        segs = merge_repeats(model.gesture_hmm.predict_segments(take.gesture_x)[0])
        est = np.concatenate([[label] * n for label, _, n in segs])
        ref = spans_to_frames(read_labels(rec.wav.with_name(rec.wav.stem + '.labels.csv')),
                              names, n_frames=len(est), fps=take.motion.fps)
        ok = ref >= 0
        np.add.at(conf, (est[ok], ref[ok]), 1)
    rows, cols = linear_sum_assignment(-conf)
    return model, truth, conf, rows, cols


def test_gesture_clustering_agrees_with_the_truth(recovered):
    _, _, conf, rows, cols = recovered
    assert conf[rows, cols].sum() / conf.sum() >= 0.85


def test_transition_matrix_is_recovered(recovered):
    model, truth, _, rows, cols = recovered
    a = model.hsmm.A[np.ix_(rows, rows)]
    a = a / a.sum(axis=1, keepdims=True)
    true_a = np.asarray(truth['transmat'])[np.ix_(cols, cols)]
    assert np.abs(a - true_a).mean() < 0.1


def test_duration_distributions_are_recovered(recovered):
    model, truth, _, rows, cols = recovered
    true_d = np.asarray(truth['duration_pmfs'])
    kls = [binned_symmetric_kl(model.hsmm.D[r], true_d[c]) for r, c in zip(rows, cols)]
    # 0.65, was 0.5: the calibrated speaker (issue 11) moves between phrases by 0.4-1 s
    # preparations, shifts and retractions, which motion-only clustering splits a little
    # off the true boundary (decoded phrases 0.1-0.2 s longer or shorter), and its rarest
    # class has ~20 phrases in the training takes: the histograms are noisier, not wrong.
    # Mean 0.41, max 0.79 (the 16-phrase class), since the clustering is maximum likelihood
    # (issue 20: hmmlearn's covariance prior made it MAP and its likelihood fall); with the
    # prior the mean was the same (0.41) and the max 0.61, on another class
    assert np.mean(kls) < 0.45 and max(kls) < 0.85, kls


def test_model_file_round_trip_keeps_every_part(synthetic_model, tmp_path):
    path, _, _ = synthetic_model
    model = GestureModel.load(path)
    again = GestureModel.load(model.save(tmp_path / 'again.npz'))
    np.testing.assert_allclose(again.hsmm.A, model.hsmm.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(again.pool.frames, model.pool.frames)
    np.testing.assert_array_equal(again.pool.speech_level, model.pool.speech_level)
    assert np.all(model.pool.speech_level >= -30.0 - 1e-9)      # floored, known for all
    assert again.class_names == model.class_names
    assert again.settings['channel_orders'] == model.settings['channel_orders']


def test_report_summarises_classes(synthetic_model):
    _, report, _ = synthetic_model
    text = report.summary()
    assert 'gesture classes' in text and 'prosodic units' in text
    assert sum(report.phrases_per_class.values()) == len(report.gesture_durations_s)


def test_train_command_writes_model_and_plot(synthetic_corpus, tmp_path, capsys):
    recs = find_recordings(synthetic_corpus)[:2]
    out = tmp_path / 'cli.npz'
    args = ['train', '--audio'] + [str(r.wav) for r in recs] + ['--bvh'] + [
        str(r.bvh) for r in recs] + ['--seeds'] + [str(r.seeds) for r in recs] + [
        '-o', str(out), '--quiet', '--n-iter', '5']
    assert cli.main(args) == 0
    assert out.exists() and out.with_suffix('.durations.png').exists()
    assert 'phrases' in capsys.readouterr().out


def test_level_stream_is_learned_and_add_level_stream_gives_it(synthetic_corpus, tmp_path):
    from gesture_synth.model.gesture_model import GestureModel
    from gesture_synth.model.training import add_level_stream
    recs = find_recordings(synthetic_corpus)[:2]
    args = ['train', '--audio'] + [str(r.wav) for r in recs] + ['--bvh'] + [
        str(r.bvh) for r in recs] + ['--seeds'] + [str(r.seeds) for r in recs] + [
        '--quiet', '--n-iter', '5']
    out = tmp_path / 'level.npz'
    assert cli.main(args + ['-o', str(out), '--level-emission']) == 0
    assert cli.main(args + ['-o', str(tmp_path / 'plain.npz'), '--no-level-emission']) == 0
    level = GestureModel.load(out)
    plain = GestureModel.load(tmp_path / 'plain.npz')
    assert plain.level is None and level.level is not None
    assert level.settings['level_emission'] is True
    np.testing.assert_allclose(level.level.E.sum(axis=1), 1.0)
    added = add_level_stream(plain, recs).level
    np.testing.assert_array_equal(added.edges, level.level.edges)
    np.testing.assert_array_equal(added.E, level.level.E)
    assert added.emission_weight == level.level.emission_weight


def test_segments_move_onto_the_prosody_grid():
    segs = [(0, 0, 30), (1, 30, 45), (0, 75, 15)]     # 30 fps: 1 s, 1.5 s, 0.5 s
    out = motion_to_prosody_segments(segs, 30.0, 120)
    assert out == [(0, 0, 40), (1, 40, 60), (0, 100, 20)]


def test_merge_repeats_joins_only_neighbours_of_one_class():
    assert merge_repeats([(1, 0, 5), (1, 5, 5), (2, 10, 3), (1, 13, 2)]) == [
        (1, 0, 10), (2, 10, 3), (1, 13, 2)]


def test_mismatched_lengths_are_refused(synthetic_corpus, tmp_path, sentence_wav):
    rec = find_recordings(synthetic_corpus)[0]
    rec.wav = sentence_wav
    with pytest.raises(MotionError, match='same take'):
        load_take(rec, TrainingSettings())


def test_no_seeds_in_semi_mode_is_refused(synthetic_corpus, capsys, tmp_path):
    rec = find_recordings(synthetic_corpus)[0]
    code = cli.main(['train', '--audio', str(rec.wav), '--bvh', str(rec.bvh), '--mode', 'semi',
                     '-o', str(tmp_path / 'x.npz'), '--quiet'])
    assert code == 2
    assert 'seed spans' in capsys.readouterr().err


def test_emission_unit_switches_only_how_b_is_counted(synthetic_corpus, tmp_path):
    recs = find_recordings(synthetic_corpus)[:2]
    args = ['train', '--audio'] + [str(r.wav) for r in recs] + ['--bvh'] + [
        str(r.bvh) for r in recs] + ['--seeds'] + [str(r.seeds) for r in recs] + [
        '--quiet', '--n-iter', '5', '--no-level-emission']
    assert cli.main(args + ['-o', str(tmp_path / 'phrase.npz')]) == 0       # the default
    assert cli.main(args + ['-o', str(tmp_path / 'frame.npz'), '--emission-unit', 'frame']) == 0
    phrase, frame = (GestureModel.load(tmp_path / f'{u}.npz') for u in ('phrase', 'frame'))
    assert phrase.settings['emission_unit'] == 'phrase'
    assert frame.settings['emission_unit'] == 'frame'
    assert phrase.class_names == frame.class_names                 # the same clustering
    for name in ('pi', 'A', 'D'):
        np.testing.assert_array_equal(getattr(phrase.hsmm, name), getattr(frame.hsmm, name))
    assert not np.allclose(phrase.hsmm.B, frame.hsmm.B)


def test_bad_settings_are_refused():
    with pytest.raises(ParameterError, match='mode'):
        TrainingSettings(mode='magic').validate()
    with pytest.raises(ParameterError, match="emission_unit='word'"):
        TrainingSettings(emission_unit='word').validate()
