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

"""Safety of the Dynamixel arms: limits, rate limits, rejection, watchdog, safe shutdown.

Pure pieces, testable without a bus:

- :class:`SafetyFilter` turns any command (a mapping joint name -> rad) into a safe target
  for every joint: NaN, inf, huge or non-numeric values and unknown names are rejected with a
  warning (the joint keeps its last safe target); the rest is clamped to the joint limits
  (the YAML's, intersected with the URDF's when given) and to ``max_velocity * period`` per
  step.
- :class:`Watchdog` says when commands have stopped for ``watchdog_s``.
- :func:`step_toward` is one step of a slow move (to the rest pose).
- :func:`decode_hardware_error` names the bits of Hardware Error Status.

:class:`ArmSupervisor` puts them around anything with the driver's interface
(``joints``, ``read_state()``, ``write_positions()``, ``set_torque()``): it follows commands
each period, goes slowly to rest when the watchdog fires and then relaxes (torque off) or
holds, and on shutdown moves slowly to rest before torque off (or holds).
"""

from __future__ import annotations

import logging
import math
import numbers
import signal
import threading
import time
import warnings
from typing import Callable, Mapping, Optional

from gesture_synth.dynamixel.control_table import HARDWARE_ERROR_BITS
from gesture_synth.errors import ParameterError

logger = logging.getLogger(__name__)

HUGE_RAD = 100.0  # |q| beyond this is garbage, not an out-of-range wish


def decode_hardware_error(bits: int, family: str = 'X') -> list:
    """Return the names of the set bits of a Hardware Error Status byte.

    Parameters
    ----------
    bits : int
        The byte (0..255).
    family : str
        ``'X'``, ``'MX2'`` or ``'XL320'`` (the XL-320 numbers its bits differently).

    Examples
    --------
    >>> decode_hardware_error(0b100100)
    ['overheating', 'overload']
    """
    names = HARDWARE_ERROR_BITS.get(family, HARDWARE_ERROR_BITS['X'])
    out = [names.get(b, f'unknown bit {b}') for b in range(8) if bits >> b & 1]
    return out


def merge_limits(limits: Mapping[str, tuple], urdf_limits: Optional[Mapping] = None) -> dict:
    """Intersect per-joint ``(lower, upper)`` limits (rad) with URDF limits where given.

    Raises
    ------
    ParameterError
        If a joint's intersection is empty.
    """
    out = {}
    for name, (lo, hi) in limits.items():
        if urdf_limits and name in urdf_limits:
            ulo, uhi = urdf_limits[name]
            lo, hi = max(lo, float(ulo)), min(hi, float(uhi))
        if not lo < hi:
            raise ParameterError(f'joint {name!r}: the YAML and URDF limits do not overlap '
                                 f'({limits[name]} vs {urdf_limits[name]})')
        out[name] = (float(lo), float(hi))
    return out


def step_toward(current: Mapping[str, float], goal: Mapping[str, float],
                max_step) -> tuple:
    """Move every joint of ``current`` at most ``max_step`` rad toward ``goal``.

    ``max_step`` is one value (rad) or a mapping joint name -> rad.

    Returns
    -------
    positions : dict
        The next positions (rad).
    reached : bool
        Whether every joint is now at its goal.
    """
    nxt = {}
    for name, q in current.items():
        g = goal.get(name, q)
        step = max_step[name] if isinstance(max_step, Mapping) else max_step
        nxt[name] = q + min(max(g - q, -step), step)
    reached = all(abs(goal.get(n, q) - q) <= 1e-12 for n, q in nxt.items())
    return nxt, reached


