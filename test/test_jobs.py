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

"""The jobs of the say node: one at a time in order, cancellable, bounded (no ROS)."""

import threading

import pytest

from gesture_synth.errors import Cancelled, ParameterError
from gesture_synth.synthesis.jobs import JobWorker


def test_jobs_run_in_order_and_a_cancelled_one_never_starts():
    started, release = [], threading.Event()

    def make(job, name):
        started.append(name)
        if name == 'first':
            release.wait(30.0)
            return 'cancel seen' if job.cancel.is_set() else 'not seen'
        return name
    worker = JobWorker(make, max_jobs=3)
    first, second, third = (worker.submit(n) for n in ('first', 'second', 'third'))
    with pytest.raises(ParameterError, match='busy: 3 utterances'):
        worker.submit('fourth')
    second.cancel.set()
    first.cancel.set()
    release.set()
    assert first.future.result(30.0) == 'cancel seen'       # a running job sees its event
    with pytest.raises(Cancelled, match='before it started'):
        second.future.result(30.0)
    assert third.future.result(30.0) == 'third'
    assert started == ['first', 'third']
    worker.close()


def test_cancel_all_reaches_every_job_held():
    release = threading.Event()
    worker = JobWorker(lambda job, _: release.wait(30.0) and job.cancel.is_set(), max_jobs=4)
    jobs = [worker.submit(k) for k in range(3)]
    worker.cancel_all()
    release.set()
    assert jobs[0].future.result(30.0) is True
    for job in jobs[1:]:
        with pytest.raises(Cancelled):
            job.future.result(30.0)
    import time
    deadline = time.monotonic() + 30.0                       # (a liveness bound)
    while worker.pending() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert worker.pending() == 0                             # none held once they ended
    worker.close()
