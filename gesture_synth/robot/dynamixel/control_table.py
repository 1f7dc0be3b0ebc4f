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

"""Dynamixel control tables (Protocol 1.0 and 2.0): addresses, sizes, units, model numbers.

One table, :data:`FIELDS`, maps a field name to its ``(address, size)`` per model family.
Protocol 2.0: ``'X'`` (XL430, XC430, XM430, XH430, XM540, XH540, ...), ``'MX2'``
(MX-28/64/106 with Protocol 2.0 firmware: the X layout) and ``'XL320'`` (its own, smaller
layout). Protocol 1.0: ``'AX'`` (AX-12A, AX-18A, AX-12W) and ``'MX1'`` (MX-28/64/106 with
their Protocol 1.0 firmware: the AX layout plus PID gains, Multi Turn Offset, and on the
MX-64/106 Current at 68). A field that a family lacks is absent from its entry; the names
are the Protocol 2.0 ones where a 1.0 register does the same job (CW/CCW Angle Limit is
``min/max_position_limit``, Moving Speed is ``profile_velocity``, Present Speed is
``present_velocity``, Present Load is ``present_current``, Present Voltage is
``present_input_voltage``).

Where they come from: the control tables of the ROBOTIS e-manual (emanual.robotis.com,
docs/en/dxl/: x/*, mx/mx-28-2 and the other (2.0) pages, xl320; ax/ax-12a, ax/ax-18a,
ax/ax-12w, mx/mx-28, mx/mx-64, mx/mx-106 for Protocol 1.0). The model numbers are those
that PING (2.0) or a READ of Model Number (0) (1.0, as the SDK's ``ping`` does) returns:
AX-12A 12, AX-18A 18, AX-12W 300, MX-28 29, MX-64 310, MX-106 320 (the e-manual's initial
values of Model Number).

Units (:class:`ModelInfo`): positions in ticks (4096 a turn for X/MX, 1024 over 300 degrees,
0.29 degree a tick, for the XL-320 and the AX series), velocities in units of 0.229 rev/min
(X/MX(2.0)), 0.114 rev/min (MX(1.0) Moving Speed) or 0.111 rev/min (XL-320, AX).

Protocol 1.0 has no Hardware Error Status register: a servo reports its alarms (input
voltage, overheating, overload) in the error byte of every status packet, next to the
instruction's own errors (angle limit, range, checksum, instruction); :data:`STATUS_BITS`
splits the two. Nor has it a Bus Watchdog, SYNC_READ, or REBOOT.
"""

from __future__ import annotations

import dataclasses
import math

from gesture_synth.errors import DynamixelError

FAMILIES = ('X', 'MX2', 'XL320', 'AX', 'MX1')

# the protocol that each family's firmware speaks
PROTOCOL = {'X': 2.0, 'MX2': 2.0, 'XL320': 2.0, 'AX': 1.0, 'MX1': 1.0}
PROTOCOLS = (1.0, 2.0)

# Protocol 1.0 (AX, MX(1.0)): address, size; the same in both families below Current (68)
_P1 = {
    'model_number': (0, 2), 'firmware_version': (2, 1), 'id': (3, 1), 'baud_rate': (4, 1),
    'return_delay_time': (5, 1),
    'min_position_limit': (6, 2),       # CW Angle Limit (CW and CCW both 0: wheel mode)
    'max_position_limit': (8, 2),       # CCW Angle Limit
    'temperature_limit': (11, 1), 'min_voltage_limit': (12, 1),
    'max_voltage_limit': (13, 1), 'max_torque': (14, 2), 'status_return_level': (16, 1),
    'alarm_led': (17, 1), 'shutdown': (18, 1),
    'torque_enable': (24, 1), 'led': (25, 1),
    'goal_position': (30, 2),
    'profile_velocity': (32, 2),        # Moving Speed (0: the motor's top speed)
    'torque_limit': (34, 2),
    'present_position': (36, 2),
    'present_velocity': (38, 2),        # Present Speed: bit 10 the direction (1 = CW)
    'present_current': (40, 2),         # Present Load: bit 10 the direction
    'present_input_voltage': (42, 1), 'present_temperature': (43, 1),
    'registered_instruction': (44, 1), 'moving': (46, 1), 'lock': (47, 1), 'punch': (48, 2),
}

