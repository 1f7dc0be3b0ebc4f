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

"""Benchmark: a long seeded fuzz of the say surface of speech_gestures (issue 24).

speech_gestures (espeak-ng) and player_node run as processes of their own (real rclpy, real
DDS); this process attacks the say surface in rounds with the families of
``test/say_fuzz.py`` (the driver the CI fuzz uses): hostile text, voice and PCM goals, goal
floods, cancel before accept, interrupt storms, say_text and say_cancel floods; after every
round a plain goal must be said whole. Printed per family: goals (or messages) sent,
accepted, rejected, how the accepted ones ended, ends without a one-line message; then
crashes (the node died: it is started again), hangs (a plain goal not said within 60 s),
the node's peak RSS (VmHWM; target <= 600 MB), espeak-ng processes left after each round,
audio stamps that do not increase, joint_states out of the URDF limits or over its velocity.

Usage: ``python benchmarks/bench_say_fuzz.py [--quick]`` (quick: one round of 245
goals, the CI smoke run; full: rounds until 10,000 goals).
"""

import argparse
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional

import numpy as np

from bench_fuzz import peak_rss_mb
from ros_graph import spawn, spinning, wait

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))          # the shared fuzz driver
URDF = REPO / 'urdf' / 'avatar.urdf'
NAMESPACE = f'/say_fuzz_{os.getpid()}'
SEED = 20161011
RATE_HZ = 50.0
RSS_TARGET_MB = 600.0
#: Goals (or messages) of each family in one round.
ROUND = {'variants': 20, 'flood': 200, 'cancel_before_accept': 20, 'interrupts': 5,
         'text_flood': 50, 'cancel_flood': 50}
GOAL_FAMILIES = ('variants', 'flood', 'cancel_before_accept', 'interrupts')


def _children(pid: int, name: str) -> List[int]:
    """Return the living processes called ``name`` below ``pid``."""
    from processes import descendants
    out = []
    for p in descendants(pid):
        try:
            if pathlib.Path(f'/proc/{p}/comm').read_text().strip() == name:
                out.append(p)
        except OSError:
            pass
    return out


class Node:
    """The say node and player processes: started, watched, restarted after a crash."""

    def __init__(self, domain: int, logdir: pathlib.Path):
        self.domain, self.log = domain, logdir / 'nodes.log'
        self.procs, self.crashes, self.rss_mb = {}, 0, 0.0

    def start(self) -> None:
        """Start what is not running."""
        with open(self.log, 'a') as log:
            for module, params in (('say_node', {'urdf': URDF}),
                                   ('player_node', {'urdf': URDF,
                                                    'publish_rate_hz': RATE_HZ})):
                if module not in self.procs or self.procs[module].poll() is not None:
                    self.procs[module] = spawn(module, params, NAMESPACE, self.domain, log)

    def look(self) -> bool:
        """Note the peak memory; count and restart a dead node; True if both were alive."""
        say = self.procs['say_node']
        self.rss_mb = float(np.nanmax([self.rss_mb, peak_rss_mb(say.pid)]))
        dead = [m for m, p in self.procs.items() if p.poll() is not None]
        if dead:
            self.crashes += len(dead)
            print(f'{dead} died; see {self.log}', file=sys.stderr)
            self.start()
        return not dead

    def stop(self) -> None:
        """SIGINT both; kill what does not stop."""
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in self.procs.values():
            try:
                p.wait(timeout=60)
            except subprocess.TimeoutExpired:       # a hang: kill it
                p.kill()
                p.wait()


def run_rounds(fuzz, node: Node, rng, goals: int) -> Dict:
    """Attack in rounds until ``goals`` goals are sent; return the per-family tallies."""
    tally = {f: {'sent': 0, 'accepted': 0, 'rejected': 0, 'bad_messages': 0,
                 'unanswered': 0, 'status': {}} for f in ROUND}
    out = {'rounds': 0, 'hangs': 0, 'left': 0, 'said': 0}
    while fuzz.counts['goals'] < goals:
        for family, n in ROUND.items():
            before = dict(fuzz.counts)
            status = dict(fuzz.status)
            method = getattr(fuzz, family)
            method(n) if family == 'cancel_flood' else method(rng, n)
            t = tally[family]
            t['sent'] += n
            for k in ('accepted', 'rejected', 'bad_messages', 'unanswered'):
                t[k] += fuzz.counts[k] - before[k]
            for k, v in fuzz.status.items():
                t['status'][k] = t['status'].get(k, 0) + v - status.get(k, 0)
        wait(lambda: not _children(node.procs['say_node'].pid, 'espeak-ng'), 10.0)
        out['left'] += len(_children(node.procs['say_node'].pid, 'espeak-ng'))
        if fuzz.normal_goal(22050) == '':
            out['said'] += 1
        elif node.look():
            out['hangs'] += 1
        node.look()
        out['rounds'] += 1
    return {'families': tally, **out}


