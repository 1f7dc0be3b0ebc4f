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

"""Tests of the synthetic speaker: reproducibility, consistency and the known truth."""

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy import stats
from scipy.io import wavfile

from gesture_synth.corpus import gesture_process, synthetic_speech
from gesture_synth.corpus import synthetic as corpus
from gesture_synth.corpus import speaker_stats
from gesture_synth.corpus.truth import load_truth
from gesture_synth.motion.bvh import read_bvh
from gesture_synth.errors import AudioError, ParameterError
from gesture_synth.motion.labels_io import read_labels_csv, read_textgrid, Span, \
    spans_to_frames, write_textgrid
from gesture_synth.motion.arm import arm_motion
from gesture_synth.timing import D_MAX_FRAMES, HOP_S


@pytest.fixture(scope='module')
def small(tmp_path_factory):
    """Return two corpora of one utterance made with the same seed."""
    a = corpus.make_corpus(tmp_path_factory.mktemp('a'), minutes=0.5, seed=7, progress=False)
    b = corpus.make_corpus(tmp_path_factory.mktemp('b'), minutes=0.5, seed=7, progress=False)
    return a, b


def test_same_seed_identical_bytes(small):
    a, b = small
    names = sorted(p.name for p in a.out_dir.iterdir())
    assert names == sorted(p.name for p in b.out_dir.iterdir())
    assert {'truth.json', 'utt_000.wav', 'utt_000.bvh', 'utt_000.labels.csv',
            'utt_000.seeds.csv'} <= set(names)
    for n in names:
        assert (a.out_dir / n).read_bytes() == (b.out_dir / n).read_bytes(), n


def test_lengths_and_tiling(small):
    info = small[0]
    for u in corpus.load_corpus(info.out_dir):
        sr, x = wavfile.read(u.wav)
        assert sr == 16000 and x.ndim == 1
        dur = len(x) / sr
        assert 30.0 <= dur <= 90.0
        bvh = read_bvh(u.bvh)
        assert bvh.fps == pytest.approx(30.0)
        assert abs(bvh.n_frames / 30.0 - dur) <= 1 / 30.0
        assert bvh.joint('LeftArm').rotation_order == 'ZYX'
        assert arm_motion(bvh).angles.shape == (bvh.n_frames, 4, 3)
        spans = read_labels_csv(u.labels)
        assert spans[0].start_s == 0.0
        assert spans[-1].end_s == pytest.approx(dur, abs=1e-6)
        for s0, s1 in zip(spans, spans[1:]):
            assert s0.end_s == s1.start_s and s0.label != s1.label
        assert set(s.label for s in spans) <= set(gesture_process.CLASS_NAMES)
        assert set(read_labels_csv(u.seeds)) <= set(spans)
        assert np.abs(x).max() < 32767  # speech is not clipped
        assert np.abs(x).max() > 3000  # ... and is there


def test_labels_textgrid_round_trip(small, tmp_path):
    spans = read_labels_csv(corpus.load_corpus(small[0].out_dir)[0].labels)
    write_textgrid(tmp_path / 'u.TextGrid', spans)
    back = read_textgrid(tmp_path / 'u.TextGrid')
    assert [s.label for s in back] == [s.label for s in spans]
    assert_allclose([s[1:] for s in back], [s[1:] for s in spans], rtol=0, atol=1e-9)


def test_truth_file(small):
    truth = load_truth(small[0].out_dir)
    assert truth['class_names'] == gesture_process.CLASS_NAMES
    assert truth['seed'] == 7
    assert_allclose(truth['transmat'], gesture_process.TRANSMAT)
    assert_allclose(np.diag(truth['transmat']), 0.0)
    assert_allclose(truth['transmat'].sum(axis=1), 1.0)
    assert truth['duration_pmfs'].shape == (5, D_MAX_FRAMES)
    assert_allclose(truth['duration_pmfs'].sum(axis=1), 1.0, atol=1e-9)


