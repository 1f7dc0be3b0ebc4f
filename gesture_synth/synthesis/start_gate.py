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

"""When a speech source may start: once the chain downstream has subscribed, or a timeout.

A source that speaks before the nodes after it are up loses its first words: a new
prosody_node or decoder_node took 14.7 and 18.1 s to start on the first run after a build,
and the whole clip played with no motion. Each node of the chain subscribes its input only
after its warm-up, so a subscriber on a topic means a node that is ready for it. The source
names the topics of the chain (``wait_for_subscribers``: ``'topic'`` or ``'topic>=N'`` for
at least N subscribers) and starts when every one has them, or after ``timeout_s`` with no
new subscriber, with a one-line reason (then it starts anyway: a source must not stay
silent for good). The timeout counts from the last subscriber that came, not from the
start: a chain whose nodes come up one after another is still coming up (the first start
after an install, every kernel compiling, under load took 64 s in all, longer than the
60 s default), while a chain in which nothing has come for that long is stuck. The node
counts; this decides (no ROS here).
"""

from dataclasses import dataclass

from gesture_synth.errors import ParameterError


def parse_wanted(entries) -> dict:
    """Return {topic: subscribers wanted} of entries ``'topic'`` or ``'topic>=N'`` (N >= 1)."""
    wanted = {}
    for entry in entries:
        topic, _, count = (part.strip() for part in str(entry).partition('>='))
        if not topic:
            continue
        try:
            n = int(count) if count else 1
        except ValueError:
            n = 0
        if n < 1:
            raise ParameterError(f'wait_for_subscribers entry {entry!r} is not a topic or '
                                 "'topic>=N' with N >= 1, e.g. 'gesture_trajectory>=1'.")
        wanted[topic] = n
    return wanted


@dataclass
class GateState:
    """What the gate decided: ``open`` (start now) and, on a timeout, why (one line)."""

    open: bool
    reason: str = ''


class StartGate:
    """Opens once every wanted topic has its subscribers, or after ``timeout_s`` without one more.

    The timeout runs from ``start_s``, and again from each check that sees more of the
    wanted subscribers than any check before (the first check's counts are where it
    starts). ``timeout_s`` = 0 opens at once. Once open it stays open.
    """

    def __init__(self, wanted: dict, timeout_s: float, start_s: float):
        if not timeout_s >= 0.0:
            raise ParameterError(f'wait_timeout_s={timeout_s!r} must be >= 0 s (0: no wait).')
        self.wanted = dict(wanted)
        self.timeout_s = float(timeout_s)
        self.start_s = float(start_s)
        self.opened_s = None          # when it opened [s]; None while closed
        self.progress_s = float(start_s)    # when the last new subscriber was seen [s]
        self._most = None             # the most wanted subscribers seen at one check

    def missing(self, counts: dict) -> dict:
        """Return {topic: (have, want)} of the topics still short of subscribers."""
        return {t: (int(counts.get(t, 0)), n) for t, n in self.wanted.items()
                if int(counts.get(t, 0)) < n}

    def check(self, counts: dict, now_s: float) -> GateState:
        """Decide with the subscriber counts ``counts`` ({topic: n}) seen at ``now_s``."""
        if self.opened_s is not None:
            return GateState(True)
        missing = self.missing(counts)
        if not missing or self.timeout_s == 0.0:
            self.opened_s = float(now_s)
            return GateState(True)
        held = sum(min(int(counts.get(t, 0)), n) for t, n in self.wanted.items())
        if self._most is not None and held > self._most:
            self.progress_s = float(now_s)
        self._most = held if self._most is None else max(self._most, held)
        if now_s - self.progress_s < self.timeout_s:
            return GateState(False)
        self.opened_s = float(now_s)
        short = ', '.join(f'{t} has {have} of {want}' for t, (have, want) in missing.items())
        return GateState(True, f'starting without the chain after wait_timeout_s='
                               f'{self.timeout_s:g} s without a new subscriber: {short} '
                               'subscriber(s)')
