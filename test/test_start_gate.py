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

"""The start gate of a speech source, without ROS: subscribers wanted, timeout, reason."""

import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.synthesis.start_gate import parse_wanted, StartGate


def test_entries_name_topics_and_counts():
    want = {'audio': 1, 'prosody_labels': 2}
    assert parse_wanted(['audio', 'prosody_labels>=2', ' ']) == want
    for bad in ('audio>=0', 'audio>=two', 'audio>=-1'):
        with pytest.raises(ParameterError, match='topic>=N'):
            parse_wanted([bad])


def test_it_opens_when_every_topic_has_its_subscribers_and_stays_open():
    gate = StartGate({'audio': 1, 'gesture_trajectory': 2}, 60.0, 100.0)
    assert not gate.check({'audio': 1, 'gesture_trajectory': 1}, 101.0).open
    assert gate.missing({'audio': 1}) == {'gesture_trajectory': (0, 2)}
    state = gate.check({'audio': 1, 'gesture_trajectory': 2}, 102.0)
    assert state.open and state.reason == '' and gate.opened_s == 102.0
    assert gate.check({}, 103.0).open                    # a subscriber that leaves: still open


def test_a_timeout_opens_it_with_one_line_naming_what_is_missing():
    gate = StartGate({'audio': 1, 'prosody_labels': 1}, 5.0, 0.0)
    assert not gate.check({'audio': 1}, 4.9).open
    state = gate.check({'audio': 1}, 5.0)
    assert state.open and '\n' not in state.reason
    assert 'prosody_labels has 0 of 1' in state.reason and 'audio has' not in state.reason
    assert 'wait_timeout_s=5' in state.reason


def test_no_wait_and_a_bad_timeout():
    assert StartGate({'audio': 3}, 0.0, 0.0).check({}, 0.0).open
    assert StartGate({}, 10.0, 0.0).check({}, 0.0).open
    with pytest.raises(ParameterError, match='wait_timeout_s'):
        StartGate({}, -1.0, 0.0)


def test_the_timeout_runs_from_the_last_new_subscriber():
    # a chain coming up one node after another (a cold start under load) is still coming
    gate = StartGate({'audio': 1, 'prosody_labels': 1, 'gesture_trajectory': 1}, 60.0, 0.0)
    assert not gate.check({}, 0.5).open
    assert not gate.check({'audio': 1}, 40.0).open
    assert not gate.check({'audio': 1}, 99.0).open                  # 59 s since audio came
    assert not gate.check({'audio': 1, 'prosody_labels': 1}, 99.5).open
    state = gate.check({'audio': 1, 'prosody_labels': 1, 'gesture_trajectory': 1}, 150.0)
    assert state.open and state.reason == ''                       # the whole chain, 150 s
    # one that comes and goes is no progress: nothing new for 60 s is a stall
    gate = StartGate({'audio': 1, 'prosody_labels': 1}, 60.0, 0.0)
    assert not gate.check({'audio': 1}, 10.0).open
    assert not gate.check({}, 30.0).open
    assert not gate.check({'audio': 1}, 50.0).open
    state = gate.check({'audio': 1}, 70.0)
    assert state.open and 'without a new subscriber' in state.reason
    assert 'prosody_labels has 0 of 1' in state.reason
