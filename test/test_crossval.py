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

"""K-fold cross-validation with chance controls: an evaluation that can say no (issue 10)."""

import json

import numpy as np
import pytest
from scipy import stats

from gesture_synth import cli
from gesture_synth.commands import parse_assignments
from gesture_synth.evaluation.ablations import ABLATION_DRAWS, ABLATIONS, DETERMINISTIC
from gesture_synth.evaluation.crossval import (ALL_METHODS, cross_validate, METHOD_NAMES, METHODS,
                                               plan_folds, ROW_NAMES)
from gesture_synth.errors import ParameterError
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.model.model_file import SHIPPED_MODEL
from gesture_synth.model.training import default_settings, find_recordings, Recording

#: Quick training for the synthetic-corpus run (the defaults are checked elsewhere).
QUICK = {'mode': 'unsupervised', 'gesture_branches': 6, 'n_iter': 3}


@pytest.fixture(scope='module')
def small_corpus(synthetic_corpus, tmp_path_factory):
    """Return a folder with the first two takes of the synthetic speaker (about 2 min)."""
    folder = tmp_path_factory.mktemp('small_corpus')
    for rec in find_recordings(synthetic_corpus)[:2]:
        for f in (rec.wav, rec.bvh):
            (folder / f.name).symlink_to(f)
    return folder


@pytest.fixture(scope='module')
def synthetic_cv(small_corpus):
    """Return a 3-fold cross-validation of the small synthetic corpus."""
    return cross_validate(find_recordings(small_corpus), 3, training_overrides=QUICK,
                          n_shifts=1, progress=False)


def test_one_take_in_three_folds_gives_three_equal_contiguous_blocks():
    folds = plan_folds([69.0], 3)
    assert [(p.start_s, p.end_s) for held, _ in folds for p in held] == [
        (0.0, 23.0), (23.0, 46.0), (46.0, 69.0)]
    held, rest = folds[1]
    assert [(p.start_s, p.end_s) for p in rest] == [(0.0, 23.0), (46.0, 69.0)]


def test_blocks_run_across_recordings_and_skip_short_overhangs():
    folds = plan_folds([30.0, 31.0], 2)                 # blocks of 30.5 s
    held, rest = folds[0]
    assert [(p.source, p.start_s, p.end_s) for p in held] == [(0, 0.0, 30.0)]  # 0.5 s dropped
    assert [(p.source, p.start_s, p.end_s) for p in rest] == [(1, 0.5, 31.0)]
    assert sum(p.duration_s for p in folds[1][0]) == pytest.approx(30.5)


@pytest.mark.parametrize('k, match', [(1, 'at least 2'), (0, 'at least 2'), (2.5, 'integer'),
                                      (7, r'K ≤ 6'), (40, r'K ≤ 6')])
def test_impossible_fold_counts_are_refused(k, match):
    with pytest.raises(ParameterError, match=match):
        plan_folds([68.8], k)


def test_assignments_are_read_as_json_where_they_can_be():
    assert parse_assignments(['emission_weight=1.0', 'align-beats=false', 'mode=semi',
                              'x=None'], '--synth') == {
        'emission_weight': 1.0, 'align_beats': False, 'mode': 'semi', 'x': None}
    with pytest.raises(ParameterError, match='NAME=VALUE'):
        parse_assignments(['emission_weight'], '--training')


def test_default_settings_are_the_train_commands():
    seeded = [Recording('a.wav', 'a.bvh', 'a.seeds.csv')]
    assert default_settings(seeded).mode == 'semi'
    assert default_settings([Recording('a.wav', 'a.bvh')]).mode == 'unsupervised'
    assert default_settings(seeded, mode='unsupervised', n_iter=None).n_iter == 15
    with pytest.raises(ParameterError, match='unknown training setting'):
        default_settings(seeded, emision_weight=1.0)


