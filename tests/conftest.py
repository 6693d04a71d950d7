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

    for attempt in range(3):
        try:
            ray.init(
                num_cpus=2,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}},
            )
            break
        except Exception as e:
            # Ray gives its raylet a fixed 30 s to register (not configurable in 2.61); on a
            # very busy machine that can pass. Start again rather than fail every Ray test.
            if "timed out during startup" not in str(e) or attempt == 2:
                raise
            ray.shutdown()
    yield ray
    ray.shutdown()
