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

"""Configuration of the Dynamixel arms: loading and validating ``config/dynamixel.yaml``.

The file is a ROS 2 parameter file (``dynamixel_arms: ros__parameters: ...``) so that the
lifecycle node and the ROS-free core read the same thing; ``driver`` (``dynamixel``) and
``protocol`` (``2.0`` by default, or ``1.0``: one bus speaks one) say which arm to make
(:mod:`gesture_synth.robot.arm_factory`); :func:`config_from_params` takes
the ``ros__parameters`` mapping (or the node's parameters, flattened or nested) and returns
a frozen :class:`ArmConfig`. All angles are URDF joint angles in radians. The joints' rest
angles are not in it: they come from the one rest pose of the arms
(:mod:`gesture_synth.robot.rest_pose`), which the player shares.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Mapping, Optional, Union

import yaml

from gesture_synth.robot.dynamixel import control_table as ct
from gesture_synth.robot.rest_pose import load_rest_pose, REST_POSE_FILE
from gesture_synth.errors import DynamixelError, ParameterError

NODE_NAME = 'dynamixel_arms'
DRIVERS = frozenset({'dynamixel'})
MODES = frozenset({'relax', 'hold'})
JOINT_NAMES = ('left_shoulder_pitch', 'left_shoulder_roll', 'left_shoulder_yaw', 'left_elbow',
               'right_shoulder_pitch', 'right_shoulder_roll', 'right_shoulder_yaw',
               'right_elbow')


@dataclasses.dataclass(frozen=True)
class JointConfig:
    """One joint driven by one servo.

    The servo's horn angle (rad from its centre tick) is
    ``offset + direction * gear_ratio * q`` for the joint angle ``q``.
    """

    name: str
    dxl_id: int
    model: str
    offset: float = 0.0
    direction: int = 1
    gear_ratio: float = 1.0
    lower: float = -math.pi / 2
    upper: float = math.pi / 2
    rest: float = 0.0                   # from the rest pose file, not the servo YAML
    max_velocity: float = 3.0

    @property
    def info(self) -> ct.ModelInfo:
        """The :class:`~.control_table.ModelInfo` of the configured model."""
        return ct.model_by_name(self.model)


@dataclasses.dataclass(frozen=True)
class ArmConfig:
    """The bus, the joints and the safety settings of the arms (see the YAML for meanings)."""

    joints: tuple
    driver: str = 'dynamixel'
    protocol: float = 2.0
    port: str = '/dev/ttyUSB0'
    baud: int = 1000000
    command_period_s: float = 0.02
    watchdog_s: float = 0.5
    on_watchdog: str = 'relax'
    on_shutdown: str = 'relax'
    rest_velocity: float = 0.5
    rest_tolerance: float = 0.02
    shutdown_timeout_s: float = 8.0
    profile_velocity: float = 4.0
    profile_acceleration: float = 20.0
    reping_period_s: float = 1.0
    latency_timer_ms: float = 16.0
    bus_watchdog_s: float = 0.2

    @property
    def names(self) -> tuple:
        """Joint names in configuration order."""
        return tuple(j.name for j in self.joints)

    def joint(self, name: str) -> JointConfig:
        """Return the :class:`JointConfig` of joint ``name``."""
        for j in self.joints:
            if j.name == name:
                return j
        raise ParameterError(f'unknown joint {name!r}; configured: {list(self.names)}')

    def rest_pose(self) -> dict:
        """Return ``{joint name: rest angle (rad)}``."""
        return {j.name: j.rest for j in self.joints}

    def replace(self, **changes) -> 'ArmConfig':
        """Return a copy with some top-level fields changed (e.g. ``port=``)."""
        return dataclasses.replace(self, **changes)


_SCALARS = {f.name: f for f in dataclasses.fields(ArmConfig) if f.name != 'joints'}
_JOINT_KEYS = {'id': 'dxl_id', 'model': 'model', 'offset': 'offset', 'direction': 'direction',
               'gear_ratio': 'gear_ratio', 'lower': 'lower', 'upper': 'upper',
               'max_velocity': 'max_velocity'}


def _unflatten(params: Mapping) -> dict:
    """Turn ``{'joints.left_elbow.id': 4}`` (node parameters) into nested dicts."""
    out = {}
    for key, value in params.items():
        node = out
        parts = str(key).split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def _joint(name: str, raw: Mapping, default_vmax: float, rest: float) -> JointConfig:
    if 'rest' in raw:
        raise ParameterError(f'joint {name!r}: `rest` is not set per servo; the arms have one '
                             f'rest pose, {REST_POSE_FILE} (node parameter rest_pose), '
                             'shared with the player: remove it here')
    unknown = set(raw) - set(_JOINT_KEYS)
    if unknown:
        raise ParameterError(f'joint {name!r} has unknown keys {sorted(unknown)}; '
                             f'known: {sorted(_JOINT_KEYS)}')
    if 'id' not in raw or 'model' not in raw:
        raise ParameterError(f'joint {name!r} needs an id and a model, got {dict(raw)}')
    kwargs = {_JOINT_KEYS[k]: v for k, v in raw.items()}
    kwargs.setdefault('max_velocity', default_vmax)
    kwargs['rest'] = rest
    try:
        joint = JointConfig(name=name, dxl_id=int(kwargs.pop('dxl_id')),
                            model=str(kwargs.pop('model')),
                            **{k: (int(v) if k == 'direction' else float(v))
                               for k, v in kwargs.items()})
    except (TypeError, ValueError) as exc:
        raise ParameterError(f'joint {name!r}: bad value in {dict(raw)} ({exc})') from None
    _check_joint(joint)
    return joint


def _check_joint(j: JointConfig) -> None:
    try:
        info = j.info
    except DynamixelError as exc:
        raise ParameterError(f'joint {j.name!r}: {exc}') from None
    if not 0 <= j.dxl_id <= 252:
        raise ParameterError(f'joint {j.name!r}: id {j.dxl_id} is out of 0..252')
    if j.direction not in (1, -1):
        raise ParameterError(f'joint {j.name!r}: direction {j.direction} must be 1 or -1')
    values = (j.offset, j.gear_ratio, j.lower, j.upper, j.rest, j.max_velocity)
    if not all(math.isfinite(v) for v in values) or j.gear_ratio <= 0 or j.max_velocity <= 0:
        raise ParameterError(f'joint {j.name!r}: gear_ratio and max_velocity must be positive '
                             f'and every value finite, got {j}')
    if not j.lower < j.upper:
        raise ParameterError(f'joint {j.name!r}: need lower < upper, got lower={j.lower}, '
                             f'upper={j.upper}')
    if not j.lower <= j.rest <= j.upper:
        raise ParameterError(f'joint {j.name!r}: its rest angle {j.rest} (the rest pose file) '
                             f'is outside the servo limits [{j.lower}, {j.upper}]; move one '
                             'of them')
    for q in (j.lower, j.upper):
        tick = info.center_tick + info.ticks_per_rad * (j.offset + j.direction * j.gear_ratio * q)
        if not 0 <= tick <= info.max_tick:
            raise ParameterError(
                f'joint {j.name!r}: limit {q} rad maps to tick {tick:.0f}, outside the '
                f'{info.name} range 0..{info.max_tick}; narrow the limits or change offset')


def config_from_params(params: Mapping, rest_pose: Optional[Mapping] = None) -> ArmConfig:
    """Return the :class:`ArmConfig` of a ``ros__parameters`` mapping (nested or dotted).

    ``rest_pose`` is ``{joint: rad}`` (:func:`~gesture_synth.robot.rest_pose.load_rest_pose`;
    None: the shipped one); a joint it does not name rests at 0.

    Raises
    ------
    ParameterError
        For unknown keys, missing joints, bad values, duplicate IDs, or limits that do not
        fit the servo's range.
    """
    params = _unflatten(params)
    joints_raw = params.pop('joints', None)
    names = params.pop('joint_names', None)
    if not isinstance(joints_raw, Mapping) or not joints_raw:
        raise ParameterError('the Dynamixel config needs a `joints:` mapping of joint name -> '
                             '{id, model, ...}')
    names = list(joints_raw) if names is None else [str(n) for n in names]
    missing = [n for n in names if n not in joints_raw]
    if missing:
        raise ParameterError(f'joint_names lists {missing}, which `joints:` does not define')
    default_vmax = float(params.pop('max_velocity', 3.0))
    rest_pose = load_rest_pose() if rest_pose is None else rest_pose
    unknown = set(params) - set(_SCALARS)
    if unknown:
        raise ParameterError(f'unknown Dynamixel config keys {sorted(unknown)}; '
                             f'known: {sorted(_SCALARS)}')
    joints = tuple(_joint(n, joints_raw[n], default_vmax, float(rest_pose.get(n, 0.0)))
                   for n in names)
    ids = [j.dxl_id for j in joints]
    if len(set(ids)) != len(ids):
        raise ParameterError(f'duplicate servo IDs in {dict(zip(names, ids))}')
    kwargs = {}
    for key, value in params.items():
        kind = _SCALARS[key].type
        kwargs[key] = (str(value) if kind == 'str' else int(value) if kind == 'int'
                       else float(value))
    config = ArmConfig(joints=joints, **kwargs)
    _check_config(config)
    return config


def _check_config(c: ArmConfig) -> None:
    if c.driver not in DRIVERS:
        raise ParameterError(f'driver={c.driver!r}; use one of {sorted(DRIVERS)}')
    if c.protocol not in ct.PROTOCOLS:
        raise ParameterError(f'protocol={c.protocol}; use 1.0 (AX, MX with Protocol 1.0 '
                             'firmware) or 2.0 (X, MX(2.0), XL-320)')
    wrong = [f'{j.name} ({j.info.name}: Protocol {ct.PROTOCOL[j.info.family]})'
             for j in c.joints if ct.PROTOCOL[j.info.family] != c.protocol]
    if wrong:
        raise ParameterError(f'protocol={c.protocol}, but these servos speak another one: '
                             f'{", ".join(wrong)}; one bus speaks one protocol (set '
                             '`protocol:`, or the model, e.g. MX-28(1.0))')
    for key in ('on_watchdog', 'on_shutdown'):
        if getattr(c, key) not in MODES:
            raise ParameterError(f'{key}={getattr(c, key)!r}; use one of {sorted(MODES)}')
    for key in ('command_period_s', 'watchdog_s', 'rest_velocity', 'rest_tolerance',
                'shutdown_timeout_s', 'reping_period_s', 'latency_timer_ms'):
        if not getattr(c, key) > 0:
            raise ParameterError(f'{key}={getattr(c, key)} must be > 0')
    for key in ('profile_velocity', 'profile_acceleration'):
        if not getattr(c, key) >= 0:
            raise ParameterError(f'{key}={getattr(c, key)} must be >= 0')
    if not (c.bus_watchdog_s == 0 or 0.02 <= c.bus_watchdog_s <= 2.54):
        raise ParameterError(f'bus_watchdog_s={c.bus_watchdog_s}: use 0 (off) or 0.02..2.54 s '
                             '(the servos count it in 20 ms units up to 127)')


def load_config(path: Union[str, pathlib.Path], node_name: Optional[str] = NODE_NAME,
                rest_pose_file: Optional[Union[str, pathlib.Path]] = None,
                **overrides) -> ArmConfig:
    """Read and validate the Dynamixel YAML file.

    Parameters
    ----------
    path : str or Path
        A ROS 2 parameter file; its ``<node_name>: ros__parameters:`` part is used (a file
        with the parameters at top level also works).
    node_name : str
        The top-level key, ``dynamixel_arms`` by default.
    rest_pose_file : str or Path, optional
        The arms' rest pose; default the file's own ``rest_pose`` parameter, else the
        shipped :data:`~gesture_synth.robot.rest_pose.REST_POSE_FILE`.
    **overrides
        Top-level fields to replace, e.g. ``port='/dev/pts/3'``.
    """
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f'cannot read the Dynamixel config {path}: {exc}') from None
    if isinstance(data, Mapping) and node_name in data:
        data = data[node_name]
    if isinstance(data, Mapping) and 'ros__parameters' in data:
        data = data['ros__parameters']
    if not isinstance(data, Mapping):
        raise ParameterError(f'{path} has no `{node_name}: ros__parameters:` mapping')
    data = dict(data)
    rest_pose_file = rest_pose_file or data.pop('rest_pose', None)
    config = config_from_params(data, load_rest_pose(rest_pose_file))
    return config.replace(**overrides) if overrides else config
