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

"""A message's stamp against the time it arrived: another clock, or a chain behind its lag.

The nodes give the stamp and the arrival time (ROS time); these decide (no ROS here):

- :class:`Restamper`: a stamp further than :data:`FOREIGN_CLOCK_S` from its arrival is on
  another clock (a capture node stamping with a monotonic clock gave trajectories 1.8e9 s
  in the past, and the player dropped every one). With ``stamp_source='header'`` that is
  warned about once and the stamps are moved onto ROS time; ``'arrival'`` always does it.
  Either way a stream keeps the spacing of its header stamps (one offset, set by the chunk
  that showed it), so that gaps in them are still seen.
- :class:`LagGuard`: data that arrives later than the chain's lag behind its stamp has its
  motion due before it can be computed (under load the chain fell from 1 s to 9 s behind,
  and every trajectory came too late). That is warned about once per episode; a backlog
  (more than :data:`SKIP_LAGS` lags late) is skipped until the data arriving is within the
  lag again, warned about and counted, so nothing is dropped silently, and the next data
  starts a new stream at the present.
- :class:`TrajectoryArrival`: when an arriving trajectory plays (the player node's): at its
  stamp plus the playout delay, at once when unstamped, re-stamped by a :class:`Restamper`;
  refused when it would start more than :data:`MAX_AHEAD_S` from now, dropped when it ended
  before it arrived, late when it plays from now on instead of from its start; all counted,
  and told in the log too: a one-line warning at most once per ``warn_period_s`` that counts
  every late and dropped trajectory since the last one (none goes untold; the one-liner
  waiting is given by :meth:`TrajectoryArrival.pending_warning` once the period is over).
"""

from dataclasses import dataclass

from gesture_synth.errors import ParameterError
from gesture_synth.timing import WARN_PERIOD_S

#: A stamp this far from its arrival [s] is on another clock: the chain's own delays are
#: seconds (lag_s is at most 10 s), a foreign clock's offset is hours to decades.
FOREIGN_CLOCK_S = 60.0
STAMP_SOURCES = ('header', 'arrival')


class Restamper:
    """Moves stamps of another clock onto ROS time (see the module doc); times in seconds.

    A stamp of 0 (unstamped) is left alone: the node times it by its samples.
    """

    def __init__(self, source: str = 'header', what: str = 'header.stamp'):
        if source not in STAMP_SOURCES:
            raise ParameterError(f'stamp_source={source!r} must be one of '
                                 f'{", ".join(STAMP_SOURCES)}.')
        self.source, self.what = source, what
        self.offset_s = None            # added to header stamps; None: they are used as is
        self.restamped = 0              # stamps moved
        self.warned = False

    def restamp(self, stamp_s: float, arrival_s: float) -> tuple:
        """Return (stamp to use, a warning the first time a foreign clock is seen, or '')."""
        if stamp_s <= 0.0:
            return stamp_s, ''
        off = abs(stamp_s + (self.offset_s or 0.0) - arrival_s)
        far = abs(stamp_s - arrival_s) > FOREIGN_CLOCK_S
        if self.source == 'header' and not far:
            self.offset_s = None        # back on ROS time
            return stamp_s, ''
        if self.offset_s is None or off > FOREIGN_CLOCK_S:
            self.offset_s = arrival_s - stamp_s
        self.restamped += 1
        warning = ''
        if self.source == 'header' and not self.warned:
            self.warned = True
            warning = (f'{self.what} is {stamp_s - arrival_s:+.6g} s from ROS time (another '
                       'clock?): re-stamped on arrival from now on (stamp_source:=arrival '
                       'says so and silences this)')
        return stamp_s + self.offset_s, warning


@dataclass
class LagStep:
    """What to do with one piece of data.

    ``skip`` it; ``resume`` after a skip (start a new stream with it); ``warning`` once per
    episode; ``late_s`` how late it arrived [s].
    """

    skip: bool
    resume: bool
    late_s: float
    warning: str = ''


#: Data more than this many lag_s late is skipped (a backlog); between 1 and this many it
#: plays late with a warning: a host whose steady delay is near lag_s (1.0-1.3 s at load 32
#: here, lag_s 1 s) skipped a whole utterance with the skip starting at lag_s.
SKIP_LAGS = 1.5


