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

"""Run an external engine (a TTS) so that nothing of it outlives the call.

The command starts in a process group of its own (a new session), so that its children
(the ``sleep`` of a script, a synthesiser that forks) are in the group too. On a timeout,
on a cancel, and after a normal exit, the whole group is killed (SIGKILL): a hung engine
cannot hold the caller longer than ``timeout_s``, and leaves no process behind. A child
that starts a session of its own leaves the group; no engine we know of does.
"""

from dataclasses import dataclass
import os
import signal
import subprocess
import threading
import time
from typing import Optional, Sequence

from gesture_synth.errors import AudioError, Cancelled, ParameterError

#: How often a running command is checked for a cancel [s].
POLL_S = 0.05
#: Process groups of commands running now (their leaders' pids), for :func:`kill_all_groups`.
_LIVE = set()


@dataclass
class Finished:
    """What a command left: exit code, standard output and standard error."""

    returncode: int
    stdout: bytes
    stderr: bytes


def check_timeout(timeout_s: float) -> float:
    """Return ``timeout_s`` as a float; ParameterError unless it is in (0, 600] s."""
    t = float(timeout_s)
    if not 0.0 < t <= 600.0:
        raise ParameterError(f'timeout_s={timeout_s!r} must be in (0, 600] s, e.g. 30.')
    return t


def run_group(cmd: Sequence[str], *, stdin: Optional[bytes] = None, timeout_s: float = 30.0,
              cancel: Optional[threading.Event] = None) -> Finished:
    """Run ``cmd`` (no shell) in its own process group; kill the group when it is over.

    Parameters
    ----------
    cmd : sequence of str
        The program and its arguments.
    stdin : bytes, optional
        Written to its standard input (None: it reads /dev/null).
    timeout_s : float
        Longest run [s]; then the group is killed and AudioError raised.
    cancel : threading.Event, optional
        Set by another thread to stop the command: the group is killed, Cancelled raised.
    """
    timeout_s = check_timeout(timeout_s)
    proc = subprocess.Popen(list(cmd), stdin=subprocess.DEVNULL if stdin is None else
                            subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    _LIVE.add(proc.pid)
    try:
        out, err = _communicate(proc, stdin, timeout_s, cancel)
    finally:
        kill_group(proc)
        _LIVE.discard(proc.pid)
    return Finished(proc.returncode, out, err)


def _communicate(proc: subprocess.Popen, stdin: Optional[bytes], timeout_s: float,
                 cancel: Optional[threading.Event]) -> tuple:
    """Return (stdout, stderr) of proc; raise on timeout or cancel (the caller kills)."""
    deadline, data = time.monotonic() + timeout_s, stdin
    while True:
        if cancel is not None and cancel.is_set():
            raise Cancelled(f'{os.path.basename(proc.args[0])!r} was cancelled.')
        try:
            return proc.communicate(data, timeout=max(0.0, min(POLL_S, deadline -
                                                               time.monotonic())))
        except subprocess.TimeoutExpired:
            data = None                    # (sent once; communicate keeps what is left)
            if time.monotonic() >= deadline:
                raise AudioError(f'{os.path.basename(proc.args[0])!r} gave no answer within '
                                 f'{timeout_s:g} s and was stopped (raise the TTS timeout, '
                                 'or check the engine by hand).') from None


def kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL every process of proc's group (its own session), then reap proc."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass                               # the group is gone already
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()
    proc.wait()


def kill_all_groups() -> None:
    """SIGKILL the group of every command running now (a process about to ``os._exit``).

    The groups are sessions of their own: neither a terminal's Ctrl-C nor the end of this
    process reaches them. No lock is taken (safe from an exit-deadline thread).
    """
    for pid in list(_LIVE):
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
