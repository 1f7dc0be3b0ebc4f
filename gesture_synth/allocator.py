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

"""Keep the memory of freed arrays in the process for the next ones (issue 22).

An offline analysis goes through a file in blocks of about a minute, and each block makes
and frees arrays of several megabytes (its samples in float64, YIN's tables). glibc's
``malloc`` serves such sizes with ``mmap`` of fresh pages and gives them back at ``free``,
or trims its heap after them, so the next block's arrays fault in every page again: in the
offline hour 0.36-0.39 s of kernel time, the most of the process's. :func:`keep_freed_memory`
raises the two thresholds with ``mallopt``, so that freed memory stays in the heap and is
reused (0.17 s of kernel time; wall 2.84 -> 2.66 s in turns, peak RSS +8 MB). Only the
command line's short subcommands ask for it (:mod:`gesture_synth.cli`): a long-running node
or a library caller keeps the allocator as it found it.
"""

import ctypes
import ctypes.util

#: mallopt parameters (glibc's malloc.h).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
#: Largest request served from the heap instead of its own mapping [bytes]: glibc's maximum
#: on 64-bit (above an analysis block's 8 MB of float64 samples).
MMAP_THRESHOLD = 32 * 1024 * 1024
#: Free memory at the heap's top kept instead of trimmed [bytes].
TRIM_THRESHOLD = 1024 * 1024 * 1024


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to reuse freed large blocks; return whether it agreed.

    False (and nothing changed) on a C library without ``mallopt``, such as musl or macOS's.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and \
        bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
