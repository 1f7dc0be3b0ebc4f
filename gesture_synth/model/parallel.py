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

"""Where training's per-take work runs: here, in joblib's processes, or on a Dask cluster.

Training does the same work for every take (audio and motion features, its share of each
Baum–Welch E-step, decoding with a fitted clusterer) before it pools the takes.
:class:`Workers` names where that work runs and :meth:`TakeRunner.map` runs a function
over the takes there, returning the results in take order: whatever pools them then sees
what the serial loop gives, so the model file is the same for any ``jobs`` and on a
cluster.

joblib (``jobs`` > 1, its ``loky`` processes) and dask.distributed (``scheduler``, through
joblib's ``dask`` backend) are imported here only, and only when work runs in parallel.
On a cluster every worker must import gesture_synth and read the recordings' paths.

Training's BLAS runs one thread (:func:`one_blas_thread`), in this process and in every
worker: its matrix products are small (a take's frames by a few hundred states), where a
second BLAS thread costs more than it gives (4× slower training on two busy cores), and
OpenBLAS sums a product's long axis in an order that depends on its thread count, so that
the model would depend on the machine's cores. The parallel work is across takes.
"""

from contextlib import contextmanager
from dataclasses import dataclass
import os
from typing import Callable, Iterable, Optional
from urllib.parse import urlsplit

from gesture_synth.errors import ParameterError

#: Address schemes of a Dask scheduler that ``scheduler`` accepts.
SCHEMES = ('tcp', 'tls')
#: How long to wait for a Dask scheduler to answer [s].
CONNECT_TIMEOUT_S = 10.0
#: What to install for ``scheduler``.
CLUSTER_HINT = "pip install 'gesture_synth[cluster]' (the `cluster` extra)"


@contextmanager
def one_blas_thread():
    """Run the block with one BLAS thread (numpy's OpenBLAS or MKL), then restore them."""
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1, user_api='blas'):
        yield


class OneBlasThread:
    """``func`` as a picklable callable that runs with one BLAS thread where it is called."""

    def __init__(self, func: Callable):
        self.func = func

    def __call__(self, item):
        """Return ``func(item)``."""
        with one_blas_thread():
            return self.func(item)


def check_scheduler(address: str) -> str:
    """Return ``address`` if it is a Dask scheduler address ``tcp://HOST:PORT``, else raise."""
    example = 'e.g. tcp://10.0.0.5:8786'
    try:
        parts = urlsplit(str(address))
        port = parts.port
    except ValueError:
        parts, port = None, None
    if (parts is None or parts.scheme not in SCHEMES or not parts.hostname or port is None
            or parts.path not in ('', '/') or port < 1):
        raise ParameterError(f'scheduler={address!r} is not a Dask scheduler address: give '
                             f'{"|".join(SCHEMES)}://HOST:PORT, {example}.')
    return str(address)


@dataclass(frozen=True)
class Workers:
    """Where per-take work runs.

    Parameters
    ----------
    jobs : int
        Processes on this machine (joblib): 1 runs in this process, -1 one per core.
    scheduler : str, optional
        A Dask scheduler's address (``tcp://HOST:PORT``): the work runs on its workers
        instead (``jobs`` is then 1).
    """

    jobs: int = 1
    scheduler: Optional[str] = None

    def __post_init__(self):
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) \
                or not (self.jobs >= 1 or self.jobs == -1):
            raise ParameterError(f'jobs={self.jobs!r}: give a number of processes of at least '
                                 '1 (1: no parallel work), or -1 for one per core.')
        if self.scheduler is not None:
            check_scheduler(self.scheduler)
            if self.jobs != 1:
                raise ParameterError(f'jobs={self.jobs} with scheduler={self.scheduler!r}: a '
                                     'cluster runs the work on its own workers; give one '
                                     'or the other.')

    @property
    def parallel(self) -> bool:
        """True if the work leaves this process."""
        return self.jobs != 1 or self.scheduler is not None

    def describe(self) -> str:
        """Return where the work runs, for logs and benchmark tables."""
        if self.scheduler:
            return f'Dask cluster at {self.scheduler}'
        n = os.cpu_count() if self.jobs == -1 else self.jobs
        return f'{n} process{"es" if n != 1 else ""}'


class TakeRunner:
    """Runs functions over the takes where :class:`Workers` says, in take order.

    A context manager: on a cluster, it connects once on entry and disconnects on exit
    (its ``map`` outside the ``with`` runs serially in this process).
    """

    def __init__(self, workers: Workers = None, *, progress: bool = False):
        self.workers = workers or Workers()
        self.progress = progress
        self._client = None

    def __enter__(self) -> 'TakeRunner':
        if self.workers.scheduler:
            self._client = connect(self.workers.scheduler)
        return self

    def __exit__(self, *exc) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def map(self, func: Callable, items: Iterable, *, desc: str = 'takes',
            bar: bool = True) -> list:
        """Return ``[func(item) for item in items]``, computed by the workers.

        ``func`` and the items must pickle (a module-level function, a bound method of a
        fitted model, :func:`functools.partial`); the results come back in order. ``bar``:
        a progress bar named ``desc`` (if the runner shows progress).
        """
        items = list(items)
        from tqdm.auto import tqdm
        shown = tqdm(total=len(items), desc=desc, unit='take',
                     disable=not (self.progress and bar))
        with shown:
            if not self.workers.parallel or len(items) < 2 or (
                    self.workers.scheduler and self._client is None):
                out = []
                for item in items:
                    out.append(func(item))
                    shown.update()
                return out
            import joblib
            if self._client is not None:
                config = joblib.parallel_config(backend='dask', n_jobs=-1,
                                                client=self._client)
            else:
                config = joblib.parallel_config(backend='loky', n_jobs=self.workers.jobs)
            out = []
            with config:
                task = joblib.delayed(OneBlasThread(func))
                for result in joblib.Parallel(return_as='generator')(task(i) for i in items):
                    out.append(result)
                    shown.update()
            return out


def connect(address: str):
    """Return a dask.distributed Client of the scheduler at ``address``, or raise in one line."""
    check_scheduler(address)
    try:
        from dask.distributed import Client
    except ImportError:
        raise ParameterError('a Dask scheduler needs dask.distributed, which is not '
                             f'installed: {CLUSTER_HINT}') from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ParameterError(f'no Dask scheduler answered at {address} within '
                             f'{CONNECT_TIMEOUT_S:.0f} s ({reason}): start one (`dask '
                             'scheduler`, then `dask worker ADDRESS` on each machine) or '
                             'check the address.') from None
