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

"""Utterances made one at a time, in arrival order, each a job that can be cancelled (no ROS).

The say node's TTS and planning run here, on one thread of their own, so that the threads
answering goals and cancels never wait for them. A job carries a cancel event: set, it kills
the job's TTS process group (:func:`gesture_synth.audio.process_group.run_group` looks at
it) and a job not yet started never starts. At most ``max_jobs`` are held at once, cancelled
ones included until the thread reaches them, so a flood of requests and cancels cannot pile
up in memory behind one long plan.
"""

from concurrent.futures import Future, ThreadPoolExecutor
import threading
from typing import Callable

from gesture_synth.errors import Cancelled, ParameterError


class Job:
    """One utterance being made: its cancel event, its future, then what it made."""

    def __init__(self):
        self.cancel = threading.Event()
        self.future: Future = None
        self.item = None           # set by the maker when the utterance is queued


class JobWorker:
    """Run ``make(job, *args)`` for each submitted job on one thread, in order."""

    def __init__(self, make: Callable, *, max_jobs: int, name: str = 'say_jobs'):
        self._make, self.max_jobs = make, int(max_jobs)
        self._lock = threading.Lock()
        self._jobs = set()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)

    def submit(self, *args) -> Job:
        """Queue a job; ParameterError (in one line) when max_jobs are held already."""
        job = Job()
        with self._lock:
            if len(self._jobs) >= self.max_jobs:
                raise ParameterError(f'The node is busy: {self.max_jobs} utterances are being '
                                     'made or cancelled; send it again later.')
            self._jobs.add(job)
        job.future = self._pool.submit(self._run, job, args)
        job.future.add_done_callback(lambda _: self._forget(job))
        return job

    def _run(self, job: Job, args: tuple):
        if job.cancel.is_set():
            raise Cancelled('cancelled before it started.')
        return self._make(job, *args)

    def _forget(self, job: Job) -> None:
        with self._lock:
            self._jobs.discard(job)

    def pending(self) -> int:
        """Return how many jobs are held (queued, running, or cancelled and not reached)."""
        with self._lock:
            return len(self._jobs)

    def cancel_all(self) -> None:
        """Set the cancel event of every job held."""
        with self._lock:
            for job in self._jobs:
                job.cancel.set()

    def close(self) -> None:
        """Cancel every job and stop the thread (without waiting for a running job)."""
        self.cancel_all()
        self._pool.shutdown(wait=False, cancel_futures=True)