# field: {family: (address, size in bytes)}; Protocol 1.0 families are added below
FIELDS = {
    'model_number': {'X': (0, 2), 'MX2': (0, 2), 'XL320': (0, 2)},
    'firmware_version': {'X': (6, 1), 'MX2': (6, 1), 'XL320': (2, 1)},
    'id': {'X': (7, 1), 'MX2': (7, 1), 'XL320': (3, 1)},
    'baud_rate': {'X': (8, 1), 'MX2': (8, 1), 'XL320': (4, 1)},
    'return_delay_time': {'X': (9, 1), 'MX2': (9, 1), 'XL320': (5, 1)},
    'drive_mode': {'X': (10, 1), 'MX2': (10, 1)},
    'operating_mode': {'X': (11, 1), 'MX2': (11, 1), 'XL320': (11, 1)},  # XL320: control mode
    'temperature_limit': {'X': (31, 1), 'MX2': (31, 1), 'XL320': (12, 1)},
    'max_voltage_limit': {'X': (32, 2), 'MX2': (32, 2), 'XL320': (14, 1)},
    'min_voltage_limit': {'X': (34, 2), 'MX2': (34, 2), 'XL320': (13, 1)},
    'velocity_limit': {'X': (44, 4), 'MX2': (44, 4)},
    'max_position_limit': {'X': (48, 4), 'MX2': (48, 4), 'XL320': (8, 2)},  # CCW angle limit
    'min_position_limit': {'X': (52, 4), 'MX2': (52, 4), 'XL320': (6, 2)},  # CW angle limit
    'status_return_level': {'X': (68, 1), 'MX2': (68, 1), 'XL320': (17, 1)},
    'shutdown': {'X': (63, 1), 'MX2': (63, 1), 'XL320': (18, 1)},
    'torque_enable': {'X': (64, 1), 'MX2': (64, 1), 'XL320': (24, 1)},
    'led': {'X': (65, 1), 'MX2': (65, 1), 'XL320': (25, 1)},
    # 0 off (and clears its error), 1..127 on (20 ms units), 0xFF (-1) tripped; no XL-320
    'bus_watchdog': {'X': (98, 1), 'MX2': (98, 1)},
    'registered_instruction': {'X': (69, 1), 'MX2': (69, 1), 'XL320': (47, 1)},
    'hardware_error_status': {'X': (70, 1), 'MX2': (70, 1), 'XL320': (50, 1)},
    'profile_acceleration': {'X': (108, 4), 'MX2': (108, 4)},
    'profile_velocity': {'X': (112, 4), 'MX2': (112, 4), 'XL320': (32, 2)},  # XL320: moving speed
    'goal_position': {'X': (116, 4), 'MX2': (116, 4), 'XL320': (30, 2)},
    'moving': {'X': (122, 1), 'MX2': (122, 1), 'XL320': (49, 1)},
    'present_current': {'X': (126, 2), 'MX2': (126, 2), 'XL320': (41, 2)},  # load on some
    'present_velocity': {'X': (128, 4), 'MX2': (128, 4), 'XL320': (39, 2)},
    'present_position': {'X': (132, 4), 'MX2': (132, 4), 'XL320': (37, 2)},
    'present_input_voltage': {'X': (144, 2), 'MX2': (144, 2), 'XL320': (45, 1)},
    'present_temperature': {'X': (146, 1), 'MX2': (146, 1), 'XL320': (46, 1)},
    'indirect_address': {'X': (168, 2), 'MX2': (168, 2)},  # 28 entries of 2 bytes
    'indirect_data': {'X': (224, 1), 'MX2': (224, 1)},  # 28 entries of 1 byte
}

for _name, _entry in _P1.items():
    FIELDS.setdefault(_name, {}).update({'AX': _entry, 'MX1': _entry})

INDIRECT_SLOTS = 28

# first RAM address: below it is EEPROM, writable only while torque is off
EEPROM_END = {'X': 64, 'MX2': 64, 'XL320': 24, 'AX': 24, 'MX1': 24}
TABLE_SIZE = {'X': 662, 'MX2': 662, 'XL320': 53, 'AX': 50, 'MX1': 74}

# whether the EEPROM area is locked while the torque is on (Protocol 2.0); Protocol 1.0
# servos lock it only through Lock (47)
EEPROM_LOCKED_BY_TORQUE = {'X': True, 'MX2': True, 'XL320': True, 'AX': False, 'MX1': False}

