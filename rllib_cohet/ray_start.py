"""``ray.init`` that survives a busy machine: Ray's node start is retried when it times out.

Ray 2.61 gives a new node's raylet a fixed 30 s to register with the GCS (a constant in
``ray/_private/node.py``, not a setting) and raises "The current node timed out during
startup" when it does not. On a machine whose cores are busy with other work (another Ray
instance, a test suite) that window can pass; the node is then shut down and started again,
up to :data:`ATTEMPTS` times in all. Any other error is raised at once.
"""

from __future__ import annotations

import sys
from typing import Any

ATTEMPTS = 3
#: The text of Ray's error for a node that missed its registration window.
STARTUP_TIMEOUT = "timed out during startup"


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