class SafetyFilter:
    """Clamp, rate-limit and sanitise joint commands.

    Parameters
    ----------
    limits : dict
        Joint name -> ``(lower, upper)`` in rad.
    max_velocity : dict or float
        Joint name -> rad/s (or one value for all).
    period_s : float
        The command period: a step moves at most ``max_velocity * period_s``.
    urdf_limits : dict, optional
        Joint name -> ``(lower, upper)`` from the URDF; intersected with ``limits``.
    """

    def __init__(self, limits: Mapping[str, tuple], max_velocity, period_s: float, *,
                 urdf_limits: Optional[Mapping] = None):
        if not period_s > 0:
            raise ParameterError(f'period_s={period_s} must be > 0 (the command period, s)')
        self.limits = merge_limits(limits, urdf_limits)
        if isinstance(max_velocity, numbers.Real):
            max_velocity = {n: float(max_velocity) for n in self.limits}
        self.max_step = {n: float(max_velocity[n]) * period_s for n in self.limits}
        self.period_s = float(period_s)
        self.target = {n: min(max(0.0, lo), hi) for n, (lo, hi) in self.limits.items()}
        self.rejected = 0

    def reset(self, positions: Mapping[str, float]) -> None:
        """Start from ``positions`` (e.g. the measured ones); they are clamped to the limits."""
        for name, q in positions.items():
            if name in self.limits and _finite(q):
                lo, hi = self.limits[name]
                self.target[name] = min(max(float(q), lo), hi)

    def _reject(self, what: str) -> None:
        self.rejected += 1
        warnings.warn(f'rejected joint command {what}; keeping the last safe target',
                      stacklevel=3)

    def __call__(self, command: Mapping[str, float]) -> dict:
        """Return the safe target of every joint (rad) after applying ``command``."""
        for name, q in command.items():
            if name not in self.limits:
                self._reject(f'for unknown joint {name!r} (known: {sorted(self.limits)})')
                continue
            if not _finite(q) or abs(float(q)) > HUGE_RAD:
                self._reject(f'{name}={q!r} (need a finite angle in rad)')
                continue
            lo, hi = self.limits[name]
            goal = min(max(float(q), lo), hi)
            last, step = self.target[name], self.max_step[name]
            self.target[name] = min(max(goal, last - step), last + step)
        return dict(self.target)


def _finite(q) -> bool:
    return isinstance(q, numbers.Real) and not isinstance(q, bool) and math.isfinite(q)


class Watchdog:
    """Fires when :meth:`feed` has not been called for ``timeout_s`` seconds."""

    def __init__(self, timeout_s: float, clock: Callable[[], float] = time.monotonic):
        if not timeout_s > 0:
            raise ParameterError(f'watchdog timeout_s={timeout_s} must be > 0')
        self.timeout_s = float(timeout_s)
        self.clock = clock
        self.last = clock()

    def feed(self) -> None:
        """Note that a command arrived now."""
        self.last = self.clock()

    def expired(self) -> bool:
        """Whether no command arrived for ``timeout_s``."""
        return self.clock() - self.last > self.timeout_s


