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

"""Busy processes beside a benchmark: a robot computer whose other work wants the cores too.

On this project's 2-core machines two hogs leave every runnable process a share of a core,
so a benchmark beside them measures the scheduler as much as its own code; a process that
runs above the hogs' priority (``nice -n -10``, or ``chrt`` for a real-time class) is what
a robot gives its control loop.
"""

import contextlib
import os
import subprocess
import sys


@contextlib.contextmanager
def cpu_hogs(n: int):
    """Run ``n`` busy processes (at this process's priority) while the block runs."""
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]
    try:
        yield
    finally:
        for h in hogs:
            h.kill()
            h.wait()


def set_niceness(increment: int) -> int:
    """Add ``increment`` to this process's niceness (negative: a higher priority); return it.

    Raises SystemExit with a one-line message where a negative increment is not permitted.
    """
    try:
        return os.nice(int(increment))
    except PermissionError:
        raise SystemExit(f'--nice {increment}: raising the priority needs root or '
                         'CAP_SYS_NICE; run as root, or leave --nice out.') from None
