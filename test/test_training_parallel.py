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

"""Training's per-take work in joblib processes and on a Dask cluster (issue 22).

The model file must not depend on where the work ran: jobs=1, jobs=2 and a real
dask.distributed LocalCluster on loopback give the same arrays, bit for bit.
"""

import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, require
from gesture_synth import cli
from gesture_synth.errors import ParameterError
from gesture_synth.model import parallel
from gesture_synth.model.parallel import check_scheduler, TakeRunner, Workers


@pytest.fixture(scope='module')
def cluster():
    """Return a running LocalCluster on tcp://127.0.0.1: two in-process workers, no dashboard."""
    distributed = require('dask.distributed', "pip install 'gesture_synth[cluster]'")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol='tcp://', host='127.0.0.1',
                                  dashboard_address=None) as c:
        yield c


@pytest.fixture(scope='module')
def tiny_corpus(tmp_path_factory):
    """Return the folder of 1.5 minutes of the synthetic speaker (three takes)."""
    from gesture_synth.corpus.synthetic import make_corpus
    out = tmp_path_factory.mktemp('tiny_corpus')
    make_corpus(out, minutes=1.5, seed=3, progress=False)
    return out


def test_runner_returns_the_serial_results_in_order(cluster, rng):
    arrays = [rng.normal(size=n) for n in (5, 50, 1, 20, 7)]
    want = [np.cumsum(a) for a in arrays]
    for workers in (Workers(), Workers(jobs=2), Workers(scheduler=cluster.scheduler_address)):
        with TakeRunner(workers) as runner:
            got = runner.map(np.cumsum, arrays)
        assert len(got) == len(want)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)


@pytest.mark.slow
def test_model_file_is_the_same_for_one_two_processes_and_a_cluster(tiny_corpus, cluster,
                                                                    tmp_path):
    from gesture_synth.model.training import find_recordings, train, TrainingSettings
    recordings = find_recordings(tiny_corpus)
    assert len(recordings) >= 3
    settings = TrainingSettings(n_iter=2, prosody_branches=4, prosody_states=2,
                                gesture_states=4, seed=5)
    paths = {}
    for name, where in (('one', {}), ('two', {'jobs': 2}),
                        ('dask', {'scheduler': cluster.scheduler_address})):
        model, _ = train(recordings, settings, progress=False, **where)
        paths[name] = model.save(tmp_path / f'{name}.npz')
    with np.load(paths['one']) as one:
        for name in ('two', 'dask'):
            with np.load(paths[name]) as other:
                assert sorted(other.files) == sorted(one.files)
                for key in one.files:
                    np.testing.assert_array_equal(other[key], one[key], err_msg=f'{name} {key}')


@pytest.mark.slow
def test_train_command_takes_jobs(tiny_corpus, tmp_path, capsys):
    from gesture_synth.model.training import find_recordings
    recs = find_recordings(tiny_corpus)[:2]
    out = tmp_path / 'jobs.npz'
    args = ['train', '--audio'] + [str(r.wav) for r in recs] + ['--bvh'] + [
        str(r.bvh) for r in recs] + ['--seeds'] + [str(r.seeds) for r in recs] + [
        '-o', str(out), '--quiet', '--n-iter', '1', '--prosody-branches', '3', '--jobs', '2']
    assert cli.main(args) == 0
    assert out.exists() and 'phrases' in capsys.readouterr().out


@pytest.mark.parametrize('option, match', [
    (['--jobs', '0'], 'jobs=0: give a number of processes'),
    (['--jobs', '-3'], 'jobs=-3'),
    (['--scheduler', 'localhost:8786'], "scheduler='localhost:8786' is not a Dask scheduler"),
    (['--scheduler', 'tcp://10.0.0.5'], 'tcp|tls://HOST:PORT'),
    (['--jobs', '2', '--scheduler', 'tcp://10.0.0.5:8786'], 'give one or the other'),
])
def test_bad_jobs_or_scheduler_is_one_line_before_any_work(tiny_corpus, tmp_path, capsys,
                                                           option, match):
    out = tmp_path / 'never.npz'
    assert cli.main(['train', str(tiny_corpus), '-o', str(out), '--quiet'] + option) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and match in err and not out.exists()


@pytest.mark.parametrize('address', ['', 'http://h:1', 'tcp://:8786', 'tcp://h:99999',
                                     'tcp://h:0', 'tcp://h:8786/path', 'tcp://h:port'])
def test_scheduler_addresses_are_checked(address):
    with pytest.raises(ParameterError, match='is not a Dask scheduler address'):
        check_scheduler(address)


def test_good_scheduler_addresses_pass():
    for address in ('tcp://127.0.0.1:8786', 'tls://scheduler.lab:8786', 'tcp://[::1]:8786'):
        assert check_scheduler(address) == address


@pytest.mark.parametrize('jobs', [0, -2, 1.5, True, '2'])
def test_bad_jobs_are_refused(jobs):
    with pytest.raises(ParameterError, match='give a number of processes'):
        Workers(jobs=jobs)


def test_a_scheduler_that_does_not_answer_is_one_line(monkeypatch):
    require('dask.distributed', "pip install 'gesture_synth[cluster]'")
    monkeypatch.setattr(parallel, 'CONNECT_TIMEOUT_S', 1.0)
    with pytest.raises(ParameterError, match=r'no Dask scheduler answered at '
                                             r'tcp://127\.0\.0\.1:9 within 1 s') as info:
        with TakeRunner(Workers(scheduler='tcp://127.0.0.1:9')):
            pass
    assert '\n' not in str(info.value)


def test_the_cli_and_serial_work_never_import_dask():
    code = ('import sys; from gesture_synth import cli; cli.build_parser(); '
            'from gesture_synth.model import training; '
            'from gesture_synth.model.parallel import TakeRunner; '
            'TakeRunner().map(abs, [-1, 2]); '
            "print(sorted(m for m in ('dask', 'distributed', 'joblib') if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=REPO, check=True).stdout
    assert 'dask' not in out and 'distributed' not in out


class ReversedRunner:
    """A runner that computes the items last to first, here, and returns them in order."""

    def __init__(self):
        self.calls = []

    def map(self, func, items, **_):
        items = list(items)
        self.calls.append(len(items))
        return [func(item) for item in reversed(items)][::-1]


def test_e_steps_on_a_runner_fit_the_serial_model(rng):
    from gesture_synth.model.branch_em import estep_runner
    from gesture_synth.model.clustering import ParallelBranchHMM
    x = np.concatenate([rng.normal(loc=k % 3, size=(40, 2)) for k in range(6)])
    lengths = [80, 60, 100]
    serial = ParallelBranchHMM(3, 2, n_iter=4, random_state=1).fit(x, lengths=lengths)
    runner = ReversedRunner()
    with estep_runner(runner):
        mapped = ParallelBranchHMM(3, 2, n_iter=4, random_state=1).fit(x, lengths=lengths)
    assert runner.calls and set(runner.calls) == {len(lengths)}      # one item per take
    for name in ('means_', 'covars_', 'transmat_', 'startprob_'):
        np.testing.assert_array_equal(getattr(mapped.hmm_, name), getattr(serial.hmm_, name))