def table(result: Dict, fuzz, node: Node, seconds: float) -> List[str]:
    """Return the Markdown tables of the run."""
    import say_fuzz as sf
    from action_msgs.msg import GoalStatus
    from gesture_synth.robot.kinematics import joint_limits
    names = {GoalStatus.STATUS_SUCCEEDED: 'done', GoalStatus.STATUS_CANCELED: 'cancelled',
             GoalStatus.STATUS_ABORTED: 'refused/aborted'}
    goals = fuzz.counts['goals']
    lines = [f'{goals} goals and {fuzz.counts["texts"]} say_text, {fuzz.counts["cancels"]} '
             f'cancels in {result["rounds"]} rounds, {seconds:.0f} s (seed {SEED}; '
             f'{goals / seconds:.0f} goals/s overall), load average '
             f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores.', '',
             '| family | sent | accepted | rejected (full) | ended: done / cancelled / '
             'refused or aborted | ends without a one-line message | unanswered |',
             '| --- | --- | --- | --- | --- | --- | --- |']
    for family, t in result['families'].items():
        ends = ' / '.join(str(t['status'].get(s, 0)) for s in names)
        lines.append(f'| {family} | {t["sent"]} | {t["accepted"]} | {t["rejected"]} | '
                     f'{ends} | {t["bad_messages"]} | {t["unanswered"]} |')
    js = sf.joint_state_faults(fuzz.states, joint_limits(str(URDF)), RATE_HZ)
    rss = 'met' if node.rss_mb <= RSS_TARGET_MB else 'MISSED'
    lines += ['', '| measure | value |', '| --- | --- |',
              f'| crashes (node restarted) | {node.crashes} |',
              f'| plain goal said whole after a round | {result["said"]} of '
              f'{result["rounds"]} (hangs: {result["hangs"]}) |',
              f'| say node peak RSS [MB] | {node.rss_mb:.0f} (target <= {RSS_TARGET_MB:.0f}: '
              f'{rss}) |',
              f'| espeak-ng processes left after a round | {result["left"]} |',
              f'| audio chunks heard / stamps strictly increasing | {len(fuzz.audio)} / '
              f'{sf.audio_stamps_increase(fuzz.audio)} |',
              f'| joint_states ticks / out of limits / over vmax x tick / repeated stamps | '
              f'{js["ticks"]} / {js["out"]} / {js["over"]} / {js.get("repeated", 0)} |']
    return lines


def run(quick: bool) -> str:
    """Return the tables of the say fuzz (quick: one round)."""
    import rclpy
    from rclpy.context import Context
    from gesture_synth_interfaces.action import Say
    import say_fuzz as sf
    domain = 201 + (os.getpid() + 7) % 30
    rng = np.random.default_rng(SEED)
    with tempfile.TemporaryDirectory() as tmp:
        logdir = pathlib.Path(os.environ.get('BENCH_FUZZ_LOGS', tmp))
        logdir.mkdir(parents=True, exist_ok=True)
        node = Node(domain, logdir)
        node.start()
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            probe = rclpy.create_node('say_fuzz_probe', context=ctx, namespace=NAMESPACE)
            fuzz = sf.SayFuzzer(probe, Say, wait)
            with spinning(ctx, probe, threads=4):
                if not wait(lambda: fuzz.ready() and len(fuzz.states) >= 3, 120.0):
                    raise RuntimeError(f'the say node never answered; see {node.log}')
                t0 = time.monotonic()
                result = run_rounds(fuzz, node, rng, 1 if quick else 10_000)
                seconds = time.monotonic() - t0
                node.look()
                lines = table(result, fuzz, node, seconds)
                fuzz.destroy()
        finally:
            node.stop()
            rclpy.shutdown(context=ctx)
    return '\n'.join(lines)


def main(argv: Optional[list] = None) -> int:
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='one round (CI smoke run)')
    print(run(parser.parse_args(argv).quick))
    return 0


if __name__ == '__main__':
    sys.exit(main())
