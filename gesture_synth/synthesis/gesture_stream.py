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

"""The live timing's output as messages: motion chunks joined, phrases each once (no ROS).

decoder_node and gesture_pipeline publish the motion of a stream in chunks, as the live
decoder commits it, and the phrases it has committed. :class:`ChunkJoiner` places each chunk
on the wall clock and, when it starts within :data:`JOIN_S` after the last one ended, begins
it with that one's last point, so that the player sees no gap between them.
:class:`PhraseLog` picks, from the window of recent phrases the decoder hands out, those not
yet out, and says what each is (its class, state, start and duration from the stream start).
Kept out of the nodes so that it is tested without rclpy.
"""

from typing import List

import numpy as np

from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.timing import frames_to_seconds

#: A trajectory chunk starting within this of the previous one's end is joined to it [s].
JOIN_S = 0.2


class ChunkJoiner:
    """Places motion chunks on the wall clock, each joined to the last when it follows it."""

    def __init__(self, join_s: float = JOIN_S):
        self.join_s = float(join_s)
        self._last = None                   # (absolute time [s], pose) of the last chunk's end

    def join(self, traj: Trajectory, stamp_s: float) -> tuple:
        """Return (start [s], the chunk with times from it) for a chunk whose time 0 is stamp_s.

        A chunk that starts later than the last one ended, by at most ``join_s``, begins with
        that one's last point (and so at its time). ``traj`` must hold a point.
        """
        times, pos = traj.times + stamp_s, traj.positions
        if self._last is not None and 0.0 < times[0] - self._last[0] <= self.join_s:
            times = np.concatenate([[self._last[0]], times])
            pos = np.concatenate([self._last[1][None, :], pos])
        self._last = (float(times[-1]), pos[-1].copy())
        return float(times[0]), Trajectory(traj.joint_names, times - times[0], pos)


class PhraseLog:
    """The committed phrases out so far (by their first frame), and what each new one is.

    Parameters
    ----------
    class_names : sequence of str
        The model's gesture class names, by state (a state beyond them is named by its
        number).
    """

    def __init__(self, class_names):
        self.class_names = list(class_names)
        self.next_frame = 0                 # phrases starting before this frame are out
        self.count = 0                      # phrases out

    def restart(self, frame: int = 0) -> None:
        """Start a new segment at ``frame``: phrases from it on are new."""
        self.next_frame = int(frame)

    def new(self, segments, offset_frames: int = 0) -> List[dict]:
        """Return the phrases of ``segments`` not yet out, in order, and count them out.

        ``segments`` are ``(state, start_frame, n_frames)`` with start frames from
        ``offset_frames`` (a window of the recent ones: it may repeat phrases already out).
        Each phrase is ``{'class', 'state', 'start_s', 'duration_s'}``, times [s] from the
        stream start.
        """
        out = []
        for state, start, n in segments:
            start = offset_frames + int(start)
            if start < self.next_frame:
                continue
            self.next_frame = start + 1
            self.count += 1
            state = int(state)
            name = self.class_names[state] if state < len(self.class_names) else str(state)
            out.append({'class': name, 'state': state, 'start_s': frames_to_seconds(start),
                        'duration_s': frames_to_seconds(n)})
        return out
