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

"""Dynamixel servo arms, Protocol 1.0 and 2.0: control tables, driver (dynamixel-sdk), emulator.

The driver is one :class:`~gesture_synth.robot.arm.ServoArm`; the safety layer that runs on
it (and on any arm) is :mod:`gesture_synth.robot.safety`. The modules import the SDK only in
:mod:`.driver`, so that the framing, the emulator and the configuration work without it.
"""