def test_duration_pmfs_match_gamma():
    pmf = gesture_process.duration_pmfs()
    d = np.arange(1, D_MAX_FRAMES + 1) * HOP_S
    mean = pmf @ d
    for i, (m, k, dmin) in enumerate(zip(gesture_process.DURATION_MEAN_S,
                                         gesture_process.DURATION_SHAPE,
                                         gesture_process.DURATION_MIN_S)):
        law = stats.gamma(k, scale=m / k)  # the continuous law, truncated to the bins kept
        lo, hi = dmin - HOP_S / 2, (D_MAX_FRAMES + 0.5) * HOP_S
        ref = law.expect(lambda x: x, lb=lo, ub=hi, conditional=True)
        assert mean[i] == pytest.approx(ref, rel=2e-3)
    for i, dmin in enumerate(gesture_process.DURATION_MIN_S):
        assert pmf[i, :int(round(dmin / HOP_S)) - 1].sum() == 0.0


def test_chain_statistics_match_truth():
    rng = np.random.default_rng(3)
    phrases = gesture_process.sample_phrases(rng, 40000.0)
    states = np.array([c for c, _ in phrases])
    durs = np.array([d for _, d in phrases])
    counts = np.zeros((5, 5))
    np.add.at(counts, (states[:-1], states[1:]), 1)
    assert np.all(np.diag(counts) == 0)
    assert_allclose(counts / counts.sum(axis=1, keepdims=True), gesture_process.TRANSMAT,
                    atol=0.02)
    pmf = gesture_process.duration_pmfs()
    for c in range(5):
        emp = np.bincount(durs[states == c] - 1, minlength=D_MAX_FRAMES) / np.sum(states == c)
        assert 0.5 * np.abs(emp - pmf[c]).sum() < 0.1  # total variation


@pytest.mark.slow
def test_three_minute_corpus_matches_truth(tmp_path):
    info = corpus.make_corpus(tmp_path, minutes=3, seed=11, progress=False)
    assert info.duration_s >= 180.0
    truth = load_truth(tmp_path)
    names = list(truth['class_names'])
    counts, durs = np.zeros((5, 5)), {c: [] for c in names}
    poses, labels = [], []
    for u in corpus.load_corpus(tmp_path):
        spans = read_labels_csv(u.labels)
        for s0, s1 in zip(spans, spans[1:]):
            counts[names.index(s0.label), names.index(s1.label)] += 1
        for s in spans:
            durs[s.label].append(s.end_s - s.start_s)
        m = arm_motion(read_bvh(u.bvh))
        poses.append(np.rad2deg(m.angles.reshape(len(m), -1)))
        labels.append(spans_to_frames(spans, names, n_frames=len(m), fps=m.fps))
    emp = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
    assert np.abs(emp - truth['transmat']).max() < 0.35  # ~90 phrases: rough agreement
    d = np.arange(1, D_MAX_FRAMES + 1) * HOP_S
    for c in names:
        true_mean = truth['duration_pmfs'][names.index(c)] @ d
        assert np.mean(durs[c]) == pytest.approx(true_mean, rel=0.3), c
    # the class postures of truth.json are the centres the phrases vary around: each
    # phrase draws its own posture (±POSTURE_SPREAD_DEG) and strokes and transitions move
    # the arms away from it, so the nearest class centre is the true class for most frames
    # only (it was > 0.95 when every phrase held its class's posture); chance is ~0.3
    mu = np.array([np.ravel(truth['generator']['postures_deg'][c]) for c in names])
    x, y = np.concatenate(poses), np.concatenate(labels)
    pred = np.argmin(((x[:, None, :] - mu[None]) ** 2).sum(-1), axis=1)
    assert np.mean(pred == y) > 0.6
    seeds = [s for u in corpus.load_corpus(tmp_path) for s in read_labels_csv(u.seeds)]
    assert sorted(set(s.label for s in seeds)) == sorted(names)
    assert len(seeds) == corpus.N_SEEDS_PER_CLASS * len(names)


