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

"""Callbacks that never die: throttled warnings, and :func:`guarded` callback bodies."""

import contextlib
import warnings

from gesture_synth.errors import GestureSynthError
from gesture_synth.nodes.bridge.parameters import describe
from gesture_synth.timing import WARN_PERIOD_S


def throttled_warn(node):
    """Return ``warn(text)``: a warning at most once per ``warn_period_s`` per call site."""
    if not node.has_parameter('warn_period_s'):
        node.declare_parameter('warn_period_s', WARN_PERIOD_S, describe(
            'Shortest time between two warnings of a kind [s].', lo=0.0, hi=60.0))

    def warn(text: str) -> None:
        node.get_logger().warning(text, throttle_duration_sec=float(
            node.get_parameter('warn_period_s').value))
    return warn


@contextlib.contextmanager
def guarded(warn, what: str, on_error=None):
    """Run a callback body: package errors and core warnings become throttled ROS warnings.

    A node never dies on one bad message: the message is dropped, ``warn`` says why. Any
    other exception (one that no check foresaw) is warned about too, and ``on_error()``
    then resets the stream state it may have left half-changed.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        try:
            yield
        except GestureSynthError as exc:
            warn(f'{what}: {exc}')
        except Exception as exc:  # no exception type may kill a callback
            warn(f'{what}: unexpected {type(exc).__name__}: {exc}; the stream is reset')
            if on_error is not None:
                on_error()
    for w in caught:
        warn(f'{what}: {w.message}')
