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

"""A command's own peak RSS, wall and CPU time, measured by a small launcher whose child it is.

Linux counts in a child's peak RSS the memory of the process it was forked from (the
high-water mark survives ``exec``), so a command started by a benchmark that holds numpy
and long WAVs reads the benchmark's size: every row of ``bench_long_input``'s quick run read
540-548 MB in CI, where ``/usr/bin/time`` gives 86 MB. The launcher is a bare Python, and the
command its child; it reports what ``wait4`` gives for that child, as ``/usr/bin/time -v``
does ("Maximum resident set size").
"""

import subprocess
import sys

#: The launcher: runs argv[1:], prints its peak RSS [kB], wall [s] and CPU time [s].
LAUNCHER = ('import os, subprocess, sys, time\n'
            'start = time.perf_counter()\n'
            'proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL)\n'
            '_, status, usage = os.wait4(proc.pid, 0)\n'
            'print(usage.ru_maxrss, time.perf_counter() - start, '
            'usage.ru_utime + usage.ru_stime)\n'
            'sys.exit(os.waitstatus_to_exitcode(status))\n')


def run_measured(cmd: list) -> tuple:
    """Run ``cmd``; return (peak RSS [MB], wall [s], CPU [s], exit code, stderr text)."""
    proc = subprocess.run([sys.executable, '-c', LAUNCHER, *cmd], capture_output=True,
                          check=False)
    fields = proc.stdout.split()[-3:]
    if len(fields) < 3:
        return float('nan'), float('nan'), float('nan'), proc.returncode or 1, \
            proc.stderr.decode()
    rss_kb, wall, cpu = fields
    return int(rss_kb) / 1024.0, float(wall), float(cpu), proc.returncode, proc.stderr.decode()