class ArmSupervisor:
    """Commands in, safe goals out: the safety layer between a command stream and the arm.

    Parameters
    ----------
    arm : DynamixelArm or alike
        Has ``joints``, ``read_state()``, ``write_positions(dict)``, ``set_torque(bool)``.
    config : ArmConfig
        Limits, velocities, rest pose, watchdog and shutdown settings.
    urdf_limits : dict, optional
        Joint name -> ``(lower, upper)`` rad, intersected with the YAML limits.
    clock, sleep : callables
        Time source and sleep (replaceable in tests).

    Attributes
    ----------
    mode : str
        ``'idle'``, ``'following'``, ``'returning'`` (watchdog: going to rest),
        ``'relaxed'`` (torque off) or ``'holding'`` (at rest, torque on).
    faults : dict
        Joint name -> decoded hardware errors of the last read.
    """

    def __init__(self, arm, config, *, urdf_limits: Optional[Mapping] = None,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self.arm = arm
        self.config = config
        self.clock, self.sleep = clock, sleep
        limits = {j.name: (j.lower, j.upper) for j in config.joints}
        vmax = {j.name: j.max_velocity for j in config.joints}
        self.filter = SafetyFilter(limits, vmax, config.command_period_s,
                                   urdf_limits=urdf_limits)
        self.rest = {n: min(max(q, self.filter.limits[n][0]), self.filter.limits[n][1])
                     for n, q in config.rest_pose().items()}
        self.watchdog = Watchdog(config.watchdog_s, clock)
        self.mode = 'idle'
        self.faults = {}
        self.state = None
        self._returning_since = 0.0
        self._missing = set()
        self._lock = threading.Lock()

    @property
    def rest_step(self) -> dict:
        """Joint name -> largest step (rad) of a slow move to rest.

        ``rest_velocity * command_period_s``, but never more than the joint's own limit.
        """
        return {n: min(self.config.rest_velocity * self.config.command_period_s, step)
                for n, step in self.filter.max_step.items()}

    def start(self) -> None:
        """Begin from the measured pose, torque on, and follow commands."""
        self.state = self.arm.read_state()
        self.filter.reset(self.rest)
        self.filter.reset(self.state.position)
        self._missing = set(getattr(self.state, 'missing', ()))
        self.arm.write_positions(self.filter.target)
        self.arm.set_torque(True)
        self.watchdog.feed()
        self.mode = 'following'

    def command(self, positions: Mapping[str, float]) -> dict:
        """Filter a command of joint name -> rad, and return the safe target it becomes."""
        with self._lock:
            if self.mode == 'relaxed':
                self.start()
            self.mode = 'following'
            self.watchdog.feed()
            return self.filter(positions)

    def step(self):
        """Do one control period: watchdog, write the target, read the state; return it.

        When the watchdog has fired, the target moves toward rest by ``rest_step`` a period;
        once the measured pose is within ``rest_tolerance`` of rest (or after
        ``shutdown_timeout_s``), the arm relaxes or holds as ``on_watchdog`` says.
        """
        with self._lock:
            reached = False
            if self.mode in ('following', 'returning') and self.watchdog.expired():
                if self.mode == 'following':
                    logger.warning('no command for %.2f s: moving slowly to rest',
                                   self.config.watchdog_s)
                    self._returning_since = self.clock()
                self.mode = 'returning'
                target, reached = step_toward(self.filter.target, self.rest, self.rest_step)
                self.filter.target.update(target)
            if self.mode in ('following', 'returning', 'holding'):
                self.arm.write_positions(self.filter.target)
            self.state = self.arm.read_state()
            self._resync_returned(self.state)
            self._check_faults(self.state)
            if reached and (self._near_rest(self.state) or self.clock() - self._returning_since
                            > self.config.shutdown_timeout_s):
                self._at_rest(self.config.on_watchdog)
            return self.state

    def _resync_returned(self, state) -> None:
        """Restart the rate limit of a servo that answers again from where it really is."""
        missing = set(getattr(state, 'missing', ()))
        back = {n: state.position[n] for n in self._missing - missing if n in state.position}
        if back:
            self.filter.reset(back)
            logger.info('joints %s are back: following from their measured pose',
                        sorted(back))
        self._missing = missing

    def _near_rest(self, state) -> bool:
        return all(abs(state.position.get(n, q) - q) <= self.config.rest_tolerance
                   for n, q in self.rest.items())

    def _at_rest(self, how: str) -> None:
        if how == 'relax':
            self.arm.set_torque(False)
            self.mode = 'relaxed'
            logger.info('at rest: torque off')
        else:
            self.mode = 'holding'
            logger.info('at rest: holding')

    def _check_faults(self, state) -> None:
        faults = {}
        for name, bits in getattr(state, 'hardware_error', {}).items():
            if bits:
                faults[name] = decode_hardware_error(bits, self.arm.family(name)
                                                     if hasattr(self.arm, 'family') else 'X')
                if self.faults.get(name) != faults[name]:
                    logger.error('joint %s: hardware error %s', name, ', '.join(faults[name]))
        self.faults = faults

    def shutdown(self) -> None:
        """Move slowly to rest (bounded by ``shutdown_timeout_s``), then relax or hold."""
        with self._lock:
            if self.mode in ('idle', 'relaxed'):
                if self.config.on_shutdown == 'relax':
                    self.arm.set_torque(False)
                    self.mode = 'relaxed'
                return
            deadline = self.clock() + self.config.shutdown_timeout_s
            period = self.config.command_period_s
            reached = False
            while self.clock() < deadline:
                target, reached_target = step_toward(self.filter.target, self.rest,
                                                     self.rest_step)
                self.filter.target.update(target)
                try:
                    self.arm.write_positions(target)
                    state = self.arm.read_state()
                except Exception as exc:  # the bus is failing: relax below anyway
                    logger.error('slow move to rest failed: %s', exc)
                    break
                if reached_target and self._near_rest(state):
                    reached = True
                    break
                self.sleep(period)
            if not reached:
                logger.warning('the arm did not reach rest within %.1f s',
                               self.config.shutdown_timeout_s)
            self._at_rest(self.config.on_shutdown)

    def run(self, stop: Optional[threading.Event] = None, *,
            handle_signals: bool = True) -> None:
        """Run :meth:`step` every command period until ``stop`` is set, then shut down.

        With ``handle_signals`` (and in the main thread), SIGINT and SIGTERM set ``stop``
        instead of raising in the middle of a bus transaction, so that the slow move to rest
        and the torque off of :meth:`shutdown` always happen.
        """
        stop = threading.Event() if stop is None else stop
        old = {}
        if handle_signals and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, lambda *_: stop.set())
        period = self.config.command_period_s
        try:
            nxt = self.clock()
            while not stop.is_set():
                self.step()
                nxt += period
                self.sleep(max(0.0, nxt - self.clock()))
        finally:
            try:
                self.shutdown()
            finally:
                for sig, handler in old.items():
                    signal.signal(sig, handler)
