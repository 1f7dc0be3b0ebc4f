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

"""The logging bridge: the core logs with :mod:`logging`, the node's ROS logger gets it.

:func:`bridge_logging` forwards the core's records to the node's ROS logger so that they
reach ``/rosout``; :class:`LoggingBridge` does it for a node's whole life (every node of
the package is one).
"""

import logging


PACKAGE = 'gesture_synth'


class RosLogHandler(logging.Handler):
    """A logging handler that writes records to a ROS node's logger."""

    def __init__(self, node):
        super().__init__()
        self._log = node.get_logger()

    def emit(self, record: logging.LogRecord) -> None:
        """Forward one record at the matching ROS severity."""
        msg = self.format(record)
        if record.levelno >= logging.ERROR:
            self._log.error(msg)
        elif record.levelno >= logging.WARNING:
            self._log.warning(msg)
        elif record.levelno >= logging.INFO:
            self._log.info(msg)
        else:
            self._log.debug(msg)


def bridge_logging(node, name: str = PACKAGE, level: int = logging.INFO) -> RosLogHandler:
    """Send the core's log records (logger ``name``) to the node's ROS logger."""
    handler = RosLogHandler(node)
    handler.setFormatter(logging.Formatter('%(name)s: %(message)s'))
    core = logging.getLogger(name)
    core.addHandler(handler)
    core.setLevel(level)
    return handler


def unbridge_logging(handler: RosLogHandler, name: str = PACKAGE) -> None:
    """Undo :func:`bridge_logging` (call before destroying the node)."""
    logging.getLogger(name).removeHandler(handler)


class LoggingBridge:
    """A mixin before ``Node`` or ``LifecycleNode``: the core's records reach its ROS logger.

    Bridged (:func:`bridge_logging`) as soon as the node exists, unbridged in
    :meth:`destroy_node` before the node goes. A node with more to release overrides
    ``destroy_node`` and ends it with ``return super().destroy_node()``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._log_handler = bridge_logging(self)

    def destroy_node(self):
        """Detach the logging bridge, then destroy the node."""
        unbridge_logging(self._log_handler)
        return super().destroy_node()
