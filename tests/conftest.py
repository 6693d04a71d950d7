"""Shared fixtures. Torch is pinned to one thread and Ray's workers to normal priority
before anything imports them."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("RAY_DEDUP_LOGS", "0")
# Ray starts its worker processes (every actor: Tune trials, EnvRunners) at nice 15, which
# gives them about 3% of a core beside any normal-priority process that keeps a core busy:
# the suite's Ray work would run ~30x slower on a busy machine instead of ~3x. Every Ray
# the suite starts (ray.init here, `rllib train` and `ray start` in subprocesses, which
# inherit this) runs its workers at the normal priority instead.
os.environ.setdefault("RAY_worker_niceness", "0")

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def ray_session():
    """One local Ray instance for the whole test session (2 CPUs, no dashboard)."""
    import ray

    from rllib_cohet.ray_start import ray_init

    # Started again if its raylet misses Ray's fixed 30 s registration window (busy machine).
    ray_init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}},
    )
    yield ray
    ray.shutdown()
