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

"""A node part's status on ``diagnostics`` (``diagnostic_msgs/DiagnosticArray``)."""

import math
import time

from gesture_synth.nodes.bridge.qos import TRAJECTORY_QOS


#: Shortest time between two diagnostics of one node part [s].
DIAGNOSTICS_PERIOD_S = 1.0


class Diagnostics:
    """One DiagnosticStatus of a node part on ``diagnostics``, at most every period.

    ``report(warn, message, values)``: level WARN or OK, the values as key/value strings.
    """

    def __init__(self, node, part: str):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.name = node, f'{node.get_name()}: {part}'
        self._pub = node.create_publisher(DiagnosticArray, 'diagnostics', TRAJECTORY_QOS)
        self._last = -math.inf

    def due(self) -> bool:
        """Return True if the last status went out a period ago or more."""
        return time.monotonic() - self._last >= DIAGNOSTICS_PERIOD_S

    def report(self, warn: bool, message: str, values: dict) -> None:
        """Publish the status now unless one went out less than a period ago."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        if not self.due():
            return
        self._last = time.monotonic()
        status = DiagnosticStatus(level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
                                  name=self.name, message=message, values=[
                                      KeyValue(key=k, value=str(v)) for k, v in values.items()])
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(out)
