"""The same seed gives the same initial policies in every process (no hash-order effects)."""

import os
import subprocess
import sys

SCRIPT = """
from rllib_cohet.config import build_ppo_config
cfg = build_ppo_config("navigation", "hetgppo", seed=1, num_envs_per_env_runner=2)
runner = cfg.env_runner_cls(config=cfg)
print([round(float(next(runner.module[f"agent_{k}"].parameters()).sum()), 5) for k in range(4)])
"""


def test_initial_weights_do_not_depend_on_the_string_hash_seed():
    outputs = []
    for hash_seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed, "OMP_NUM_THREADS": "1"}
        out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                             text=True, check=True).stdout.strip().splitlines()[-1]
        outputs.append(out)
    assert len(set(outputs)) == 1, outputs
