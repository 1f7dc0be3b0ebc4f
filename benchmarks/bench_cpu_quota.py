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

"""Benchmark: the live timing on a CPU budget (a cgroup CPU quota): the lag that holds.

A robot's computer runs more than gestures, and a container or systemd unit often caps a
process at part of a core (``CPUQuota=50%``). Here a child process runs the live chain
(:class:`~gesture_synth.synthesis.live.LiveSynthesizer`, lag 1 s, the shipped model) on
speech fed in real time, 25 ms chunks at their wall-clock times, inside a cgroup (v1
``cpu`` controller) with ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us`` = the budget. Per
chunk it measures how late its push returns after the chunk's arrival; the lag that holds
is the lag budget plus the largest of those delays (a player that delays the speech by
that much never waits for motion). The peer is the same run with no quota (ratio column).

The first 5 s warm the chain (numba, the running normalisation) and are not counted.
Needs root and a writable ``/sys/fs/cgroup/cpu`` (it says so in one line and measures only
the unlimited run otherwise). Usage: ``python benchmarks/bench_cpu_quota.py [--quick]``
(quick: 10 s of speech, budgets 1 and 0.5 cores; full: 60 s, budgets 1, 0.5, 0.25, 0.1).
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np

CGROUP_ROOT = pathlib.Path('/sys/fs/cgroup/cpu')
PERIOD_US = 100_000
WARM_S = 5.0
LAG_S = 1.0


def child(seconds: float) -> None:
    """Run the paced live chain; print the per-chunk delays [s] as JSON (the child side)."""
    import soundfile
    from gesture_synth.synthesis.live import LiveSynthesizer
    from gesture_synth.synthesis.synthesizer import Synthesizer
    from gesture_synth.audio.io import to_working_rate
    from gesture_synth.timing import HOP_S, WORKING_SR
    repo = pathlib.Path(__file__).resolve().parents[1]
    y, sr = soundfile.read(str(repo / 'examples' / 'hello.wav'))
    y = to_working_rate(y, sr)
    reps = int(np.ceil((seconds + WARM_S) * WORKING_SR / len(y)))
    y = np.tile(y, reps)[:int((seconds + WARM_S) * WORKING_SR)]
    live = LiveSynthesizer(Synthesizer.load(None, lag_s=LAG_S))
    step = int(round(HOP_S * WORKING_SR))
    delays, start = [], time.perf_counter()
    for k, i in enumerate(range(0, len(y), step)):
        arrival = start + (i + step) / WORKING_SR          # the chunk is all there
        pause = arrival - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
        live.push(y[i:i + step])
        if i >= WARM_S * WORKING_SR:
            delays.append(time.perf_counter() - arrival)
    live.flush()
    print(json.dumps(delays))


def run_budget(cores: float, seconds: float) -> tuple:
    """Run the child with a CPU quota of ``cores`` (None: no quota).

    Returns (its per-chunk delays [s], the periods the quota throttled it, of all periods).
    """
    cmd = [sys.executable, __file__, '--child', str(seconds)]
    if cores is None:
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        return np.array(json.loads(out)), None
    group = CGROUP_ROOT / f'gesture_synth_bench_{os.getpid()}'
    group.mkdir()
    try:
        (group / 'cpu.cfs_period_us').write_text(str(PERIOD_US))
        (group / 'cpu.cfs_quota_us').write_text(str(int(cores * PERIOD_US)))
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True,
                                preexec_fn=lambda: (group / 'tasks').write_text(str(os.getpid())))
        out, _ = proc.communicate()
        if proc.returncode:
            raise RuntimeError(f'the child failed (exit {proc.returncode})')
        stat = dict(line.split() for line in (group / 'cpu.stat').read_text().splitlines())
        return np.array(json.loads(out)), (int(stat['nr_throttled']), int(stat['nr_periods']))
    finally:
        group.rmdir()


def usable() -> str:
    """Return '' if cgroup CPU quotas can be set here, else why not (one line)."""
    if os.geteuid() != 0:
        return 'not root'
    if not (CGROUP_ROOT / 'cpu.cfs_quota_us').exists() or not os.access(CGROUP_ROOT, os.W_OK):
        return f'{CGROUP_ROOT} (cgroup v1 cpu controller) is not writable here'
    return ''


def run(quick: bool = False) -> str:
    """Measure each budget; return the Markdown table."""
    seconds = 10.0 if quick else 60.0
    budgets = (None, 1.0, 0.5) if quick else (None, 1.0, 0.5, 0.25, 0.1)
    why = usable()
    if why:
        budgets = (None,)
    rows = ['| CPU budget [cores] | chunk delay median [ms] | p99 [ms] | max [ms] | '
            'lag that holds [s] | p99 ÷ no quota | periods throttled |',
            '|---|---|---|---|---|---|---|']
    peer = None
    for cores in budgets:
        try:
            d, throttled = run_budget(cores, seconds)
        except OSError as exc:                      # a cgroup this machine refuses
            rows.append(f'| {cores:g} | could not set the quota: {exc} | | | | | |')
            continue
        d = d * 1e3
        p99 = float(np.percentile(d, 99))
        peer = p99 if cores is None else peer
        rows.append(f'| {"none" if cores is None else f"{cores:g}"} | {np.median(d):.2f} | '
                    f'{p99:.2f} | {d.max():.1f} | {LAG_S + max(0.0, d.max()) / 1e3:.3f} | '
                    f'{p99 / peer:.2f} | '
                    + ('—' if throttled is None else f'{throttled[0]} of {throttled[1]}') + ' |')
    rows += ['', f'Live chain at lag {LAG_S:g} s (shipped model), {seconds:g} s of speech fed in '
             f'real time in 25 ms chunks after {WARM_S:g} s of warm-up; quota period '
             f'{PERIOD_US / 1e3:g} ms; load average {os.getloadavg()[0]:.1f} on '
             f'{os.cpu_count()} cores.' + (f' No quota was set: {why}.' if why else '')]
    return '\n'.join(rows)


if __name__ == '__main__':
    if len(sys.argv) > 2 and sys.argv[1] == '--child':
        child(float(sys.argv[2]))
        sys.exit(0)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='CI smoke run')
    print(run(parser.parse_args().quick))
