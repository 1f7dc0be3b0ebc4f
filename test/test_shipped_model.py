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

"""The shipped model moves like the real speaker whose statistics ship beside it.

The model is trained on the synthetic speaker only; here it speaks espeak-ng voices it never
heard, with pauses between the sentences, and its motion is scored by
:mod:`gesture_synth.evaluation.follow` against the committed real-speaker statistics
(``gesture_synth/data/speaker_stats_zeggs.yaml``, measured with ``measure-speaker``).
"""

import numpy as np
import pytest
import soundfile

from gesture_synth.evaluation.follow import evaluate_follow
from gesture_synth.corpus.speaker_stats import load_stats
from gesture_synth.synthesis.synthesizer import Synthesizer

from conftest import espeak, speech_with_pauses


@pytest.fixture(scope='module')
def shipped():
    """Return the synthesizer of the shipped model."""
    return Synthesizer.load(None)


@pytest.mark.parametrize('voice', ['de', 'en-gb', 'en-us', 'fr'])
def test_shipped_model_moves_like_the_real_speaker(shipped, voice, tmp_path):
    real = load_stats()
    y, sr = speech_with_pauses(tmp_path, voice)
    got = evaluate_follow(y, sr, shipped.plan(y, sr).trajectory.positions, shipped.fps)
    ranges = [got[f'joint_range_4s_deg_{j}'] for j in range(4)]
    print(voice, {k: round(v, 3) for k, v in got.items()
                  if k in ('intensity_logke_r', 'pause_ke_ratio', 'still_fraction_speaking',
                           'mean_joint_speed_deg_s')}, 'ranges', np.round(ranges, 1))
    assert got['still_fraction_speaking'] <= 0.15
    assert got['pause_ke_ratio'] <= 0.35
    assert 0.5 <= got['mean_joint_speed_deg_s'] / real['speed']['mean_deg_s'] <= 1.5
    assert np.all(np.array(ranges) >= 0.5 * np.array(real['ranges']['median_deg']))
    assert got['intensity_logke_r'] >= 0.25


def test_a_quarter_second_yes_gets_a_gesture(shipped, tmp_path):
    y, sr = soundfile.read(str(espeak(tmp_path / 'yes.wav', 'Yes', speed=320)))
    assert len(y) / sr < 0.3
    plan = shipped.plan(y, sr)
    assert abs(len(plan.trajectory) - len(y) / sr * shipped.fps) <= 1     # as long as it
    assert np.all(np.isfinite(plan.trajectory.positions))
