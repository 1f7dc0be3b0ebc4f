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


"""What a servo arm is, to the safety layer and the node: the seam between them and a bus.

:class:`ServoArm` is the interface that :class:`~gesture_synth.robot.safety.ArmSupervisor`
drives and that every servo driver implements (``typing.Protocol``: structural, so a driver
need not inherit from it, and a test's fake arm is checked the same way with
``isinstance(arm, ServoArm)``). It names the joints, reads one :class:`ArmState`, writes goal
positions, switches torque, and says whether its servos have a *bus watchdog*: a servo-side
timer that stops a servo which hears no packet for a while, so that a host killed outright
(SIGKILL, a power cut of the computer) still stops the arm. Where a bus has none
(``bus_watchdog_s`` is None, e.g. Dynamixel Protocol 1.0), the host's exit paths are all
there is: the supervisor's signal handling and its slow move to rest and torque off; after
a SIGKILL such servos hold their last goal with the torque on.

Angles are joint angles in radians, velocities rad/s, times seconds (``time.monotonic``).
The drivers: :mod:`gesture_synth.robot.dynamixel.driver` (Protocol 1.0 and 2.0); the
factory that picks one from a configuration: :mod:`gesture_synth.robot.arm_factory`.
"""

from __future__ import annotations

import dataclasses
from typing import AbstractSet, Iterable, Mapping, Optional, Protocol, runtime_checkable


@dataclasses.dataclass
class ArmState:
    """One measurement of the arm (joints that did not answer are absent).

    Attributes
    ----------
    position, velocity : dict
        Joint name -> rad, rad/s.
    current : dict
        Joint name -> the servo's raw current (or load) units.
    voltage, temperature : dict
        Joint name -> volts, degrees Celsius.
    hardware_error : dict
        Joint name -> the servo's hardware-error bits (0: none); :meth:`ServoArm.fault_names`
        names them.
    bus_watchdog : dict
        Joint name -> the servo's bus-watchdog register, where it has one.
    missing : tuple
        Joints whose servo does not answer.
    watchdog_tripped : tuple
        Joints whose servo's bus watchdog has fired: stopped, refusing goals until cleared
        (:meth:`ServoArm.clear_bus_watchdog`). Always empty on a bus without one.
    stamp : float
        ``time.monotonic()`` of the read.
    """

    position: dict = dataclasses.field(default_factory=dict)
    velocity: dict = dataclasses.field(default_factory=dict)
    current: dict = dataclasses.field(default_factory=dict)
    voltage: dict = dataclasses.field(default_factory=dict)
    temperature: dict = dataclasses.field(default_factory=dict)
    hardware_error: dict = dataclasses.field(default_factory=dict)
    bus_watchdog: dict = dataclasses.field(default_factory=dict)
    missing: tuple = ()
    watchdog_tripped: tuple = ()
    stamp: float = 0.0


@runtime_checkable
class ServoArm(Protocol):
    """A chain of position-controlled servos, one per joint, in joint-space radians.

    Attributes
    ----------
    joints : Mapping
        Joint name -> the driver's own joint description, in configuration order.
    missing : AbstractSet[str]
        Joints whose servo does not answer now; :meth:`write_positions` skips them.
    bus_watchdog_s : float or None
        The servos' own bus watchdog (s without a packet before a servo stops), 0 when
        switched off, None when the servos have none (see the module docstring).
    """

    joints: Mapping
    missing: AbstractSet[str]

    @property
    def bus_watchdog_s(self) -> Optional[float]:
        """The servos' bus watchdog timeout (s), 0 if off, None if they have none."""

    def open(self) -> 'ServoArm':
        """Open the bus and set every answering servo up (torque off); return self."""

    def close(self) -> None:
        """Close the bus (the torque stays as it is: the supervisor decides)."""

    def read_state(self) -> ArmState:
        """Read every answering servo once; return the measurement."""

    def write_positions(self, positions: Mapping[str, float]) -> None:
        """Send goal positions (joint -> rad); missing joints are skipped."""

    def set_torque(self, on: bool) -> None:
        """Switch the torque of every servo on or off (off must reach every servo)."""

    def clear_bus_watchdog(self, names: Iterable[str]) -> None:
        """Clear the fired bus watchdog of joints ``names`` (nothing to do without one)."""

    def fault_names(self, name: str, bits: int) -> list:
        """Return the names of the set hardware-error ``bits`` of joint ``name``'s servo."""
