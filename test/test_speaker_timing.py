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

"""Timing like the speaker, measured at training (issue 20, part 3)."""

import numpy as np
import pytest
from scipy.stats import rankdata

from gesture_synth.evaluation.stroke_offsets import offset_summary, stroke_offsets
from gesture_synth.model.speaker_timing import (LEVELS, nearest_offsets, pause_energy,
                                                take_offsets)
from gesture_synth.synthesis.beat_alignment import (align_strokes, motion_beats, OffsetRanks,
                                                    RANK_WINDOW_S, SpeakerOffsets, StrokeAligner)
from gesture_synth.synthesis.pauses import RestFilter

from test_beat_alignment import FPS, intensity_peaks_at, random_take, stream_randomly, strokes_at
from test_pauses import moving, RATE, speech_envelope


def test_nearest_offsets_by_brute_force(rng):
    strokes, peaks = np.sort(rng.uniform(0, 10, 30)), np.sort(rng.uniform(0, 10, 25))
    want = []
    for s in strokes:
        d = min(peaks - s, key=abs)
        if abs(d) <= 0.25:
            want.append(-d)
    np.testing.assert_allclose(nearest_offsets(strokes, peaks), want, rtol=0, atol=1e-12)
    assert len(nearest_offsets(strokes, [])) == 0


def test_a_speaker_who_leads_the_peaks_is_measured_leading():
    peaks = np.arange(0.6, 14.0, 0.7)
    motion = strokes_at(peaks - 0.1, 15.0)                  # every stroke 0.1 s early
    own = take_offsets(motion, FPS, intensity_peaks_at(peaks, 15.0))
    assert len(own) == len(peaks)
    np.testing.assert_allclose(own, -0.1, atol=1.5 / FPS)


def test_pause_energy_of_a_speaker_who_slows_in_pauses(rng):
    env = speech_envelope(rng, [(0.0, 2.0), (3.0, 5.0)], 5.0)
    x = moving(150, rng).positions
    t = np.arange(150) / FPS
    slow = x.copy()
    pause = (t >= 2.1) & (t < 2.9)                     # inside the pause the rest stage sees
    slow[pause] = x[pause][0] + 0.5 * (x[pause] - x[pause][0])
    p_sq, p_n, s_sq, s_n = pause_energy(env, RATE, slow, FPS)
    assert p_n > 0 and s_n > 0
    steps = np.sum(np.diff(x, axis=0) ** 2, axis=1)
    # halved steps in the pause: a quarter of the energy of the same steps in full
    assert (p_sq / p_n) / (s_sq / s_n) < 0.5 * (steps.max() / steps.min())


def uniform_levels(width=0.25):
    """Return levels and quantiles uniform on ±width."""
    return LEVELS, np.linspace(-width, width, len(LEVELS))


def test_a_stroke_is_ranked_among_the_planned_offsets_before_it(rng):
    # scipy's average ranks of each prefix are the reference: (rank - 1/2) / n
    levels, speaker = uniform_levels()
    ranks = OffsetRanks(SpeakerOffsets(levels, speaker))
    planned = np.round(rng.uniform(-0.25, 0.25, 40), 2)          # with ties
    got = [ranks.rank(float(i), o) for i, o in enumerate(planned)]
    want = [(rankdata(planned[:i + 1])[-1] - 0.5) / (i + 1) for i in range(len(planned))]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    first = OffsetRanks(SpeakerOffsets(levels, speaker)).aim([(1.0, 1.2)])
    assert first == [(pytest.approx(1.0 + np.median(speaker)), 1.2)]   # alone: the median


def test_planned_strokes_all_late_still_take_the_speakers_offsets(rng):
    levels = LEVELS
    speaker = np.quantile(rng.normal(-0.05, 0.05, 20000), levels)
    peaks = np.arange(200) * 0.5
    pairs = [(p, p + o) for p, o in zip(peaks, rng.uniform(0.0, 0.25, len(peaks)))]
    aimed = np.array([s - p for (s, _), p in zip(
        OffsetRanks(SpeakerOffsets(levels, speaker)).aim(pairs), peaks)])
    assert np.median(aimed) == pytest.approx(-0.05, abs=0.01)
    assert np.percentile(aimed, 75) - np.percentile(aimed, 25) == pytest.approx(
        np.interp(0.75, levels, speaker) - np.interp(0.25, levels, speaker), rel=0.15)


def test_the_ranks_forget_what_lies_beyond_their_window():
    ranks = OffsetRanks(SpeakerOffsets(*uniform_levels()))
    for t in np.arange(0.0, 3 * RANK_WINDOW_S, 0.5):
        ranks.rank(float(t), 0.0)
    assert ranks.history[-1][0] - ranks.history[0][0] <= RANK_WINDOW_S
    assert len(ranks.history) == int(RANK_WINDOW_S / 0.5) + 1


def test_a_speaker_who_always_leads_gets_every_stroke_before_its_peak():
    levels, _ = uniform_levels()
    lead = SpeakerOffsets(levels, np.full(len(levels), -0.1))
    speech = [0.6, 1.4, 2.3, 3.1]
    planned = strokes_at([0.7, 1.5, 2.2, 3.2], 4.0)
    aligned = align_strokes(planned, FPS, intensity_peaks_at(speech, 4.0), offsets=lead)
    np.testing.assert_allclose(motion_beats(aligned, FPS), np.array(speech) - 0.1,
                               atol=1.5 / FPS)
    assert lead.max_lead_s == pytest.approx(0.1)


