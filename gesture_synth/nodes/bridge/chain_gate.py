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

"""A speech source's wait for the chain downstream (``wait_for_subscribers``)."""

import time

from rcl_interfaces.msg import ParameterType

from gesture_synth.nodes.bridge.parameters import describe


class ChainGate:
    """A speech source's wait for the chain downstream (``wait_for_subscribers``).

    Declares ``wait_for_subscribers`` (topics, ``'topic>=N'`` for N subscribers) and
    ``wait_timeout_s`` on ``node``; :meth:`ready` counts the subscribers and asks
    :class:`gesture_synth.synthesis.start_gate.StartGate`, logging once when it opens. A
    topic the node publishes on counts the subscriptions matched to its publisher (QoS
    compatible), any other the subscriptions in the graph.
    """

    def __init__(self, node, default_topics: list, publishers: dict):
        from gesture_synth.synthesis.start_gate import parse_wanted, StartGate
        node.declare_parameter('wait_for_subscribers', list(default_topics), describe(
            "Start only when each topic has a subscriber ('topic>=N': N); read-only.",
            read_only=True, kind=ParameterType.PARAMETER_STRING_ARRAY))
        node.declare_parameter('wait_timeout_s', 60.0, describe(
            'Start anyway after this long without a new subscriber [s] (0: no wait); '
            'read-only.',
            lo=0.0, hi=3600.0, read_only=True))
        self.node, self.publishers = node, dict(publishers)
        self.gate = StartGate(parse_wanted(node.get_parameter('wait_for_subscribers').value),
                              float(node.get_parameter('wait_timeout_s').value),
                              time.monotonic())

    def ready(self) -> bool:
        """Return True once the source may start (logs the first time)."""
        if self.gate.opened_s is not None:
            return True
        counts = {t: (self.publishers[t].get_subscription_count() if t in self.publishers
                      else self.node.count_subscribers(t)) for t in self.gate.wanted}
        state = self.gate.check(counts, time.monotonic())
        if state.open:
            waited = self.gate.opened_s - self.gate.start_s
            if state.reason:
                self.node.get_logger().warning(state.reason)
            else:
                self.node.get_logger().info(f'chain ready after {waited:.2f} s '
                                            f'({", ".join(self.gate.wanted) or "no wait"})')
        return state.open
