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

"""The motion of queued utterances: which trajectory goes out when (no ROS).

What the say node publishes on ``gesture_trajectory``: each
:class:`~gesture_synth.synthesis.utterances.Item`'s whole motion, stamped with its
``start_s``, once ``lead_s`` or less is left before that start (so that it reaches the player
in time), once per start (an item the queue moves up goes out again at its new start), never
for an item cancelled before it went out; and a cancel's blend to rest at once. The player
(:class:`~gesture_synth.robot.playback.TrajectoryPlayer`) lets a trajectory replace what it
holds from its start on, so a blend takes away every trajectory out that starts at or after
it: those go out again when due. The audio of the same items is
:class:`~gesture_synth.synthesis.audio_pacing.AudioPacer`'s. Kept out of the node so that it
is tested without rclpy.
"""

from dataclasses import dataclass
from typing import List

from gesture_synth.motion.trajectory import Trajectory


@dataclass
class Motion:
    """One trajectory message: its motion and when its first point plays [s, queue clock]."""

    trajectory: Trajectory
    start_s: float


class MotionPacer:
    """Which queued items' trajectories are out, and which are due.

    Parameters
    ----------
    lead_s : float
        How long before its start an item's trajectory goes out [s] (the queue's ``lead_s``).
    """

    def __init__(self, lead_s: float):
        self.lead_s = float(lead_s)
        self._out = set()       # (item id, start_s) whose trajectory is out

    def due(self, items, now_s: float) -> List[Motion]:
        """Return the trajectories to send at ``now_s``, in the items' order; mark them out.

        An item's is due from ``lead_s`` before its start, unless it is cancelled (or
        dropped) or already out for that start.
        """
        motions = []
        for item in items:
            key = (item.id, item.start_s)
            if item.dropped or item.cancelled or key in self._out \
                    or now_s < item.start_s - self.lead_s:
                continue
            motions.append(Motion(item.motion, item.start_s))
            self._out.add(key)
        return motions

    def cut(self, blend, at_s: float) -> List[Motion]:
        """Return a cancel's blend to rest to send now (none when ``blend`` is None).

        ``blend`` is what :meth:`UtteranceQueue.cancel
        <gesture_synth.synthesis.utterances.UtteranceQueue.cancel>` returned for a cancel at
        ``at_s``; once it is out, the player holds nothing that starts at or after ``at_s``,
        so those trajectories count as not out (:meth:`due` sends them again).
        """
        if blend is None:
            return []
        self._out = {k for k in self._out if k[1] < at_s}
        return [Motion(blend, float(at_s))]

    def forget(self, keep_ids) -> None:
        """Forget what is out of every item not in ``keep_ids`` (the queue pruned them)."""
        keep = set(keep_ids)
        self._out = {k for k in self._out if k[0] in keep}
