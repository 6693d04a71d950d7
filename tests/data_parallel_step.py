"""One HetGPPO learner update on a fixed batch, as learner ``rank`` of ``world`` (a process).

``python tests/data_parallel_step.py RANK WORLD PORT OUT [SHARING]``: with ``WORLD`` = 2 two such
processes form a gloo group and each takes its half of the rows (rows ``rank * R ..``); with
``WORLD`` = 1 the one learner takes all ``2 R`` rows as one minibatch. Every process writes
its parameters after the step and the gradients it stepped with to ``OUT`` (``.npz``).
Used by tests/test_data_parallel.py.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.distributed as dist  # noqa: E402

R = 24  # rows per learner
N_AGENTS = 3


def main(rank: int, world: int, port: int, out: str, sharing: str = "none") -> None:
    torch.set_num_threads(1)
    from ray.rllib.core.columns import Columns
    from ray.rllib.evaluation.postprocessing import Postprocessing
    from ray.rllib.policy.sample_batch import MultiAgentBatch, SampleBatch

    from rllib_cohet.config import build_ppo_config
    from rllib_cohet.envs import VmasBatch, VmasConfig

    if world > 1:
        dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank,
                                world_size=world)
    env_config = {"scenario_kwargs": {"n_agents": N_AGENTS}}
    config = build_ppo_config(
        "navigation", **env_config, num_learners=world if world > 1 else 0, seed=7,
        sharing=sharing,
        **{"train_batch_size_per_learner": R * (3 - world), "num_epochs": 1,
                  "minibatch_size": R * (3 - world), "shuffle_batch_per_epoch": False,
                  "grad_clip": 0.5})
    vmas = VmasBatch(VmasConfig.from_dict({"scenario": "navigation", **env_config}), 1)
    spaces = {a: (vmas.observation_space, vmas.action_space) for a in vmas.agent_ids}
    torch.manual_seed(0)
    learner = config.build_learner(spaces=spaces)
    S, A = vmas.observation_space.shape[0], vmas.action_space.shape[0]
    rng = np.random.default_rng(0)
    rows = slice(rank * R, (rank + 1) * R) if world > 1 else slice(0, 2 * R)
    batches = {}
    for aid in vmas.agent_ids:  # the same 2R rows in every process; each takes its own
        obs = rng.uniform(-1, 1, (2 * R, S)).astype(np.float32)
        obs[:, -4:-2] *= 0.3  # positions close together: neighbours exchange messages
        data = {
            Columns.OBS: obs,
            Columns.ACTIONS: rng.uniform(-1, 1, (2 * R, A)).astype(np.float32),
            Columns.ACTION_LOGP: rng.normal(-2, 0.3, 2 * R).astype(np.float32),
            Columns.ACTION_DIST_INPUTS: rng.normal(0, 0.5, (2 * R, 2 * A)).astype(np.float32),
            Postprocessing.ADVANTAGES: rng.normal(0, 1, 2 * R).astype(np.float32),
            Postprocessing.VALUE_TARGETS: rng.normal(0, 1, 2 * R).astype(np.float32),
        }
        batches[aid] = SampleBatch({k: v[rows] for k, v in data.items()})
    batch = MultiAgentBatch(batches, env_steps=len(batches[vmas.agent_ids[0]]))
    def params() -> dict[str, torch.Tensor]:
        return {f"{mid}/{k}": v.detach().clone() for mid in learner.module.keys()
                for k, v in learner.module[mid].state_dict().items()}

    before = params()
    learner.update(batch=batch, minibatch_size=R * (3 - world), num_epochs=1,
                   shuffle_batch_per_epoch=False)
    after = {k: v.numpy() for k, v in params().items()}
    moved = max(float((torch.as_tensor(after[k]) - before[k]).abs().max()) for k in before)
    # The gradients the optimizers stepped with (averaged over learners, then clipped).
    grads = {f"grad:{mid}/{k}": p.grad.numpy() for mid in learner.module.keys()
             for k, p in learner.module[mid].named_parameters() if p.grad is not None}
    np.savez(out, moved=moved, **after, **grads)
    if world > 1:
        dist.destroy_process_group()


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], *sys.argv[5:6])