# read-only address ranges [start, stop) per family (model, firmware, status, present values)
READ_ONLY = {'X': ((0, 7), (70, 71), (120, 168)), 'MX2': ((0, 7), (70, 71), (120, 168)),
             'XL320': ((0, 3), (37, 47), (49, 51)),
             'AX': ((0, 3), (36, 47)), 'MX1': ((0, 3), (36, 47), (50, 52))}

# operating-mode value of position control (Protocol 1.0: joint mode is set by the angle
# limits, not one register)
POSITION_MODE = {'X': 3, 'MX2': 3, 'XL320': 2}

# the largest Moving Speed / Profile Velocity value in position (joint) mode
MAX_PROFILE_VELOCITY = {'X': 32767, 'MX2': 32767, 'XL320': 1023, 'AX': 1023, 'MX1': 1023}

# the state that one READ returns of a servo without SYNC_READ: (start address, length);
# present position up to temperature (1.0), up to hardware error status (XL-320)
STATE_READ = {'XL320': (37, 14), 'AX': (36, 8), 'MX1': (36, 8)}

# hardware-error bits per family: bit -> name
HARDWARE_ERROR_BITS = {
    'X': {0: 'input voltage', 2: 'overheating', 3: 'motor encoder', 4: 'electrical shock',
          5: 'overload'},
    'MX2': {0: 'input voltage', 2: 'overheating', 3: 'motor encoder', 4: 'electrical shock',
            5: 'overload'},
    'XL320': {0: 'overload', 1: 'overheating', 2: 'input voltage'},
    # Protocol 1.0: the alarm bits of the status packet's error byte (see STATUS_BITS)
    'AX': {0: 'input voltage', 2: 'overheating', 5: 'overload'},
    'MX1': {0: 'input voltage', 2: 'overheating', 5: 'overload'},
}

# how a status packet's error byte splits per protocol: the bits that say the instruction
# failed, and those that only report an alarm of the servo (2.0: the alert bit, with the
# details in Hardware Error Status; 1.0: input voltage, overheating, overload themselves)
STATUS_BITS = {2.0: {'failed': 0x7F, 'alarm': 0x80},
               1.0: {'failed': 0x02 | 0x08 | 0x10 | 0x40,   # angle limit, range, checksum,
                     'alarm': 0x01 | 0x04 | 0x20}}          # instruction | voltage, heat, load

# the block that one sync read returns per servo, mapped through indirect addresses:
# (field, size) in order; X and MX-2.0 only
STATE_BLOCK = (('present_position', 4), ('present_velocity', 4), ('present_current', 2),
               ('present_input_voltage', 2), ('present_temperature', 1),
               ('hardware_error_status', 1), ('bus_watchdog', 1))

# Bus Watchdog (98): its unit, its largest setting and the value that says it has fired
BUS_WATCHDOG_UNIT_S = 0.020
BUS_WATCHDOG_MAX = 127
BUS_WATCHDOG_TRIPPED = 0xFF


@dataclasses.dataclass(frozen=True)
class ModelInfo:
    """What the driver and the emulator need to know of one servo model.

    Attributes
    ----------
    name, number : str, int
        The ROBOTIS model name and the model number that PING returns.
    family : str
        One of :data:`FAMILIES`: selects the control-table layout.
    ticks_per_rad : float
        Position resolution (ticks per radian at the horn).
    center_tick : int
        The tick of 0 rad.
    max_tick : int
        The largest position tick in position mode.
    velocity_unit : float
        rad/s per velocity unit (Profile Velocity, Present Velocity).
    default_velocity_limit : int
        Velocity Limit at the factory, in velocity units.
    """

    name: str
    number: int
    family: str
    ticks_per_rad: float
    center_tick: int
    max_tick: int
    velocity_unit: float
    default_velocity_limit: int


_RPM = 2.0 * math.pi / 60.0
_X_TPR = 4096 / (2.0 * math.pi)


_AX_TPR = 1023 / math.radians(300.0)


def _x(name: str, number: int, vlimit: int, family: str = 'X') -> ModelInfo:
    return ModelInfo(name, number, family, _X_TPR, 2048, 4095, 0.229 * _RPM, vlimit)


def _ax(name: str, number: int) -> ModelInfo:
    # 0..1023 over 300 degrees, 512 the centre; Moving Speed 0.111 rev/min a unit, 1023 most
    return ModelInfo(name, number, 'AX', _AX_TPR, 512, 1023, 0.111 * _RPM, 1023)


def _mx1(name: str, number: int) -> ModelInfo:
    # 0..4095 a turn, 2048 the centre; Moving Speed 0.114 rev/min a unit, 1023 most
    return ModelInfo(name, number, 'MX1', _X_TPR, 2048, 4095, 0.114 * _RPM, 1023)