def test_retimed_strokes_take_the_speakers_median_and_spread(rng):
    # independent scorer (evaluation.stroke_offsets, scipy peaks on the audio's level) on
    # strokes retimed towards a speaker of median lead 0.08 s and IQR 0.1 s
    levels = LEVELS
    speaker = np.quantile(rng.normal(-0.08, 0.074, 20000), levels)
    speaker[[0, -1]] = np.clip(speaker[[0, -1]], -0.25, 0.25)
    offsets = SpeakerOffsets(levels, speaker)
    sr = 16000
    syll = np.arange(0.5, 59.0, 0.55) + rng.uniform(-0.05, 0.05, 107)
    strokes = syll + rng.uniform(-0.25, 0.25, len(syll))
    t = np.arange(int(60 * sr)) / sr
    audio = sum(np.exp(-0.5 * ((t - c) / 0.04) ** 2) for c in syll) * np.sin(2 * np.pi * 200 * t)
    ti = (np.arange(int(60 / 0.025)) + 0.5) * 0.025
    intensity = np.log(1e-4 + sum(np.exp(-0.5 * ((ti - c) / 0.04) ** 2) for c in syll))
    planned = strokes_at(np.sort(strokes), 60.0)
    aligned = align_strokes(planned, FPS, intensity, offsets=offsets)
    got = offset_summary(stroke_offsets(audio, sr, aligned[:, :3].reshape(-1, 1, 3), FPS))
    assert got['median_s'] == pytest.approx(-0.08, abs=0.04)
    assert 0.05 <= got['iqr_s'] <= 0.15


@pytest.mark.parametrize('seed', [0, 1])
def test_streamed_alignment_with_speaker_offsets_equals_the_whole_signal(seed):
    rng = np.random.default_rng(seed)
    t, x, intensity = random_take(rng, 20.0)
    offsets = SpeakerOffsets(LEVELS, np.linspace(-0.2, 0.1, len(LEVELS)))
    want = align_strokes(x, FPS, intensity, offsets=offsets)
    parts = stream_randomly(StrokeAligner(FPS, offsets=offsets), t, x, intensity, rng)
    np.testing.assert_array_equal(np.concatenate([p.positions for p in parts]), want)


def test_a_pause_keeps_the_speakers_share_of_the_energy(rng):
    steps = np.diff(moving(301, rng).positions, axis=0)
    plan = np.concatenate([np.zeros((1, 12)), np.cumsum(steps, axis=0)])
    gate = np.ones(301)
    gate[100:160] = gate[220:280] = 0.0
    out = RestFilter(FPS, pause_energy=0.2).apply(plan, gate)
    sq = np.sum(np.diff(out, axis=0) ** 2, axis=1)
    paused, speaking = gate[1:] == 0.0, gate[1:] >= 1.0
    assert np.mean(sq[paused]) / np.mean(sq[speaking]) == pytest.approx(0.2, rel=0.15)


def test_a_plan_calmer_than_the_speaker_plays_as_planned_in_a_pause(rng):
    steps = np.diff(moving(201, rng).positions, axis=0)
    steps[99:159] *= 0.2                      # 0.04 of the energy: below the speaker's 0.2
    plan = np.concatenate([np.zeros((1, 12)), np.cumsum(steps, axis=0)])
    gate = np.ones(201)
    gate[100:160] = 0.0
    out = RestFilter(FPS, pause_energy=0.2).apply(plan, gate)
    np.testing.assert_allclose(np.diff(out, axis=0)[100:159], steps[100:159], rtol=1e-9,
                               atol=1e-12)


def test_a_trained_model_carries_the_speakers_timing(synthetic_model, tmp_path):
    from gesture_synth.model.gesture_model import GestureModel
    from gesture_synth.synthesis.synthesizer import Synthesizer
    path, _, _ = synthetic_model
    model = GestureModel.load(path)
    timing = model.timing
    assert 0.0 <= float(timing['pause_ke_ratio']) < 1.0
    assert len(timing['offset_quantiles']) == len(LEVELS)
    assert np.all(np.diff(timing['offset_quantiles']) >= 0)
    again = GestureModel.load(model.save(tmp_path / 'again.npz'))
    np.testing.assert_array_equal(again.timing['offset_quantiles'],
                                  timing['offset_quantiles'])
    synth = Synthesizer(again)
    assert synth.pause_energy == pytest.approx(float(timing['pause_ke_ratio']))
    assert len(synth.stroke_offsets.offsets) == len(LEVELS)


def test_a_model_without_timing_runs_the_rules_as_they_were(synthetic_model):
    from gesture_synth.model.gesture_model import GestureModel
    from gesture_synth.synthesis.synthesizer import Synthesizer
    model = GestureModel.load(synthetic_model[0])
    model.timing = {}
    synth = Synthesizer(model)
    assert synth.pause_energy is None and len(synth.stroke_offsets.offsets) == 0
    assert synth.stroke_offsets.at(1.0, 0.3) == 1.0