def test_synthetic_crossval_has_every_control_and_says_yes_or_no(synthetic_cv):
    result = synthetic_cv
    assert result.k == 3 and len(result.folds) == 3
    for fold in result.folds:
        assert set(fold.scores) == set(ALL_METHODS)
        assert fold.n_mismatched == 3 and 1 <= fold.rank <= 4   # reversed + 2 other folds
        for method in ALL_METHODS:
            assert np.isfinite(fold.scores[method]['mean_ke'])
    table = result.table()
    first = table.splitlines()[1]
    assert first.startswith('follows the speech: ') and ('yes' in first or 'no' in first)
    assert f'in {int(np.sum(result.beats_mismatched()))}/3 folds' in first
    head = next(line for line in table.splitlines() if line.startswith('| score |'))
    assert head.count('|') == len(METHODS) + 2
    assert all(METHOD_NAMES[m] in head for m in METHODS)
    assert '| intensity–log KE r |' in table and '| duration KL (§6.3) |' in table
    assert 'Rank of the synthesis' in table
    assert sum(line.startswith('| 2 | ') for line in table.splitlines()) == 4  # per-fold rows
    # the real motion is the real motion: its own duration KL is 0
    assert result.mean_sd('real', 'duration_kl') == (0.0, 0.0)
    assert result.mean_sd('real', 'kinetic_energy_rmse')[0] == 0.0
    print(table)


def test_the_first_line_says_whether_every_ablation_is_beaten_within_speech(synthetic_cv):
    result = synthetic_cv
    ours = {f.index: f.scores['synthesis']['interior_logke_r'] for f in result.folds}
    best = {f.index: max(f.scores[a]['interior_logke_r'] for a in ABLATIONS)
            for f in result.folds}
    yes = all(ours[i] > best[i] for i in ours)              # one seed: the fold is its mean
    first = result.table().splitlines()[0]
    assert first.startswith('beats every ablation within speech, in every fold: '
                            + ('yes' if yes else 'no') + ' — ')
    assert f'in {sum(ours[i] > best[i] for i in ours)}/3 folds' in first
    lines = result.table().splitlines()
    for method in ('synthesis', 'real', 'reversed', 'other_fold') + ABLATIONS:   # one row each
        assert sum(line.startswith(f'| {ROW_NAMES[method]} |') for line in lines) == 1
    # pooled: each fold's interior series z-scored by scipy, joined, correlated

    def pooled(key):
        x = np.concatenate([stats.zscore(f.interior[key][0]) for f in result.folds])
        y = np.concatenate([stats.zscore(f.interior[key][1]) for f in result.folds])
        return stats.pearsonr(x, y)[0]
    for method in ('synthesis', 'real'):
        assert result.pooled_interior(method)[0] == pytest.approx(pooled(method))
    # a random ablation: the mean over its draws, each pooled alone
    draws = [f'gated_clips@{d}' for d in range(ABLATION_DRAWS)]
    assert result.pooled_interior('gated_clips')[0] == pytest.approx(
        np.mean([pooled(d) for d in draws]))


def test_random_ablations_are_the_mean_of_their_draws(synthetic_cv):
    for fold in synthetic_cv.folds:
        for name in ABLATIONS:
            n = 1 if name in DETERMINISTIC else ABLATION_DRAWS
            keys = sorted(k for k in fold.interior if k.startswith(name + '@'))
            assert keys == [f'{name}@{d}' for d in range(n)]
        series = {tuple(fold.interior[f'gated_clips@{d}'][1]) for d in range(ABLATION_DRAWS)}
        assert len(series) == ABLATION_DRAWS                       # each draw another motion


def test_ablation_draws_must_be_a_whole_number(small_corpus):
    with pytest.raises(ParameterError, match='ablation_draws 0'):
        cross_validate(find_recordings(small_corpus), 2, ablation_draws=0, progress=False)


def test_training_seeds_train_every_fold_again_and_report_the_spread(small_corpus):
    recs = find_recordings(small_corpus)
    # one draw per ablation: the draws are test_random_ablations_are_the_mean_of_their_draws'
    two = cross_validate(recs, 2, training_overrides=QUICK, n_shifts=1, progress=False,
                         training_seeds=2, ablation_draws=1)
    one = cross_validate(recs, 2, training_overrides=QUICK, n_shifts=1, progress=False,
                         ablation_draws=1)
    assert two.n_seeds == 2 and sorted((f.index, f.training_seed) for f in two.folds) == [
        (0, 0), (0, 1), (1, 0), (1, 1)]
    # seed 0 is the single-seed run, score for score; the real motion does not depend on it
    for f in one.folds:
        twin = next(g for g in two.folds if (g.index, g.training_seed) == (f.index, 0))
        assert twin.scores['synthesis'] == f.scores['synthesis']
    real = two.fold_values('real', 'mean_ke')
    np.testing.assert_array_equal(real[:, 0], real[:, 1])
    assert two.mean_sd('real', 'mean_ke') == pytest.approx(one.mean_sd('real', 'mean_ke'))
    synth = two.fold_values('synthesis', 'mean_ke')
    assert synth.shape == (2, 2) and not np.array_equal(synth[:, 0], synth[:, 1])
    for i, (m, sd) in enumerate(two.fold_mean_sd('synthesis', 'mean_ke')):     # by hand
        assert m == pytest.approx(np.mean(synth[i])) and sd == pytest.approx(np.std(synth[i],
                                                                                    ddof=1))
    table = two.table()
    assert '/4 fold trainings (2 folds × 2 training seeds)' in table.splitlines()[1]
    assert 'mean ± sd over 2 training seeds' in table
    assert all('±' in line for line in table.splitlines() if line.startswith('| 1 | '))