@pytest.fixture(scope='module')
def calibrated(tmp_path_factory):
    """Return (the speaker statistics of a 1.5-minute corpus, the shipped real ones)."""
    out = tmp_path_factory.mktemp('calibrated')
    corpus.make_corpus(out, minutes=1.5, seed=3, progress=False)
    takes = [speaker_stats.Take.from_files(u.wav, u.bvh) for u in corpus.load_corpus(out)]
    return speaker_stats.measure(takes), speaker_stats.load_stats(), out


def test_motion_statistics_match_the_real_speaker(calibrated):
    """The tolerances of issue 11's 'done when', on the synthetic speaker itself."""
    synth, real, _ = calibrated
    assert synth['speed']['still_fraction_speaking'] <= 0.15
    assert synth['energy']['pause_to_speech_ke'] <= 0.35
    ratio = synth['speed']['mean_deg_s'] / real['speed']['mean_deg_s']
    assert 0.5 <= ratio <= 1.5
    for s, r in zip(synth['ranges']['median_deg'], real['ranges']['median_deg']):
        assert s >= 0.5 * r
    assert synth['energy']['r_intensity_log_ke'] >= 0.25  # motion energy follows the speech
    # strokes: about the real rate (±50 %), near the prosodic peaks, both arms mostly
    rate = synth['strokes']['per_second_speaking'] / real['strokes']['per_second_speaking']
    assert 0.5 <= rate <= 1.5
    assert abs(synth['strokes']['offset_to_prosodic_peak_median_s']) <= 0.1
    assert synth['strokes']['hands']['both'] >= 0.4
    assert min(synth['strokes']['hands'].values()) > 0.0


def test_sentences_have_pauses_where_the_arms_rest(calibrated):
    _, _, out = calibrated
    n_rest = 0
    for u in corpus.load_corpus(out):
        _, y = wavfile.read(u.wav)
        times, speech = speaker_stats.speech_activity(y / 32768.0, 16000)
        rest = speaker_stats.hand_rest_distance(read_bvh(u.bvh))
        spans = read_labels_csv(u.labels)
        for s in spans[1:-1]:
            if s.label != 'rest':
                continue
            quiet = ~speech[(times > s.start_s - 0.1) & (times < s.end_s + 0.03)]
            assert quiet.all(), s  # a pause of at least 0.5 s between two sentences
            if s.end_s - s.start_s < 0.8:
                continue  # too short to come all the way down: partial retraction
            n_rest += 1
            a, mid = int(round(s.start_s * 30)), int(round((s.start_s + s.end_s) / 2 * 30))
            assert rest[mid].max() < min(0.65, rest[a].max()), s  # the arms come down
    assert n_rest >= 3


def test_sentences_carry_several_strokes(calibrated):
    _, _, out = calibrated
    per_sentence = []
    for u in corpus.load_corpus(out):
        spans = read_labels_csv(u.labels)
        m = arm_motion(read_bvh(u.bvh))
        peaks = speaker_stats.stroke_peaks(np.rad2deg(m.angles), m.fps) / m.fps
        start = None
        for s in spans + [Span('rest', spans[-1].end_s, spans[-1].end_s)]:
            if s.label != 'rest' and start is None:
                start = s.start_s
            elif s.label == 'rest' and start is not None:
                if s.start_s - start >= 3.0:
                    per_sentence.append(np.sum((peaks >= start) & (peaks < s.start_s)))
                start = None
    assert len(per_sentence) >= 3 and np.median(per_sentence) >= 3


def test_missing_espeak(monkeypatch, tmp_path):
    monkeypatch.setattr(synthetic_speech.shutil, 'which', lambda name: None)
    with pytest.raises(AudioError, match='espeak-ng is not installed.*apt-get install'):
        corpus.make_corpus(tmp_path, minutes=0.5, seed=0, progress=False)


def test_bad_arguments(tmp_path):
    with pytest.raises(ParameterError, match='minutes=0'):
        corpus.make_corpus(tmp_path, minutes=0, seed=0)
    with pytest.raises(ParameterError, match='seed=-1'):
        corpus.make_corpus(tmp_path, minutes=1, seed=-1)
    with pytest.raises(ParameterError, match='no utt_NNN.wav'):
        corpus.load_corpus(tmp_path)
