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

"""Safety of servo arms: limits, rate limits, rejection, watchdog, safe shutdown.

It runs on any :class:`~gesture_synth.robot.arm.ServoArm` and knows no servo brand: what a
bus has or lacks (a servo-side bus watchdog, how its hardware-error bits are named) the arm
says. Pure pieces, testable without a bus:

- :class:`SafetyFilter` keeps two poses: the *goal* that commands ask for and the *target*
  last commanded to the servos. A command (a mapping joint name -> rad) only changes the
  goal: NaN, inf, huge or non-numeric values are rejected with a warning (the joint keeps
  its goal); a name that no servo drives is named once, then ignored (a URDF has joints
  without servos, and joint_states names them at every tick); the rest is clamped to the
  joint limits (the configuration's, intersected with the URDF's when given). Once a control
  period the target steps toward the goal by at most ``max_velocity * min(dt, period)``,
  ``dt`` the time since the last write, so no flood, second publisher or timer jitter moves
  a goal faster.
- :class:`Watchdog` says when commands have stopped for ``watchdog_s``.
- :func:`step_toward` is one step of a slow move (to the rest pose).

:class:`ArmSupervisor` puts them around a :class:`~gesture_synth.robot.arm.ServoArm`: it
follows commands each period, goes slowly to rest when the watchdog fires and then relaxes
(torque off) or holds, and on shutdown moves slowly to rest before torque off (or holds). A
command that is rejected as a whole never feeds the watchdog nor switches the torque on; a
servo whose own bus watchdog fired is cleared and followed on from where it stopped.

The host's exit paths all end in :meth:`ArmSupervisor.shutdown` (:meth:`ArmSupervisor.run`:
SIGINT, SIGTERM, an exception in the loop; the node: deactivate, shutdown, Ctrl-C). What
no host code can cover, a SIGKILL or a crash of the machine, is left to the servos' bus
watchdog where the arm has one (``arm.bus_watchdog_s``); where it has none (None), the
servos hold their last goal with the torque on until power or a new host process (which
starts from the measured pose) takes over.
"""

from __future__ import annotations

import logging
import math
import numbers
import signal
import threading
import time
import warnings
from typing import Callable, Iterable, Mapping, Optional, Protocol, Sequence

from gesture_synth.errors import GestureSynthError, ParameterError
from gesture_synth.robot.arm import ServoArm

logger = logging.getLogger(__name__)

HUGE_RAD = 100.0  # |q| beyond this is garbage, not an out-of-range wish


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
    """Sanitise joint commands into a goal; step the commanded target toward it.

    Parameters
    ----------
    limits : dict
        Joint name -> ``(lower, upper)`` in rad.
    max_velocity : dict or float
        Joint name -> rad/s (or one value for all).
    period_s : float
        The control period: a step moves at most ``max_velocity * period_s``.
    urdf_limits : dict, optional
        Joint name -> ``(lower, upper)`` from the URDF; intersected with ``limits``.
    ignored : iterable of str, optional
        Joint names that no servo drives, known at start (the URDF's others): ignored in
        commands without a warning.

    Attributes
    ----------
    goal : dict
        Joint name -> rad that the commands ask for (within the limits).
    target : dict
        Joint name -> rad last commanded to the servos (:meth:`commit`).
    ignored : set
        Names that commands may carry and no servo drives: the ``ignored`` given, and each
        unknown name after the one warning that names it.
    """

    def __init__(self, limits: Mapping[str, tuple], max_velocity, period_s: float, *,
                 urdf_limits: Optional[Mapping] = None, ignored: Iterable[str] = ()):
        if not period_s > 0:
            raise ParameterError(f'period_s={period_s} must be > 0 (the command period, s)')
        self.limits = merge_limits(limits, urdf_limits)
        if isinstance(max_velocity, numbers.Real):
            max_velocity = {n: float(max_velocity) for n in self.limits}
        self.max_velocity = {n: float(max_velocity[n]) for n in self.limits}
        self.max_step = {n: v * period_s for n, v in self.max_velocity.items()}
        self.period_s = float(period_s)
        self.target = {n: min(max(0.0, lo), hi) for n, (lo, hi) in self.limits.items()}
        self.goal = dict(self.target)
        self.ignored = set(ignored) - set(self.limits)
        self.rejected = 0

    def clamp(self, name: str, q: float) -> float:
        """Return ``q`` (rad) clamped to joint ``name``'s limits."""
        lo, hi = self.limits[name]
        return min(max(float(q), lo), hi)

    def reset(self, positions: Mapping[str, float], *, goal: bool = False) -> None:
        """Take ``positions`` (e.g. the measured ones, clamped) as the commanded target.

        With ``goal``, they become the goal too (stand still until commanded).
        """
        for name, q in positions.items():
            if name in self.limits and _finite(q):
                self.target[name] = self.clamp(name, q)
                if goal:
                    self.goal[name] = self.target[name]

    def _reject(self, what: str, then: str = 'keeping the last safe goal') -> None:
        self.rejected += 1
        warnings.warn(f'rejected joint command {what}; {then}', stacklevel=3)

    def sanitise(self, command: Mapping[str, float]) -> dict:
        """Return the valid part of ``command``, clamped to the limits (rejects warn).

        A name no servo drives warns the first time only, then joins :attr:`ignored`.
        """
        valid = {}
        for name, q in command.items():
            if name in self.ignored:
                continue
            if name not in self.limits:
                self.ignored.add(name)
                self._reject(f'for unknown joint {name!r} (driven: {sorted(self.limits)})',
                             'it is ignored from now on')
            elif not _finite(q) or abs(float(q)) > HUGE_RAD:
                self._reject(f'{name}={q!r} (need a finite angle in rad)')
            else:
                valid[name] = self.clamp(name, q)
        return valid

    def want(self, command: Mapping[str, float]) -> dict:
        """Sanitise ``command`` and make its valid part the goal; return that part."""
        valid = self.sanitise(command)
        self.goal.update(valid)
        return valid

    def next_target(self, dt: float, goal: Optional[Mapping[str, float]] = None,
                    max_velocity: Optional[float] = None) -> dict:
        """Return the target one step toward ``goal`` (default :attr:`goal`), not committed.

        A step moves a joint at most ``v * min(dt, period_s)``, ``v`` its velocity limit
        (or ``max_velocity`` where that is lower), ``dt`` the time since the last write: a
        late period does not catch up, an early one moves less.
        """
        goal = self.goal if goal is None else goal
        dt = min(max(float(dt), 0.0), self.period_s) if math.isfinite(dt) else 0.0
        out = {}
        for name, last in self.target.items():
            v = self.max_velocity[name]
            if max_velocity is not None:
                v = min(v, float(max_velocity))
            step = v * dt
            out[name] = min(max(goal.get(name, last), last - step), last + step)
        return out

    def commit(self, target: Mapping[str, float]) -> None:
        """Note that ``target`` was written to the servos: the next step starts from it."""
        self.target.update(target)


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


