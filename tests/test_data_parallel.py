"""Several learners (``num_learners: 2``, gloo on CPU): the same step as one learner."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rllib_cohet.config import build_ppo_config

ROOT = Path(__file__).resolve().parent.parent
STEP = ROOT / "tests" / "data_parallel_step.py"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
       "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("sharing", ["none", "all"])
def test_two_learners_take_one_learners_step_on_the_union_of_their_rows(tmp_path, sharing):
    """Shuffling off, one minibatch each: 2 x 24 rows vs one learner on all 48 rows (also
    with every agent's parameters shared)."""
    port = _port()
    procs = [subprocess.Popen([sys.executable, str(STEP), str(r), "2", str(port),
                               str(tmp_path / f"rank{r}.npz"), sharing], env=ENV,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for r in range(2)]
    ref = subprocess.run([sys.executable, str(STEP), "0", "1", "0", str(tmp_path / "one.npz"),
                          sharing], env=ENV, capture_output=True, text=True, timeout=600)
    assert ref.returncode == 0, ref.stderr[-3000:]
    for p in procs:
        out, _ = p.communicate(timeout=600)
        assert p.returncode == 0, out[-3000:]
    r0, r1, one = (np.load(tmp_path / f"{n}.npz") for n in ("rank0", "rank1", "one"))
    keys = [k for k in one.files if k != "moved"]
    assert sorted(keys) == sorted(k for k in r0.files if k != "moved")
    assert any(k.startswith("grad:") for k in keys) and float(one["moved"]) > 1e-6
    diff = {k: float(np.abs(r0[k] - one[k]).max()) for k in keys}
    assert max(np.abs(r0[k] - r1[k]).max() for k in keys) == 0  # the learners stay in sync
    assert max(diff.values()) < 1e-5, sorted(diff.items(), key=lambda kv: -kv[1])[:3]
    if sharing == "all":  # every agent is agent_0's network, on every learner
        for k in keys:
            if k.startswith("agent_") and not k.startswith("agent_0/"):
                assert np.array_equal(r0[k], r0["agent_0/" + k.partition("/")[2]]), k
        assert not any(k.startswith("grad:agent_1") for k in keys)  # only owners step
    print(f"2 learners vs 1 on the union: max |param diff| "
          f"{max(v for k, v in diff.items() if not k.startswith('grad:')):.1e}, max |grad "
          f"diff| {max(v for k, v in diff.items() if k.startswith('grad:')):.1e}")


def _config(variant: str, num_learners: int):
    return build_ppo_config(
        "navigation", variant, **{"scenario_kwargs": {"n_agents": 2}, "max_steps": 20},
        num_envs_per_env_runner=4, num_learners=num_learners, seed=1,
        **{"train_batch_size_per_learner": 40, "minibatch_size": 20, "num_epochs": 2})


# cohet_team only: its learner is HetGPPO's (CoHetHetGPPOLearner = CoHetLearnerMixin +
# HetGPPOLearner) plus the dynamics module, so it runs hetgppo's data-parallel path too
# (whose step the test above checks against one learner).
@pytest.mark.parametrize("variant", ["cohet_team"])
def test_two_learners_train_and_checkpoints_move_between_1_and_2(variant, ray_session,
                                                                  tmp_path):
    from ray.rllib.algorithms.algorithm import Algorithm

    algo = _config(variant, 2).build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        assert result["num_env_steps_sampled_lifetime"] == 2 * 80  # 2 learners x 40 steps
        learners = result["learners"]
        assert all(np.isfinite(learners[a]["policy_loss"]) for a in ("agent_0", "agent_1"))
        if variant == "cohet_team":
            assert np.isfinite(learners["agent_0"]["dynamics_loss"])
        # Two remote learners in one torch process group, still holding the same weights.
        def view(learner) -> tuple[bool, list[float], list[float]]:  # runs on each learner
            from rllib_cohet.learners.gradient_all_reduce import data_parallel

            last = sorted(learner.module.keys())[-1]  # cohet_dynamics with CoHet
            return data_parallel(), *([float(p.sum()) for p in learner.module[m].parameters()]
                                      for m in ("agent_0", last))

        states = [r.get() for r in algo.learner_group.foreach_learner(view)]
        assert [s[0] for s in states] == [True, True]
        assert states[0][1] == states[1][1] and states[0][2] == states[1][2]
        path = algo.save(str(tmp_path / "two")).checkpoint.path
        weights = algo.get_module("agent_0").get_state()
    finally:
        algo.stop()
    one = Algorithm.from_checkpoint(path, config=_config(variant, 0))  # 2 learners -> 1
    try:
        restored = one.get_module("agent_0").get_state()
        assert all(np.array_equal(weights[k], restored[k]) for k in weights)
        one.train()
        path = one.save(str(tmp_path / "one")).checkpoint.path
        weights = one.get_module("agent_0").get_state()
    finally:
        one.stop()
    two = Algorithm.from_checkpoint(path, config=_config(variant, 2))  # and back
    try:
        restored = two.get_module("agent_0").get_state()
        assert all(np.array_equal(weights[k], restored[k]) for k in weights)
        assert two.train()["training_iteration"] == 4
    finally:
        two.stop()


def test_half_a_learner_is_refused(tmp_path):
    body = ("x:\n  env: navigation\n  run: PPO\n  runner: {num_learners: 0.5}\n"
            "  variant: hetgppo\n")
    path = tmp_path / "x.yaml"
    path.write_text(body)
    proc = subprocess.run([sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(path)],
                          env=ENV, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"rllib: error: {path}: runner.num_learners must be an integer >= 0, got 0.5 (float)"]
