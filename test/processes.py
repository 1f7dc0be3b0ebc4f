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

"""Helpers for the tests of external processes: is a pid alive, a hung engine, descendants.

A killed process reparented to a PID 1 that does not reap stays a zombie: it counts as dead.
"""

import pathlib
import time


def alive(pid: int) -> bool:
    """Return whether process ``pid`` exists and is not a zombie."""
    try:
        stat = pathlib.Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] not in ('Z', 'X')


def descendants(pid: int) -> list:
    """Return the pids of every living process below ``pid`` (children, their children...)."""
    parents = {}
    for entry in pathlib.Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            parents[int(entry.name)] = int(fields[1])
    out, frontier = [], {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier}
        out += [p for p in frontier if alive(p)]
    return out


def hung_engine(folder: pathlib.Path) -> tuple:
    """Write a TTS 'engine' that starts a child ``sleep`` and waits for it: (script, pid log).

    Each run appends "<its pid> <the sleep's pid>" to the log, then hangs.
    """
    log = folder / 'hung_pids.txt'
    script = folder / 'hung_tts.sh'
    script.write_text(f'#!/bin/sh\nsleep 300 &\necho $$ $! >> {log}\nwait\n')
    script.chmod(0o755)
    return script, log


def logged_pids(log: pathlib.Path) -> list:
    """Return every pid the hung engine logged."""
    return [int(p) for p in log.read_text().split()] if log.exists() else []


def all_dead(pids, bound_s: float = 10.0) -> bool:
    """Return whether every pid is gone within ``bound_s`` (a liveness bound, not a time)."""
    deadline = time.monotonic() + bound_s
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.02)
    return not any(alive(p) for p in pids)
