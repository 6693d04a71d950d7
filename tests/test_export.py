"""``rllib export``: one agent alone, as TorchScript, reproduces the joint forward's actions."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import waiting

# Outside any capsys capture (see test_cli.py): Ray binds log handlers on import.
import rllib_cohet.train  # noqa: F401
from rllib_cohet import cli
from rllib_cohet.config import build_ppo_config

N_AGENTS = 3

#: Runs on the robot's side: torch and numpy only. Each agent computes its message, "hears"
#: the others' within comm_radius, measures e_ij, and acts.
ROBOTS = r'''
import json, sys
import numpy as np
import torch

folder = sys.argv[1]
rec = np.load(f"{folder}/recorded.npz")
obs = torch.as_tensor(rec["obs"])  # [R, n, S]
n = obs.shape[1]
agents, metas = [], []
for k in range(n):
    extra = {"meta.json": ""}
    agents.append(torch.jit.load(f"{folder}/agent_{k}.pt", _extra_files=extra))
    metas.append(json.loads(extra["meta.json"]))
with torch.no_grad():
    z = torch.stack([agents[k].message(obs[:, k]) for k in range(n)], dim=1)  # broadcast
    actions, messages, deaf = [], [], []
    for i in range(n):
        m = metas[i]
        p = obs[..., m["position"][0]:m["position"][1]]
        v = obs[..., m["velocity"][0]:m["velocity"][1]]
        others = [j for j in range(n) if j != i]
        e_ij = torch.cat([p[:, others] - p[:, i:i + 1], v[:, others] - v[:, i:i + 1]], dim=-1)
        mask = torch.linalg.vector_norm(p[:, others] - p[:, i:i + 1], dim=-1) <= m["comm_radius"]
        a, z_i = agents[i](obs[:, i], z[:, others], e_ij, mask)
        actions.append(a)
        messages.append(z_i)
        deaf.append(agents[i](obs[:, i], z[:, others], e_ij, torch.zeros_like(mask))[0])
np.savez(f"{folder}/robots.npz", actions=torch.stack(actions, 1).numpy(),
         deaf=torch.stack(deaf, 1).numpy(),
         messages=torch.stack(messages, 1).numpy(), z=z.numpy())
print(sorted(m for m in sys.modules if m.split(".")[0] in ("ray", "rllib_cohet")))
'''


@pytest.fixture(scope="module")
def run(ray_session, tmp_path_factory):
    """A 3-agent navigation checkpoint after one iteration, and recorded joint-forward actions."""
    folder = tmp_path_factory.mktemp("export")
    config = build_ppo_config(
        "navigation", **{"scenario_kwargs": {"n_agents": N_AGENTS}, "max_steps": 50},
        num_envs_per_env_runner=8, seed=3,
        **{"train_batch_size_per_learner": 80, "minibatch_size": 80, "num_epochs": 1})
    algo = config.build_algo()
    try:
        algo.train()  # the weights move off their initialisation
        path = Path(algo.save(str(folder / "run")).checkpoint.path)
        runner = algo.env_runner
        batch = runner.env.batch
        obs_seen, actions, embeddings = [], [], []
        obs = batch.reset(seed=5)
        joint = runner.module
        for t in range(10):  # the joint forward, deterministic, as the runner acts
            _, to_env, _ = runner.act(obs, explore=False, random_actions=False, t=t)
            obs_seen.append(obs.clone())
            actions.append(to_env)
            z = torch.stack([joint[a].embed(obs[:, k]) for k, a in enumerate(joint.agent_ids)],
                            dim=1)
            embeddings.append(z.detach())
            obs, *_ = batch.step(to_env)
    finally:
        algo.stop()
    obs = torch.cat(obs_seen).numpy()  # [R, n, S], R = 10 steps x 8 sub-envs
    np.savez(folder / "recorded.npz", obs=obs, actions=torch.cat(actions).numpy(),
             z=torch.cat(embeddings).numpy())
    return path, folder


def test_exported_agents_reproduce_the_joint_forward_without_ray(run, capsys):
    path, folder = run
    for k in range(N_AGENTS):
        out = folder / f"agent_{k}.pt"
        assert cli.main(["export", str(path), "--agent", f"agent_{k}", "--out", str(out)]) == 0
        assert f"wrote {out}: agent_{k} of {path.name}" in capsys.readouterr().out
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    script = folder / "robots.py"
    script.write_text(ROBOTS)
    proc = waiting.run([sys.executable, str(script), str(folder)],
                       env={**env, "OMP_NUM_THREADS": "1"}, cwd=folder)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == "[]"  # neither Ray nor rllib_cohet was imported
    rec, got = np.load(folder / "recorded.npz"), np.load(folder / "robots.npz")
    np.testing.assert_allclose(got["actions"], rec["actions"], atol=1e-5, rtol=0)
    np.testing.assert_allclose(got["z"], rec["z"], atol=1e-5, rtol=0)
    np.testing.assert_allclose(got["messages"], got["z"], atol=1e-6, rtol=0)
    # The messages mattered: some agents had neighbours, and dropping them changes actions.
    meta = json.loads(torch.jit.load(str(folder / "agent_0.pt"),
                                     _extra_files=(extra := {"meta.json": ""})) and
                      extra["meta.json"])
    p = rec["obs"][..., meta["position"][0]:meta["position"][1]]
    dist = np.linalg.norm(p[:, :, None] - p[:, None], axis=-1)
    heard = (dist <= meta["comm_radius"]).sum(-1) > 1  # [R, n]: has a neighbour
    assert heard.any()
    change = np.abs(got["deaf"] - rec["actions"]).max(-1)
    assert change[heard].min() > 1e-6 and change[~heard].max() == 0
    assert meta["agent"] == "agent_0" and meta["action_dim"] == 2
    print(f"exported agents vs joint forward: max |a diff| "
          f"{np.abs(got['actions'] - rec['actions']).max():.2e} over {rec['obs'].shape[0]} "
          f"rows x {N_AGENTS} agents")


def test_alone_an_exported_agent_is_the_module_without_neighbours(run, capsys):
    path, folder = run
    out = folder / "agent_1_alone.pt"
    assert cli.main(["export", str(path), "--agent", "agent_1", "--out", str(out)]) == 0
    agent = torch.jit.load(str(out))
    from rllib_cohet.export import load_agent_module

    module = load_agent_module(path, "agent_1")
    obs = torch.as_tensor(np.load(folder / "recorded.npz")["obs"][:, 1])
    with torch.no_grad():
        a, _ = agent(obs, torch.zeros(len(obs), 0, 64), torch.zeros(len(obs), 0, 4),
                     torch.zeros(len(obs), 0, dtype=torch.bool))  # K = 0: no one in range
        mean = module.forward_inference({"obs": obs})["action_dist_inputs"][:, :2]
    np.testing.assert_allclose(a.numpy(), mean.clamp(-1, 1).numpy(), atol=1e-6)


@pytest.mark.parametrize("flags, expected", [
    (["--agent", "agent_9"], "--agent 'agent_9' is not an agent of"),
    (["--agent", "agent_0", "--out", "x.onnx"], "--out must end in .pt, got 'x.onnx'"),
])
def test_bad_export_requests_exit_2(run, flags, expected, capsys):
    path, _ = run
    assert cli.main(["export", str(path), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err
    if "agent_9" in expected:
        assert "(it has ['agent_0', 'agent_1', 'agent_2'])" in err[0]
