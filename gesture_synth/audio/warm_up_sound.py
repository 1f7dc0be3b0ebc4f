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

"""The sound every warm-up plays: speech-like enough that every kernel of the chain runs.

A process loads its compiled numba code at each kernel's first call; the nodes, the
``warm-up`` command and the live chain run this sound through the core before any real
speech, so that loading falls before the speech, not on its first frames.
"""

import numpy as np

from gesture_synth.timing import WORKING_SR


def warm_up_sound(seconds: float = 2.0) -> np.ndarray:
    """Return a voiced, syllable-paced tone with a pause at the end [shape=(n,), working rate].

    150 Hz with five harmonics, amplitude-modulated at 4 Hz (a syllable rate) over the
    first three quarters, then quiet noise: it has pitch, intensity peaks and a pause, so
    that the voiced and the unvoiced paths of every kernel run (quiet noise alone left the
    voiced ones to the first real chunk).
    """
    n = int(seconds * WORKING_SR)
    t = np.arange(n) / WORKING_SR
    voiced = sum(np.sin(2 * np.pi * 150.0 * k * t) / k for k in range(1, 6))
    syllables = 0.5 * (1.0 - np.cos(2 * np.pi * 4.0 * t))
    x = 0.2 * voiced * syllables * (t < 0.75 * seconds)
    return x + 0.001 * np.random.default_rng(0).standard_normal(n)
