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

"""The live chain above the computer's other work: a niceness for every thread of a node.

A 25 ms prosody frame has to be handled within a millisecond or two, or the chain falls
behind its lag. Beside two busy processes on two cores, at their priority, the scheduler's
time slices put a frame's p99 at 4.8 ms; with the chain at niceness −10 it was 0.89 ms
(``benchmarks/bench_streaming.py --hogs 2``). So prosody_node, decoder_node and
gesture_pipeline lower their niceness to :data:`DEFAULT_NICENESS` when they start, as
ros2_control's controller_manager raises its loop's priority and warns when it may not.

A niceness, not a real-time policy (SCHED_FIFO): the chain's Python work can take long at
times (a model's load, a long gap caught up), and a SCHED_FIFO thread that does can starve
what shares its core; a thread at niceness −10 still yields to the robot's own real-time
control loops, whatever their priority. Lowering a niceness needs root, CAP_SYS_NICE or an
RLIMIT_NICE (``nice`` in ``/etc/security/limits.conf``); without them the node warns once
and runs as launched. The niceness is only ever lowered, never raised: a node launched at
−15 stays at −15. Linux keeps a niceness per thread, so it is set on every thread the
process has (DDS's included); threads started later inherit their creator's.
"""

import os

#: Niceness the live chain's nodes lower themselves to (the ``niceness`` parameter).
DEFAULT_NICENESS = -10
#: The niceness range of Linux (``man 2 setpriority``).
NICENESS_RANGE = (-20, 19)


def thread_ids() -> list:
    """Return the ids of this process's threads (Linux), or ``[0]``: the calling one."""
    try:
        return [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return [0]


def niceness(tid: int = 0) -> int:
    """Return the niceness of thread ``tid`` (0: the calling thread)."""
    return os.getpriority(os.PRIO_PROCESS, tid)


def lower_niceness(target: int) -> str:
    """Lower every thread of this process to niceness ``target``; return '' or why not.

    A thread already at ``target`` or below is left as it is. On a refusal the threads keep
    their niceness and the returned line names the cause and the fixes.
    """
    lo, hi = NICENESS_RANGE
    if not lo <= int(target) <= hi:
        return f'niceness {target} is outside {lo}..{hi}: set the parameter in that range'
    for tid in thread_ids():
        try:
            if niceness(tid) > target:
                os.setpriority(os.PRIO_PROCESS, tid, int(target))
        except ProcessLookupError:               # the thread ended since it was listed
            continue
        except PermissionError as exc:
            return (f'could not lower the niceness to {target} ({exc.strerror}); the node '
                    f'runs at niceness {niceness()}: run it as root or with CAP_SYS_NICE '
                    f'or a "nice" limit in /etc/security/limits.conf, or set niceness:=0')
    return ''
