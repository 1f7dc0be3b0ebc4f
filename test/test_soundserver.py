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

"""The recorder's clock on virtual arrivals: a sink clock off the wall clock's is followed."""

import numpy as np
import pytest

from soundserver import _lower_envelope, SINK_RATE


@pytest.mark.parametrize('ppm', [0.0, 170.0, -120.0])
def test_the_lower_envelope_follows_a_sink_clock_off_the_wall_clocks(ppm):
    rng = np.random.default_rng(int(ppm) + 500)
    ends = np.cumsum(rng.integers(100, 400, 20000)).astype(float)    # samples so far
    truth = 1000.0 + ends / SINK_RATE * (1.0 - 1e-6 * ppm)           # when each block exists
    late = rng.exponential(5e-4, len(ends)) + np.where(rng.random(len(ends)) < 0.01,
                                                       rng.uniform(0.01, 0.2, len(ends)), 0.0)
    envelope = _lower_envelope(ends, truth + late - ends / SINK_RATE)
    got = np.interp(ends, *envelope) + ends / SINK_RATE
    inner = slice(len(ends) // 50, -len(ends) // 50)                 # (the ends: one block)
    assert np.abs(got - truth)[inner].max() < 2e-4                   # within 0.2 ms throughout
    one_value = np.min(truth + late - ends / SINK_RATE) + ends / SINK_RATE
    if ppm:                                                          # what one value gave
        assert np.abs(one_value - truth).max() > 1e-3


def test_a_recording_that_lost_samples_is_placed_again_after_the_loss():
    rng = np.random.default_rng(7)
    ends = np.cumsum(rng.integers(100, 400, 20000)).astype(float)
    truth = 1000.0 + ends / SINK_RATE
    loss = ends > ends[len(ends) // 2]
    truth[loss] += 0.6                                               # 0.6 s of samples lost
    late = rng.exponential(5e-4, len(ends))
    envelope = _lower_envelope(ends, truth + late - ends / SINK_RATE)
    got = np.interp(ends, *envelope) + ends / SINK_RATE
    near = np.abs(ends - ends[len(ends) // 2]) < 2 * 2.0 * SINK_RATE  # the windows around it
    inner = np.zeros(len(ends), bool)
    inner[len(ends) // 50:-len(ends) // 50] = True
    assert np.abs(got - truth)[inner & ~near].max() < 2e-4
