"""The same seed gives the same initial policies in every process (no hash-order effects)."""

import os
import sys

from waiting import run

SCRIPT = """
from rllib_cohet.config import build_ppo_config
cfg = build_ppo_config("navigation", "hetgppo", seed=1, num_envs_per_env_runner=2)
runner = cfg.env_runner_cls(config=cfg)
print([round(float(next(runner.module[f"agent_{k}"].parameters()).sum()), 5) for k in range(4)])
"""


def test_initial_weights_do_not_depend_on_the_string_hash_seed():
    outputs = []
    for hash_seed in ("1", "2"):  # two orders of string hashing
        env = {**os.environ, "PYTHONHASHSEED": hash_seed, "OMP_NUM_THREADS": "1"}
        proc = run([sys.executable, "-c", SCRIPT], env=env)
        assert proc.returncode == 0, proc.stderr[-3000:]
        outputs.append(proc.stdout.strip().splitlines()[-1])
    assert len(set(outputs)) == 1, outputs
