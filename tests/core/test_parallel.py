"""TaskRunner: every result once, on each backend; the config checks; Ray's absence explained."""

import os
import sys

import pytest

from pcsg_bench.core.benchmark_version import BENCHMARK_VERSION
from pcsg_bench.core.parallel import ParallelConfig, TaskRunner, _ray_task, import_ray

_SEEN: list[int] = []


def _square(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is refused")
    return x


def _remember(x: int) -> None:
    _SEEN.append(x)


def test_one_local_worker_runs_here_after_the_initializer():
    _SEEN.clear()
    with TaskRunner(ParallelConfig(), _remember, (7,)) as runner:
        assert runner.workers == 1
        out = list(runner.map_unordered(_square, [1, 2, 3]))
    assert _SEEN == [7]
    assert out == [(1, os.getpid()), (4, os.getpid()), (9, os.getpid())]


def test_a_local_pool_gives_every_result_once_from_its_processes():
    with TaskRunner(ParallelConfig(workers=2)) as runner:
        first = list(runner.map_unordered(_square, list(range(8))))
        second = list(runner.map_unordered(_square, [10]))  # the same pool, reused
    assert sorted(v for v, _ in first) == [x * x for x in range(8)]
    assert second[0][0] == 100
    assert os.getpid() not in {pid for _, pid in first + second}


_AFTER_TORCH = """
import torch
from pcsg_bench.core.parallel import ParallelConfig, TaskRunner
from tests.core.test_parallel import _torch_sum

torch.set_num_threads(2)
a = torch.ones(512, 512)
for _ in range(20):  # the caller's OpenMP threads are running now
    a = torch.tanh(a @ a)
with TaskRunner(ParallelConfig(workers=2)) as runner:
    print(sorted(runner.map_unordered(_torch_sum, [1, 2, 3, 4])))
"""


def _torch_sum(n: int) -> float:
    import torch

    return float((torch.ones(256, 256) * n).sum())


def test_workers_of_a_caller_that_ran_torch_do_not_deadlock():
    """A forked worker of a process with OpenMP threads hung in its first torch op (DAgger)."""
    import subprocess

    done = subprocess.run(
        [sys.executable, "-c", _AFTER_TORCH], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str([65536.0 * n for n in (1, 2, 3, 4)])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"backend": "dask"}, "backend must be one of"),
        ({"workers": 0}, "workers must be >= 1"),
        ({"max_retries": -1}, "max_retries must be >= 0"),
        ({"ray_address": "auto"}, "needs the ray backend"),
    ],
)
def test_bad_configs_are_refused_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ParallelConfig(**kwargs)


def test_without_ray_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ImportError, match=r'pip install "pcsg-bench\[ray\]"'):
        import_ray()
    with pytest.raises(ImportError, match="pcsg-bench"):
        TaskRunner(ParallelConfig(backend="ray")).__enter__()


def test_a_worker_of_another_benchmark_version_refuses_the_task():
    with pytest.raises(RuntimeError, match="install the same pcsg-bench on every node"):
        _ray_task(_square, None, (), BENCHMARK_VERSION + 1, 3)
    assert _ray_task(_square, _remember, (1,), BENCHMARK_VERSION, 3)[0] == 9


def test_ray_runs_every_task_once_in_its_workers(ray_address):
    ray = pytest.importorskip("ray")
    # Ray's workers cannot import this test module by name: its functions travel by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    config = ParallelConfig(backend="ray", ray_address=ray_address)
    with TaskRunner(config) as runner:
        assert runner.workers == 2  # by default, as many tasks at once as the cluster has CPUs
        out = list(runner.map_unordered(_square, list(range(6))))
        assert len(runner._pending) == 0
    assert sorted(v for v, _ in out) == [x * x for x in range(6)]
    assert os.getpid() not in {pid for _, pid in out}
    assert not ray.is_initialized()  # the runner connected, so it disconnected
    # A task's own exception is raised here as itself (not retried: it would fail again).
    with TaskRunner(config) as runner, pytest.raises(ValueError, match="three is refused"):
        list(runner.map_unordered(_fail_on_three, list(range(5))))