MODELS = {m.number: m for m in (
    _x('XL430-W250', 1060, 265), _x('2XL430-W250', 1090, 265),
    _x('XC430-W150', 1070, 460), _x('XC430-W240', 1080, 306),
    _x('XM430-W210', 1030, 330), _x('XM430-W350', 1020, 200),
    _x('XH430-W210', 1010, 230), _x('XH430-W350', 1000, 210),
    _x('XH430-V210', 1050, 230), _x('XH430-V350', 1040, 210),
    _x('XM540-W150', 1130, 230), _x('XM540-W270', 1120, 128),
    _x('XH540-W150', 1110, 230), _x('XH540-W270', 1100, 128),
    _x('XL330-M077', 1190, 1620), _x('XL330-M288', 1200, 445),
    _x('MX-28(2.0)', 30, 230, 'MX2'), _x('MX-64(2.0)', 311, 285, 'MX2'),
    _x('MX-106(2.0)', 321, 210, 'MX2'),
    ModelInfo('XL-320', 350, 'XL320', 1023 / math.radians(300.0), 512, 1023, 0.111 * _RPM,
              1023),
    _ax('AX-12A', 12), _ax('AX-18A', 18), _ax('AX-12W', 300),
    _mx1('MX-28(1.0)', 29), _mx1('MX-64(1.0)', 310), _mx1('MX-106(1.0)', 320),
)}

_BY_NAME = {m.name.upper(): m for m in MODELS.values()}
# 'MX-28' stays the Protocol 2.0 firmware's (as before); 'MX-28(1.0)' names the 1.0 one
_BY_NAME.update({m.name.upper().replace('(2.0)', ''): m for m in MODELS.values()
                 if m.family == 'MX2'})
_BY_NAME.update({'AX-12': _BY_NAME['AX-12A'], 'AX-12+': _BY_NAME['AX-12A'],
                 'AX-18F': _BY_NAME['AX-18A']})


def model_by_number(number: int) -> ModelInfo:
    """Return the :class:`ModelInfo` of a model number that PING returned.

    Raises
    ------
    DynamixelError
        For a model number that is not in :data:`MODELS`.
    """
    try:
        return MODELS[int(number)]
    except KeyError:
        known = ', '.join(f'{m.name}={n}' for n, m in sorted(MODELS.items()))
        raise DynamixelError(f'unknown Dynamixel model number {number}; known: {known}') from None


def model_by_name(name: str) -> ModelInfo:
    """Return the :class:`ModelInfo` of a model name such as ``'XM430-W350'`` or ``'MX-28'``."""
    try:
        return _BY_NAME[str(name).strip().upper()]
    except KeyError:
        known = ', '.join(sorted(m.name for m in MODELS.values()))
        raise DynamixelError(f'unknown Dynamixel model {name!r}; known: {known}') from None


def field(family: str, name: str) -> tuple:
    """Return ``(address, size)`` of control-table field ``name`` in ``family``.

    Raises
    ------
    DynamixelError
        If the family has no such field (e.g. profile acceleration on the XL-320).
    """
    try:
        return FIELDS[name][family]
    except KeyError:
        raise DynamixelError(f'the {family} control table has no field {name!r}; fields: '
                             f'{sorted(k for k, v in FIELDS.items() if family in v)}') from None


def has_field(family: str, name: str) -> bool:
    """Return whether ``family`` has control-table field ``name``."""
    return family in FIELDS.get(name, {})


def supports_sync_read(family: str) -> bool:
    """Return whether the family answers SYNC_READ (the XL-320 and Protocol 1.0 do not)."""
    return family in ('X', 'MX2')


def decode_hardware_error(bits: int, family: str = 'X') -> list:
    """Return the names of the set bits of a servo's hardware-error byte.

    Parameters
    ----------
    bits : int
        Hardware Error Status (2.0), or a status packet's alarm bits (1.0), 0..255.
    family : str
        One of :data:`FAMILIES` (the XL-320 and Protocol 1.0 number their bits differently).

    Examples
    --------
    >>> decode_hardware_error(0b100100)
    ['overheating', 'overload']
    """
    names = HARDWARE_ERROR_BITS.get(family, HARDWARE_ERROR_BITS['X'])
    return [names.get(b, f'unknown bit {b}') for b in range(8) if bits >> b & 1]
