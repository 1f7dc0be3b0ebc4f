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

"""End a finished command-line process without the interpreter's teardown (issue 22).

After the last ``atexit`` handler, CPython frees every module and object one by one. With
numba loaded that took 0.3-0.4 s of a 1.5 s ``gesture-synth synthesize`` (its typing and
target registries, LLVM's objects), and nothing of it is visible outside the process: the
OS releases the memory and closes the files at once. :func:`finish` does what the normal
exit does that can be seen (threads joined, ``atexit`` handlers run, so logging is flushed
and temporary folders removed, output streams flushed) and then ``os._exit``. Under a
profiler or a tracer (``python -m cProfile``, coverage) it exits normally instead: they
write their results after the program returns.
"""

import atexit
import os
import sys
import threading
from typing import NoReturn


def join_threads() -> None:
    """Wait for the non-daemon threads as the interpreter does before it exits.

    ``threading._shutdown`` is what the interpreter itself calls: it first runs the hooks
    that thread pools register (a ThreadPoolExecutor left open stops its idle workers), then
    joins the threads; a plain loop of ``join`` would wait for those workers for good.
    """
    threading._shutdown()


def flush_streams() -> None:
    """Flush Python's standard streams and C's stdio buffers (libraries that print from C)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):   # closed or replaced by None
            pass
    try:
        import ctypes
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def finish(code: int) -> NoReturn:
    """Exit with ``code`` after the visible steps of a normal exit, skipping the teardown."""
    if sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)
    join_threads()
    atexit._run_exitfuncs()     # logging.shutdown, weakref.finalize, multiprocessing, ...
    flush_streams()
    os._exit(code)
