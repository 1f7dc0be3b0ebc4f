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


"""Make the :class:`~gesture_synth.robot.arm.ServoArm` that a configuration names.

The node and the command line ask here for an arm instead of naming a driver class, so that
a second kind of servo is a new entry of :data:`DRIVERS` and nothing else changes above the
seam. ``driver: dynamixel`` (the default) makes a
:class:`~gesture_synth.robot.dynamixel.driver.DynamixelArm`, which speaks the config's
``protocol`` (1.0 or 2.0). The driver module is imported only when its arm is made: the SDK
is an optional dependency of the package.
"""

from __future__ import annotations

import importlib

from gesture_synth.errors import ParameterError
from gesture_synth.robot.arm import ServoArm

# driver name -> (module, class) of its arm; the class takes the config alone
DRIVERS = {'dynamixel': ('gesture_synth.robot.dynamixel.driver', 'DynamixelArm')}


def make_arm(config, *, open_port: bool = True) -> ServoArm:
    """Return the arm of ``config`` (its ``driver``), opened unless ``open_port`` is false.

    Parameters
    ----------
    config
        A driver's arm configuration, e.g. a
        :class:`~gesture_synth.robot.dynamixel.config.ArmConfig`; its ``driver`` attribute
        picks the driver (``'dynamixel'`` if it has none).

    Raises
    ------
    ParameterError
        For a driver that is not in :data:`DRIVERS`.
    GestureSynthError
        The driver's own error when the port cannot be opened or no servo answers.
    """
    name = getattr(config, 'driver', 'dynamixel')
    try:
        module, cls = DRIVERS[name]
    except KeyError:
        raise ParameterError(f'driver={name!r}; known drivers: {sorted(DRIVERS)}') from None
    arm = getattr(importlib.import_module(module), cls)(config)
    return arm.open() if open_port else arm
