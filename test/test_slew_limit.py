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

"""The slew limit's numba kernel against the numpy loop it replaced (the reference)."""

import numpy as np
import pytest

from gesture_synth.motion.trajectory import slew_limit


def reference_slew_limit(frames, max_step, prev=None):
    """Return slew_limit by the numpy loop it was before its kernel (one np.clip a sample)."""
    out = np.empty_like(np.asarray(frames, dtype=float))
    if len(out) == 0:
        return out
    prev = frames[0] if prev is None else prev
    for k in range(len(out)):
        prev = prev + np.clip(frames[k] - prev, -max_step, max_step)
        out[k] = prev
    return out


@pytest.mark.parametrize('n, c', [(1, 1), (2, 3), (50, 12), (200, 5)])
def test_kernel_is_bit_identical_to_the_numpy_loop(rng, n, c):
    frames = np.cumsum(rng.normal(scale=0.3, size=(n, c)), axis=0)
    frames[rng.random((n, c)) < 0.05] = 0.0
    step = rng.uniform(0.0, 0.4, c)
    step[0] = 0.0                   # a channel that may not move at all
    for prev in (None, rng.normal(size=c), np.zeros(c), -np.zeros(c)):
        np.testing.assert_array_equal(slew_limit(frames, step, prev),
                                      reference_slew_limit(frames, step, prev))


def test_scalar_step_and_nan_follow_the_reference(rng):
    frames = rng.normal(size=(30, 4))
    frames[7, 2] = np.nan
    np.testing.assert_array_equal(slew_limit(frames, 0.1), reference_slew_limit(frames, 0.1))
    np.testing.assert_array_equal(slew_limit(frames, 0.1, np.ones(4)),
                                  reference_slew_limit(frames, 0.1, np.ones(4)))


def test_signed_zeros_are_kept(rng):
    frames = np.array([[0.0, -0.0], [-0.0, 0.0], [0.0, 0.0]])
    for prev in (None, np.array([-0.0, 0.0])):
        got, want = slew_limit(frames, np.zeros(2), prev), reference_slew_limit(
            frames, np.zeros(2), prev)
        np.testing.assert_array_equal(np.signbit(got), np.signbit(want))


def test_empty_input():
    assert slew_limit(np.zeros((0, 3)), np.ones(3)).shape == (0, 3)
