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

"""The QoS profiles of the package's topics, publishers' and subscribers' side by side.

The README's QoS table lists them per node (``test/test_readme_qos.py`` holds the nodes to
it).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# -- audio -------------------------------------------------------------------------------

#: Audio chunks: reliable (a lost chunk is a gap in the prosody), deep enough for 2 s of
#: 20 ms chunks. Matches audio_common's capture node (reliable, depth 10).
AUDIO_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)
#: Audio subscription: best effort matches every publisher (reliable ones and sensor-data
#: ones alike). Deep enough that a busy subscriber loses nothing in the queue: 2000 chunks =
#: 20 s of 10 ms, more than the backlog LagGuard skips at, with a warning (SKIP_LAGS x the
#: largest lag_s = 15 s). At depth 100 (2 s), a subscriber held 4 s lost 2 s of chunks,
#: best effort or reliable alike; at 1000, none (under two CPU hogs too, and best effort
#: lost none while it kept up: on one host it loses nothing reliable would resend).
AUDIO_SUB_QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT,
                           history=HistoryPolicy.KEEP_LAST)
#: Latched topics (audio_info, robot_description style): a late subscriber gets the last one.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
#: audio_info for a subscriber that takes every publisher: volatile matches volatile and
#: transient-local publishers alike (audio_common's capture node offers volatile); the
#: publishers repeat the format, so a late subscriber still gets it.
AUDIO_INFO_SUB_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE,
                                history=HistoryPolicy.KEEP_LAST)


def audio_info_sub_qos(reliable: bool, latched: bool) -> QoSProfile:
    """Return the audio_info subscription that matches publishers offering this QoS.

    (:func:`gesture_synth.synthesis.stream_policy.info_subscription` decides which.)
    """
    return QoSProfile(depth=1 if latched else 10, history=HistoryPolicy.KEEP_LAST,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


# -- prosody, trajectories, joint states -------------------------------------------------

#: Labels and envelope: every frame matters; reliable, 10 s of 20 ms chunks in flight.
PROSODY_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
#: Planned trajectories and labels: reliable, a few in flight.
TRAJECTORY_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                            history=HistoryPolicy.KEEP_LAST)
#: joint_states: reliable publisher (matches robot_state_publisher's best-effort
#: subscription and reliable ones alike), shallow: only the newest pose matters.
JOINT_STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST)