class LagGuard:
    """Warns when data comes later than its lag; skips a backlog (see the module doc).

    Data ending at stamp ``end_s`` that arrives at ``now_s`` is ``now_s - end_s`` late. More
    than ``lag_s`` late is behind (its motion comes late): warned about once per episode.
    More than :data:`SKIP_LAGS` × ``lag_s`` late starts skipping, which ends with the first
    data at most ``lag_s`` late (caught up: its motion can be on time again). Data further
    than :data:`FOREIGN_CLOCK_S` from now is on another clock (:class:`Restamper`'s
    business) and is never skipped.
    """

    def __init__(self, lag_s: float):
        if not lag_s > 0.0:
            raise ParameterError(f'lag_s={lag_s!r} must be > 0 s.')
        self.lag_s = float(lag_s)
        self.skipping = False
        self.behind = False             # more than lag_s late now
        self.skipped_s = 0.0            # seconds of data skipped, in all
        self.episodes = 0               # times the chain skipped data to catch up
        self.late_episodes = 0          # times it fell behind its lag
        self.worst_s = 0.0              # latest arrival seen [s]
        self.late_s = 0.0               # lateness of the last data [s]
        self.longest_catch_up_s = 0.0   # longest time from skipping to caught up [s]
        self._behind_since = None       # arrival time of the first data skipped [s]

    def observe(self, end_s: float, duration_s: float, now_s: float) -> LagStep:
        """Decide for data of ``duration_s`` ending at stamp ``end_s``, arriving at ``now_s``."""
        late = float(now_s) - float(end_s)
        if abs(late) > FOREIGN_CLOCK_S:
            return LagStep(False, False, late)     # another clock: its lateness is unknown
        self.late_s, self.worst_s = late, max(self.worst_s, late)
        if self.skipping:
            if late <= self.lag_s:
                self.skipping = self.behind = False
                self.longest_catch_up_s = max(self.longest_catch_up_s,
                                              float(now_s) - self._behind_since)
                return LagStep(False, True, late)
            self.skipped_s += duration_s
            return LagStep(True, False, late)
        if late > SKIP_LAGS * self.lag_s:
            self.skipping, self.behind, self.episodes = True, True, self.episodes + 1
            self._behind_since = float(now_s)
            self.skipped_s += duration_s
            return LagStep(True, False, late, (
                f'the chain is {late:.2f} s behind its data, more than {SKIP_LAGS:g} x '
                f'lag_s={self.lag_s:g} s: skipping data until it is caught up to now '
                f'(episode {self.episodes}, {self.skipped_s:.2f} s skipped so far)'))
        if late <= self.lag_s:
            self.behind = False
            return LagStep(False, False, late)
        if self.behind:
            return LagStep(False, False, late)
        self.behind, self.late_episodes = True, self.late_episodes + 1
        return LagStep(False, False, late, (
            f'the chain is {late:.2f} s behind its data, more than lag_s={self.lag_s:g} s: '
            f'its motion comes late (beyond {SKIP_LAGS:g} x lag_s it skips to catch up)'))


#: A trajectory may start at most this long after it arrives [s] (lag_s is at most 10 s);
#: one further ahead is refused, one further in the past is on another clock (re-stamped).
MAX_AHEAD_S = 60.0


@dataclass
class TrajectoryStart:
    """When one arriving trajectory plays.

    ``start_s`` of its first point [s, ROS time]; ``play`` False when it ended before it
    arrived (``ended_s`` before, [s]); ``late`` when it starts before it arrived (it plays
    from now on); ``warning`` the restamper's, the first time a foreign clock is seen;
    ``late_warning`` the throttled one-liner on late and dropped trajectories, or ''.
    """

    start_s: float
    play: bool
    late: bool
    ended_s: float = 0.0
    warning: str = ''
    late_warning: str = ''


def _trajectories(n: int) -> str:
    return f'{n} trajectory' if n == 1 else f'{n} trajectories'


