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

"""Benchmark: one control cycle of 8 servos over a pty, sync vs individual transactions.

A cycle is what the arm node does every period: send the 8 goal positions and read the
8 states (position, velocity, current, voltage, temperature, hardware error). The driver
(real dynamixel-sdk) talks to the emulator, which runs in its own process (the
``dxl-emulator`` command line) as real servos would. The peer is the same cycle with one
acknowledged WRITE and one READ per servo. The last column is the time the same bytes
would take on a real 1 Mbaud bus (10 bits a byte, return delay 0), for comparison.

Run: ``.venv/bin/python benchmarks/bench_dynamixel.py [--quick]``.
"""

import argparse
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gesture_synth.robot.dynamixel.config import load_config  # noqa: E402
from gesture_synth.robot.dynamixel.driver import DynamixelArm  # noqa: E402
from gesture_synth.errors import DynamixelError  # noqa: E402

YAML = REPO / 'config' / 'dynamixel.yaml'


def _wire_ms(n: int, sync: bool) -> float:
    """Bytes of one cycle on the wire at 1 Mbaud, in ms (instruction + status packets)."""
    block = 14
    if sync:
        nbytes = (14 + 5 * n) + (14 + n) + n * (11 + block)
    else:
        nbytes = n * ((12 + 4) + 11) + n * (14 + 11 + block)
    return nbytes * 10 / 1e6 * 1e3


def _time_cycles(arm: DynamixelArm, n_cycles: int, individually: bool,
                 rng: np.random.Generator) -> tuple:
    """Return the cycle times (s) and the number of cycles that failed (a reply timeout)."""
    joints = arm.config.joints
    times = np.empty(n_cycles)
    failed = 0
    for k in range(n_cycles):
        goal = {j.name: float(rng.uniform(max(j.lower, j.rest - 0.1), min(j.upper, j.rest + 0.1)))
                for j in joints}
        t0 = time.perf_counter()
        try:
            if individually:
                arm.write_positions_individually(goal)
            else:
                arm.write_positions(goal)
            state = arm.read_state(individually=individually)
        except DynamixelError:
            state = None
        times[k] = time.perf_counter() - t0
        if state is None or state.missing or arm.errors:
            failed += 1
            arm.errors.clear()
            arm.reping()
    return times, failed


def run(quick: bool) -> str:
    """Return the Markdown table of the cycle times (median, p99) and control rates."""
    n_cycles = 100 if quick else 1000
    config = load_config(YAML, latency_timer_ms=200.0, reping_period_s=1e9)
    proc = subprocess.Popen([sys.executable, '-m', 'gesture_synth.robot.dynamixel.emulator',
                             '--config', str(YAML), '--time-scale', '1'],
                            stdout=subprocess.PIPE, text=True, cwd=str(REPO))
    try:
        device = proc.stdout.readline().strip()
        rng = np.random.default_rng(0)
        with DynamixelArm(config.replace(port=device)) as arm:
            arm.set_torque(True)
            _time_cycles(arm, 10, False, rng)  # warm up
            results = {
                'sync write + sync read': _time_cycles(arm, n_cycles, False, rng),
                'write + read per servo (peer)': _time_cycles(arm, n_cycles, True, rng),
            }
            arm.set_torque(False)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    n = len(config.joints)
    base = np.median(results['sync write + sync read'][0])
    lines = [f'Dynamixel control cycle, {n} servos over a pty, {n_cycles} cycles',
             '', '| method | median (ms) | p99 (ms) | rate at median (Hz) | '
             'ratio to sync (median) | failed cycles | 1 Mbaud wire time (ms) |',
             '|---|---|---|---|---|---|---|']
    for (name, (t, failed)), sync in zip(results.items(), (True, False)):
        med, p99 = np.median(t), np.percentile(t, 99)
        lines.append(f'| {name} | {med * 1e3:.2f} | {p99 * 1e3:.2f} | {1.0 / med:.0f} | '
                     f'{med / base:.2f} | {failed} | {_wire_ms(n, sync):.2f} |')
    return '\n'.join(lines)


def main() -> None:
    """Print the table; ``--quick`` for a short CI run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='100 cycles instead of 1000')
    print(run(parser.parse_args().quick))


if __name__ == '__main__':
    main()
