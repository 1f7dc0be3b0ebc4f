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

"""An rclpy action server that is whole before a spinning executor can run it.

rclpy's ``ActionServer.__init__`` (Jazzy 7.1) adds the server to its node, which lets an
executor already spinning in another thread take a goal request, one statement before it
sets the logger that the request's handler writes to. A goal arriving in that window raises
``AttributeError: 'ActionServer' object has no attribute '_logger'`` in the executor and
ends the node's spin: speech_gestures offers ``say`` from a timer while it spins, and a
client that sends its goal as soon as the server is seen hit it once in CI
(test_stopping_the_node_stops_a_hung_engine_it_runs, the node dead, its goal never run).
The action client had the same race (ros2/rclpy#1589).
"""

from rclpy.action import ActionServer


class WholeActionServer(ActionServer):
    """``rclpy.action.ActionServer`` with its logger set before the node can run it."""

    def __init__(self, node, *args, **kwargs):
        self._logger = node.get_logger().get_child('action_server')   # rclpy sets it last
        super().__init__(node, *args, **kwargs)