class JointLimits(Protocol):
    """One joint as the supervisor reads it: name, limits (rad), velocity limit (rad/s)."""

    name: str
    lower: float
    upper: float
    max_velocity: float


class SafetySettings(Protocol):
    """What :class:`ArmSupervisor` reads of an arm configuration (any driver's).

    :class:`~gesture_synth.robot.dynamixel.config.ArmConfig` is one; the meanings are those
    of ``config/dynamixel.yaml``.
    """

    joints: Sequence[JointLimits]
    command_period_s: float
    watchdog_s: float
    on_watchdog: str
    on_shutdown: str
    rest_velocity: float
    rest_tolerance: float
    shutdown_timeout_s: float

    @property
    def names(self) -> tuple:
        """Joint names in configuration order."""

    def rest_pose(self) -> dict:
        """Return ``{joint name: rest angle (rad)}``."""


class ArmSupervisor:
    """Commands in, safe goals out: the safety layer between a command stream and the arm.

    Parameters
    ----------
    arm : ServoArm
        Any servo arm (:class:`~gesture_synth.robot.arm.ServoArm`).
    config : SafetySettings
        Limits, velocities, rest pose, watchdog and shutdown settings.
    urdf_limits : dict, optional
        Joint name -> ``(lower, upper)`` rad, intersected with the YAML limits.
    ignored : iterable of str, optional
        Joint names no servo drives (:class:`SafetyFilter`'s ``ignored``).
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

    def __init__(self, arm: ServoArm, config: SafetySettings, *,
                 urdf_limits: Optional[Mapping] = None, ignored: Iterable[str] = (),
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not isinstance(arm, ServoArm):
            missing = [n for n in ('joints', 'missing', 'bus_watchdog_s', 'read_state',
                                   'write_positions', 'set_torque', 'clear_bus_watchdog',
                                   'fault_names') if not hasattr(arm, n)]
            raise ParameterError(f'{type(arm).__name__} is not a ServoArm: it lacks {missing}')
        self.arm = arm
        self.config = config
        self.clock, self.sleep = clock, sleep
        limits = {j.name: (j.lower, j.upper) for j in config.joints}
        vmax = {j.name: j.max_velocity for j in config.joints}
        self.filter = SafetyFilter(limits, vmax, config.command_period_s,
                                   urdf_limits=urdf_limits, ignored=ignored)
        self.rest = {n: min(max(q, self.filter.limits[n][0]), self.filter.limits[n][1])
                     for n, q in config.rest_pose().items()}
        self.watchdog = Watchdog(config.watchdog_s, clock)
        self.mode = 'idle'
        self.faults = {}
        self.state = None
        self._returning_since = 0.0
        self._last_write = clock()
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
        self.filter.reset(self.rest, goal=True)
        self.filter.reset(self.state.position, goal=True)
        self._missing = set(self.state.missing)
        self.arm.write_positions(self.filter.target)
        self._last_write = self.clock()
        self.arm.set_torque(True)
        self.watchdog.feed()
        self.mode = 'following'

    def command(self, positions: Mapping[str, float]) -> dict:
        """Set the goal from the valid part of ``positions`` (joint -> rad); return that part.

        Nothing moves here: :meth:`step` moves the target toward the goal once a period. A
        command with nothing valid in it (unknown names, NaN) changes nothing: it neither
        feeds the watchdog nor switches the torque on.
        """
        with self._lock:
            valid = self.filter.sanitise(positions)
            if not valid:
                return {}
            if self.mode == 'relaxed':
                self.start()
            self.mode = 'following'
            self.watchdog.feed()
            self.filter.goal.update(valid)
            return valid

    def step(self):
        """Do one control period: watchdog, write the target, read the state; return it.

        The target moves toward the goal by at most one period's step. When the watchdog
        has fired, the goal is the rest pose and the speed ``rest_velocity``; once the
        measured pose is within ``rest_tolerance`` of rest (or after ``shutdown_timeout_s``),
        the arm relaxes or holds as ``on_watchdog`` says.
        """
        with self._lock:
            reached = False
            if self.mode in ('following', 'returning') and self.watchdog.expired():
                if self.mode == 'following':
                    logger.warning('no command for %.2f s: moving slowly to rest',
                                   self.config.watchdog_s)
                    self._returning_since = self.clock()
                self.mode = 'returning'
                self.filter.goal.update(self.rest)
            if self.mode in ('following', 'returning', 'holding'):
                speed = self.config.rest_velocity if self.mode == 'returning' else None
                reached = self._write_step(speed)
            self.state = self.arm.read_state()
            self._resync_returned(self.state)
            self._recover_bus_watchdog(self.state)
            self._check_faults(self.state)
            if reached and self.mode == 'returning' and (
                    self._near_rest(self.state)
                    or self.clock() - self._returning_since > self.config.shutdown_timeout_s):
                self._at_rest(self.config.on_watchdog)
            return self.state

    def _write_step(self, max_velocity: Optional[float] = None) -> bool:
        """Write one step toward the goal; return whether the target is now the goal.

        Only what the servos were sent is committed: a joint the driver skips (marked
        missing, also when that happened after the last state read) keeps the last goal it
        heard, so its next step starts there; a target run on unsent was a jump of two or
        more steps when the servo came back.
        """
        now = self.clock()
        target = self.filter.next_target(now - self._last_write, max_velocity=max_velocity)
        skipped = set(self.arm.missing)
        self._missing |= skipped & set(target)      # resynced from its measured pose later
        self.arm.write_positions(target)
        self.filter.commit({n: q for n, q in target.items() if n not in skipped})
        self._last_write = now
        return all(abs(self.filter.goal[n] - q) <= 1e-12 for n, q in target.items())

    def _recover_bus_watchdog(self, state) -> None:
        """Clear servos whose Bus Watchdog fired; follow on from where they stopped."""
        tripped = [n for n in state.watchdog_tripped if n in state.position]
        if not tripped:
            return
        logger.warning('joints %s: their bus watchdog stopped them (no packet for %s s); '
                       'clearing it and following on from the measured pose', tripped,
                       self.arm.bus_watchdog_s)
        self.arm.clear_bus_watchdog(tripped)
        self.filter.reset({n: state.position[n] for n in tripped})

    def _resync_returned(self, state) -> None:
        """Restart the rate limit of a servo that answers again from where it really is."""
        missing = set(state.missing)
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
            try:
                self.arm.set_torque(False)
            except GestureSynthError as exc:
                logger.error('torque off: %s', exc)
                raise
            self.mode = 'relaxed'
            logger.info('at rest: torque off')
        else:
            self.mode = 'holding'
            logger.info('at rest: holding')

    def _check_faults(self, state) -> None:
        faults = {}
        for name, bits in state.hardware_error.items():
            if bits:
                faults[name] = self.arm.fault_names(name, bits)
                if self.faults.get(name) != faults[name]:
                    logger.error('joint %s: hardware error %s', name, ', '.join(faults[name]))
        self.faults = faults

    def shutdown(self) -> None:
        """Move slowly to rest (bounded by ``shutdown_timeout_s``), then relax or hold.

        Raises
        ------
        GestureSynthError
            When relaxing, naming the servos whose torque off could not be confirmed (the
            driver's error, e.g. :class:`~gesture_synth.errors.DynamixelError`).
        """
        with self._lock:
            if self.mode in ('idle', 'relaxed'):
                if self.config.on_shutdown == 'relax':
                    self._at_rest('relax')
                return
            deadline = self.clock() + self.config.shutdown_timeout_s
            period = self.config.command_period_s
            self.filter.goal.update(self.rest)
            reached = False
            while self.clock() < deadline:
                try:
                    reached_target = self._write_step(self.config.rest_velocity)
                    state = self.arm.read_state()
                    self._resync_returned(state)
                    self._recover_bus_watchdog(state)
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
