"""Starting Ray for a command: ``ray.init`` that survives a busy machine, and one session.

:func:`ray_session` is the ``with`` block every command that needs Ray runs in: it joins a
cluster or starts a private local Ray (:func:`init_ray`) and shuts down only a Ray it started.

Ray 2.61 gives a new node's raylet a fixed 30 s to register with the GCS (a constant in
``ray/_private/node.py``, not a setting) and raises "The current node timed out during
startup" when it does not. On a machine whose cores are busy with other work (another Ray
instance, a test suite) that window can pass; the node is then shut down and started again,
up to :data:`ATTEMPTS` times in all. Any other error is raised at once.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

ATTEMPTS = 3
#: The text of Ray's error for a node that missed its registration window.
STARTUP_TIMEOUT = "timed out during startup"
#: Threads per process for everything Ray starts (docs/design.md: torch's default of one
#: thread per core oversubscribes a small machine once several processes run).
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def ray_init(**kwargs: Any) -> Any:
    """``ray.init(**kwargs)``, started again (at most :data:`ATTEMPTS` in all) on a start-up
    timeout; returns what ``ray.init`` returns."""
    import ray

    for attempt in range(1, ATTEMPTS + 1):
        try:
            return ray.init(**kwargs)
        except Exception as e:
            if STARTUP_TIMEOUT not in str(e) or attempt == ATTEMPTS:
                raise
            ray.shutdown()
            print(f"note: Ray's node did not register within Ray's fixed 30 s (a busy "
                  f"machine?); starting it again, attempt {attempt + 1} of {ATTEMPTS}",
                  file=sys.stderr, flush=True)
    raise AssertionError("unreachable")


def init_ray(address: str | None, num_cpus: int | None = None) -> bool:
    """Connects to ``address`` or starts a private local Ray (dashboard on 127.0.0.1 only).

    A local start that misses Ray's fixed 30 s node registration window (a busy machine) is
    retried (:func:`ray_init`).

    A local run uses ``address="local"`` so that it never attaches to another user's Ray
    instance on the same machine; pass ``--ray-address auto`` to join a running cluster.

    Inside :func:`rllib_cohet.quiet.quiet_notices` the Ray started or joined is quiet
    (:func:`rllib_cohet.quiet.ray_init_kwargs`).

    Returns:
        Whether this call initialised Ray (``False``: it already was; leave it running).
    """
    import ray

    from rllib_cohet.quiet import ray_init_kwargs

    quiet = ray_init_kwargs(local=not address)  # {} unless inside quiet_notices
    if ray.is_initialized():
        return False
    if address:
        # A cluster's (or a submitted job's) runtime_env is the cluster's business; our
        # processes pin torch threads themselves (rllib_cohet.process_setup).
        ray.init(address=address, **quiet)
    else:
        ray_init(  # a start-up timeout on a busy machine: started again
            address="local",
            num_cpus=num_cpus or os.cpu_count() or 1,
            include_dashboard=False,
            dashboard_host="127.0.0.1",
            runtime_env={"env_vars": THREAD_ENV, **quiet.pop("runtime_env", {})},
            **quiet,
        )
    return True


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[bool]:
    """``with ray_session(...):`` runs its block with Ray up (:func:`init_ray`'s arguments)
    and shuts Ray down after it, error or not, if this call started it.

    Yields:
        Whether this session started Ray (``False``: Ray was up already; it stays up).
    """
    started = init_ray(address, num_cpus)
    try:
        yield started
    finally:
        if started:
            import ray

            ray.shutdown()