def test_live_timing_is_scored_beside_the_same_controls(small_corpus):
    recs, model = find_recordings(small_corpus), GestureModel.load(SHIPPED_MODEL)
    live = cross_validate(recs, 2, model=model, n_shifts=1, progress=False, timing='live',
                          ablation_draws=1)
    whole = cross_validate(recs, 2, model=model, n_shifts=1, progress=False, ablation_draws=1)
    for f, g in zip(live.folds, whole.folds):
        assert f.n_mismatched == g.n_mismatched == 2
        assert np.isfinite(f.scores['synthesis']['intensity_logke_r'])
        assert f.scores['real'] == g.scores['real']                  # the same controls
        assert f.scores['synthesis'] != g.scores['synthesis']        # another timing
    with pytest.raises(ParameterError, match='timing'):
        cross_validate(recs, 2, model=model, timing='offline')


def test_evaluate_folds_command_writes_table_png_and_report(small_corpus, tmp_path, capsys):
    out = tmp_path / 'out'
    # -m: synthesize every fold with the shipped model (fast: no training)
    assert cli.main(['evaluate', '--folds', '2', str(small_corpus), '-m', str(SHIPPED_MODEL),
                     '-o', str(out), '--shifts', '1', '--synth', 'amplitude=0.9',
                     '--ablation-draws', '2']) == 0
    assert 'follows the speech: ' in capsys.readouterr().out
    text = (out / 'crossval.md').read_text()
    assert text.splitlines()[2].startswith('beats every ablation within speech')
    assert text.splitlines()[3].startswith('follows the speech: ')
    assert (out / 'crossval.png').exists()
    saved = json.loads((out / 'crossval.json').read_text())
    assert saved['k'] == 2 and len(saved['folds']) == 2 and saved['ablation_draws'] == 2
    assert 'the mean of 2 draws per fold training' in text
    assert set(saved['folds'][0]['scores']) == set(ALL_METHODS)
    assert saved['beats_every_ablation'] in (True, False)
    assert 'crossval.png' in (out / 'report.md').read_text()


@pytest.mark.parametrize('argv, match', [
    (['--folds', '1'], 'at least 2'),
    (['--folds', '20'], 'K ≤ 13'),
    (['--training', 'n_iter=3'], 'only apply with --folds'),
    (['--training-seeds', '2'], 'only apply with --folds'),
    (['--ablation-draws', '2'], 'only apply with --folds'),
    (['--folds', '2', '--training-seeds', '0'], 'whole number of models'),
    (['--folds', '2', '--training-seeds', '2', '-m', str(SHIPPED_MODEL)], 'drop one'),
    (['--folds', '2', '--training', 'n_iters=3'], 'unknown training setting'),
    (['--folds', '2', '--synth', 'no_such_option=1', '-m', str(SHIPPED_MODEL)],
     'Synthesizer refuses'),
])
def test_bad_crossval_input_gives_one_line_errors(small_corpus, tmp_path, capsys, argv, match):
    assert cli.main(['evaluate', str(small_corpus), '-o', str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'Traceback' not in err
    assert match in err


@pytest.mark.slow
def test_zeggs_synthesis_follows_the_speech_better_than_reversed_audio(zeggs, tmp_path):
    """One 3-fold run on the real take (train's default settings; temporary files only)."""
    folder = tmp_path / 'zeggs'
    folder.mkdir()
    (folder / 'take.wav').symlink_to(zeggs['wav'])
    (folder / 'take.bvh').symlink_to(zeggs['bvh'])
    result = cross_validate(find_recordings(folder), 3, n_shifts=1, workdir=tmp_path,
                            progress=False, ablation_draws=1)
    print(result.table())
    assert len(result.folds) == 3
    ours = result.mean_sd('synthesis', 'intensity_logke_r')[0]
    reversed_audio = result.mean_sd('reversed', 'intensity_logke_r')[0]
    assert ours > reversed_audio
