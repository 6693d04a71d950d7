"""What keeping freed memory (rllib_cohet/allocator.py) saves on a training iteration.

    OMP_NUM_THREADS=1 python benchmarks/allocator.py [--config configs/reference/...yaml]
        [--epochs 4] [--iterations 2]

Runs the same reference-profile iterations (default: reverse transport HetGPPO at the
campaign's batch, 6000 env steps on 30 sub-envs, with ``--epochs`` instead of the profile's 40
to keep it short) in two fresh processes, glibc's defaults (``RLLIB_COHET_MALLOC=default``)
first, then ours, one after the other. Prints per timed iteration (after one warm-up) wall,
user and system seconds, minor page faults and peak resident memory, then ours / default of
the median wall and CPU seconds, and whether the trained weights are the same bit for bit
(a SHA-256 of their bytes).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import hashlib, json, resource, sys, time
import numpy as np, ray, torch
from rllib_cohet.allocator import keep_freed_memory
from rllib_cohet.experiment import build_config, load_experiment
config, epochs, iterations = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
torch.manual_seed(0)
exp = load_experiment(config, ["config.train_batch_size_per_learner=6000",
                               "runner.num_envs_per_env_runner=30", "runner.seed=0",
                               f"config.num_epochs={epochs}"])
ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
algo = build_config(exp).build_algo()
algo.train()  # warm-up
rows = []
for _ in range(iterations):
    r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    algo.train()
    r1, t1 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    rows.append({"wall": t1 - t0, "user": r1.ru_utime - r0.ru_utime,
                 "sys": r1.ru_stime - r0.ru_stime, "faults": r1.ru_minflt - r0.ru_minflt,
                 "maxrss_gb": r1.ru_maxrss / 1e6})
weights = algo.learner_group.get_weights()
digest = hashlib.sha256()  # the raw bytes of every weight, in a fixed order
for module in sorted(weights):
    for name in sorted(weights[module]):
        digest.update(np.ascontiguousarray(weights[module][name]).tobytes())
digest = digest.hexdigest()
print("RESULT " + json.dumps({"applied": keep_freed_memory(), "rows": rows, "digest": digest}))
"""


def run(config: str, epochs: int, iterations: int, mode: str) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1"),
           "RLLIB_COHET_MALLOC": mode}
    out = subprocess.run([sys.executable, "-c", CHILD, config, str(epochs), str(iterations)],
                         cwd=ROOT, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out.split("RESULT ", 1)[1].splitlines()[0])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="configs/reference/reverse_transport_hetgppo.yaml")
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--iterations", type=int, default=2, help="timed, after one warm-up")
    args = p.parse_args()
    print(f"{args.config}: 6000 env steps, {args.epochs} epochs, {args.iterations} timed "
          f"iteration(s); load {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    results = {}
    for mode, name in (("default", "glibc default"), ("keep", "keep freed memory")):
        res = results[mode] = run(args.config, args.epochs, args.iterations, mode)
        for r in res["rows"]:
            print(f"  {name:18s} wall {r['wall']:6.1f} s  user {r['user']:6.1f}  sys "
                  f"{r['sys']:5.1f}  faults {r['faults'] / 1e6:5.2f}M  peak RSS "
                  f"{r['maxrss_gb']:.2f} GB", flush=True)

    def median(mode: str, key: str) -> float:
        return statistics.median(r[key] if key != "cpu" else r["user"] + r["sys"]
                                 for r in results[mode]["rows"])

    print(f"ours / default: wall {median('keep', 'wall') / median('default', 'wall'):.2f}, "
          f"CPU {median('keep', 'cpu') / median('default', 'cpu'):.2f}; applied: "
          f"{results['keep']['applied']} / {results['default']['applied']}; same weights: "
          f"{results['keep']['digest'] == results['default']['digest']}")


if __name__ == "__main__":
    main()
