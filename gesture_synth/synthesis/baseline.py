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


"""The paper's baseline synthesis (§6.1): random phrases joined by joint continuity alone.

It ignores gesture durations, transition statistics and prosody: at each step a few random
phrases of any class are drawn from the pool and the one that continues the previous pose
best is played at its own recorded length, until the speech is covered.
"""

import numpy as np

from gesture_synth.synthesis.animation import TrajectoryBuilder
from gesture_synth.model.pool import GesturePool
from gesture_synth.motion.trajectory import join_trajectories
from gesture_synth.synthesis.unit_selection import continuity_cost


def baseline_trajectory(pool: GesturePool, duration_s: float, *, fps: float,
                        rng: np.random.Generator, n_draws: int = 8,
                        builder: TrajectoryBuilder = None) -> tuple:
    """Synthesize ``duration_s`` seconds of baseline motion.

    Parameters
    ----------
    pool : GesturePool
    duration_s : float
        Length of the speech to cover [s].
    fps : float
        Output sample rate [samples/s].
    rng : np.random.Generator
        Source of the random phrase draws.
    n_draws : int
        Random candidates per step; the most continuous one wins.
    builder : TrajectoryBuilder, optional
        Smoothing and bounds to apply (a default builder otherwise).

    Returns
    -------
    trajectory : Trajectory
        Samples on [0, duration_s) at ``fps``, labelled with each phrase's class.
    phrases : list of (label, start_s, duration_s)
        The phrases played, in order.
    """
    builder = builder or TrajectoryBuilder(pool.channel_names, fps)
    parts, phrases, t, prev = [], [], 0.0, None
    while t < duration_s - 1e-9:
        draws = rng.choice(len(pool), size=min(n_draws, len(pool)), replace=False)
        if prev is None:
            pick = int(draws[0])
        else:
            gaps = continuity_cost(pool.last_pose[[prev]], pool.first_pose[draws])[0]
            pick = int(draws[int(np.argmin(gaps))])
        length = min(pool.durations_s[pick], duration_s - t)
        frames = pool.phrase(pick)[:max(1, int(round(length * pool.fps)))]
        parts.append(builder.append(frames, t, length, int(pool.labels[pick])))
        phrases.append((int(pool.labels[pick]), t, length))
        t += length
        prev = pick
    return join_trajectories(parts, pool.channel_names), phrases
