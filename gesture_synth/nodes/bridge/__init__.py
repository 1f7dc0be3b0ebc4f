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

"""The nodes' shared plumbing, one concept a module; no node lives here.

``qos`` (the QoS profiles), ``ros_logging`` (the core's log records to the ROS logger),
``parameters`` (descriptors and the shared declarations), ``conversions`` (time, duration,
trajectory and joint-state messages), ``runner`` (a node's process: spin, signals, exit),
``cpu_priority`` (the live chain's niceness, above other work),
``callbacks`` (throttled warnings, guarded callbacks), ``diagnostics``, ``chain_gate`` (a
source's wait for its subscribers), ``audio_info`` (the audio format on the wire),
``action_server`` (an action server whole before an executor runs it), and the
halves that several nodes are made of: ``audio_input`` (the audio subscriber of prosody_node
and gesture_pipeline) and ``gesture_output`` (the trajectory publisher of decoder_node and
gesture_pipeline); their stream policies live in the core
(:mod:`gesture_synth.synthesis.stream_policy`). No module here imports a node. Only rclpy
API that Humble also has.
"""
