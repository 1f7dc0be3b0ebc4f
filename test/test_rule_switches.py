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

"""Each rule beyond the paper is switchable where people run the system; --paper is the paper."""

import numpy as np
import pytest

from gesture_synth import cli
from gesture_synth.audio.io import load_speech
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.model.hsmm import HSMM
from gesture_synth.synthesis import synthesizer as synthesizer_module
from gesture_synth.synthesis.synthesizer import rule_switches, Synthesizer
from gesture_synth.timing import WORKING_SR

#: The paper's system, written out here (not read from the code under test).
PAPER = {'rest_in_pauses': False, 'align_beats': False, 'split_phrases': False,
         'level_share': 0.0, 'emission_weight': 1.0, 'level_stream': False}
RULES = ('rest_in_pauses', 'align_beats', 'split_phrases')


def test_paper_is_every_rule_off_and_w_1_and_a_rule_named_turns_it_back_on():
    assert rule_switches() == {}
    assert rule_switches(paper=True) == PAPER
    assert rule_switches(paper=True, rest_in_pauses=True) == dict(PAPER, rest_in_pauses=True)
    assert rule_switches(align_beats=False) == {'align_beats': False}


def test_an_emission_weight_decodes_with_it_and_leaves_the_model_alone():
    model = GestureModel.load(None)
    fitted = model.hsmm.emission_weight
    synth = Synthesizer(model, emission_weight=1.0)
    assert synth.model.hsmm.emission_weight == 1.0 and model.hsmm.emission_weight == fitted
    np.testing.assert_allclose(synth.model.hsmm.A, model.hsmm.A, atol=1e-12)
    np.testing.assert_allclose(synth.model.hsmm.D, model.hsmm.D, atol=1e-12)


@pytest.fixture
def made(monkeypatch):
    """Record the keyword arguments of every new Synthesizer, and build it as asked."""
    seen = []
    original = Synthesizer.__init__

    def spy(self, model, **kwargs):
        seen.append(kwargs)
        original(self, model, **kwargs)
    monkeypatch.setattr(synthesizer_module.Synthesizer, '__init__', spy)
    return seen


@pytest.mark.parametrize('flags, expected', [
    ([], {}),
    (['--no-rest-in-pauses'], {'rest_in_pauses': False}),
    (['--no-stroke-retiming'], {'align_beats': False}),
    (['--no-unit-split'], {'split_phrases': False}),
    (['--paper'], PAPER),
    (['--paper', '--stroke-retiming'], dict(PAPER, align_beats=True)),
])
def test_synthesize_flags_change_the_synthesizer(sentence_wav, tmp_path, made, flags,
                                                 expected):
    assert cli.main(['synthesize', str(sentence_wav), '--csv', str(tmp_path / 'a.csv'),
                     *flags]) == 0
    assert made == [expected]


def test_say_flags_change_the_synthesizer(sentence_wav, tmp_path, made):
    assert cli.main(['say', '--wav', str(sentence_wav), '--csv', str(tmp_path / 'a.csv'),
                     '--paper', '--rest-in-pauses']) == 0
    assert made == [dict(PAPER, rest_in_pauses=True)]


def test_paper_synthesis_is_the_plain_pipeline(sentence_wav):
    """--paper: eq. 17 at w = 1, one unit per decoded phrase, no rule touches the motion."""
    y = load_speech(sentence_wav, sr=WORKING_SR)[0]
    model = GestureModel.load(None)
    paper = Synthesizer(model, **rule_switches(paper=True))
    plan = paper.plan(y, WORKING_SR)
    assert len(plan.requests) == len(plan.segments)                 # one unit per phrase
    h = model.hsmm                                                  # Λ of the file, w = 1
    by_hand, _ = HSMM(h.pi, h.A, h.B, h.D, emission_weight=1.0).decode(plan.prosody_labels)
    assert [tuple(map(int, s)) for s in plan.segments] == [tuple(map(int, s)) for s in by_hand]
    for rule in RULES:
        assert getattr(paper, rule) is False