class TrajectoryArrival:
    """Decides when arriving trajectories play (see the module doc), and counts them.

    Parameters
    ----------
    delay_s : float
        Every stamped trajectory plays this long after its stamp [s] (the playout delay).
    stamp_source, what : str
        :class:`Restamper`'s.
    warn_period_s : float
        Shortest time between two warnings on late or dropped trajectories [s]; each one
        counts all since the last, so a throttled one is told in the next.

    ``stats`` counts ``trajectories`` (played or dropped), ``late``, ``expired`` (dropped)
    and ``bad``: the caller's count of messages it could not read or that :meth:`arrive`
    refused.
    """

    def __init__(self, delay_s: float = 0.0, stamp_source: str = 'header',
                 what: str = 'header.stamp', warn_period_s: float = WARN_PERIOD_S):
        self.delay_s = float(delay_s)
        self.restamper = Restamper(stamp_source, what)
        if not warn_period_s >= 0.0:
            raise ParameterError(f'warn_period_s={warn_period_s!r} must be >= 0 s.')
        self.warn_period_s = float(warn_period_s)
        self.stats = {'trajectories': 0, 'late': 0, 'expired': 0, 'bad': 0}
        self._reported = dict(self.stats)
        self._warned_at = None          # arrival time of the last late warning [s]
        self._untold = self._no_lateness()

    @staticmethod
    def _no_lateness() -> dict:
        return {'late': 0, 'late_s': 0.0, 'expired': 0, 'ended_s': 0.0}

    def _note(self, now_s: float, late_s: float = 0.0, ended_s: float = None) -> str:
        """Count one late (``late_s`` behind its start) or dropped trajectory; warn if due."""
        u = self._untold
        if ended_s is None:
            u['late'] += 1
            u['late_s'] = max(u['late_s'], late_s)
        else:
            u['expired'] += 1
            u['ended_s'] = max(u['ended_s'], ended_s)
        return self.pending_warning(now_s)

    def pending_warning(self, now_s: float) -> str:
        """Return the one-liner on the late and dropped not yet told, if it is due; else ''.

        Due when some are untold and ``warn_period_s`` has passed since the last warning
        (at ``now_s``, the caller's clock: ROS time in the node, any clock in a test).
        """
        u = self._untold
        if not (u['late'] or u['expired']):
            return ''
        if self._warned_at is not None and now_s - self._warned_at < self.warn_period_s:
            return ''
        since = '' if self._warned_at is None else ' since the last warning'
        self._warned_at, self._untold = float(now_s), self._no_lateness()
        parts = []
        if u['late']:
            parts.append(f'{_trajectories(u["late"])} late (up to {u["late_s"]:.3f} s after '
                         'the start: played from arrival on)')
        if u['expired']:
            parts.append(f'{_trajectories(u["expired"])} dropped (ended up to '
                         f'{u["ended_s"]:.3f} s before arrival)')
        return (f'{" and ".join(parts)}{since}: the chain is later than the playout delay '
                f'delay_s={self.delay_s:g} s (counted on diagnostics)')

    def report(self) -> tuple:
        """Return (warn, message) for a status now: warn if some came late since the last.

        The message counts the late and the expired (too late to play) since the last
        report, or says 'on time'.
        """
        late = {k: self.stats[k] - self._reported[k] for k in ('late', 'expired')}
        self._reported = dict(self.stats)
        if not any(late.values()):
            return False, 'on time'
        return True, f'{late["late"]} trajectories late, {late["expired"]} too late to play'

    def arrive(self, stamp_s: float, duration_s: float, now_s: float) -> TrajectoryStart:
        """Decide for a trajectory of ``duration_s`` stamped ``stamp_s`` (0: none) at ``now_s``.

        ParameterError when it would start more than :data:`MAX_AHEAD_S` after now.
        """
        start = now_s if stamp_s == 0.0 else stamp_s + self.delay_s
        if start - now_s > MAX_AHEAD_S:
            raise ParameterError(f'JointTrajectory header.stamp is {start - now_s:.0f} s '
                                 f'ahead of now; at most {MAX_AHEAD_S:g} s.')
        start, warning = self.restamper.restamp(start, now_s)
        self.stats['trajectories'] += 1
        end = start + duration_s
        if end < now_s:
            self.stats['expired'] += 1
            return TrajectoryStart(start, False, False, now_s - end, warning,
                                   self._note(now_s, ended_s=now_s - end))
        late = start < now_s
        self.stats['late'] += late
        return TrajectoryStart(start, True, late, warning=warning,
                               late_warning=self._note(now_s, now_s - start) if late else '')
