"""A run trained with CUDA settings restores for evaluate, render and export without CUDA."""

from __future__ import annotations

import os
import pickle
import sys
from pathlib import Path

import pytest
import torch
from waiting import run

import rllib_cohet.config  # noqa: F401  (Ray's log handlers bound outside capsys)
import rllib_cohet.train  # noqa: F401
from rllib_cohet import cli
from rllib_cohet.evaluate import find_checkpoint

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
CTOR = "class_and_ctor_args.pkl"

pytestmark = pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")


@pytest.fixture(scope="module")
def cuda_checkpoint(tmp_path_factory) -> Path:
    """A smoke checkpoint whose stored settings say cuda (edited after a CPU run)."""
    storage = tmp_path_factory.mktemp("results")
    proc = run([sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(SMOKE),
                "--stop", '{"training_iteration": 1}', "--storage-path", str(storage)],
               cwd=ROOT, env=ENV)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ckpt = find_checkpoint(storage)
    with open(ckpt / CTOR, "rb") as f:
        stored = pickle.load(f)
    args, kwargs = stored["ctor_args_and_kwargs"]
    config = kwargs.get("config", args[0] if args else None)
    config = {**config, "env_config": {**config["env_config"], "device": "cuda"},
              "num_gpus_per_learner": 1}  # the stored config is a dict
    if "config" in kwargs:
        kwargs["config"] = config
    else:
        args = (config, *args[1:])
    stored["ctor_args_and_kwargs"] = (args, kwargs)
    from ray import cloudpickle

    with open(ckpt / CTOR, "wb") as f:
        cloudpickle.dump(stored, f)
    return ckpt


NOTE = ("rllib: note: this machine has no CUDA device; restoring with environment.device=cpu, "
        "runner.num_gpus_per_learner=0 (trained with environment.device=cuda, "
        "runner.num_gpus_per_learner=1)")


def _note(capsys) -> tuple[str, str]:
    out = capsys.readouterr()
    return out.out, [line for line in out.err.splitlines() if line.startswith("rllib:")]


def test_evaluate_and_render_a_cuda_run_on_the_cpu(cuda_checkpoint, ray_session, tmp_path,
                                                    capsys):
    with open(cuda_checkpoint / CTOR, "rb") as f:  # the stored settings do say cuda
        args, kwargs = pickle.load(f)["ctor_args_and_kwargs"]
    stored = kwargs.get("config", args[0] if args else None)
    assert stored["env_config"]["device"] == "cuda" and stored["num_gpus_per_learner"] == 1
    capsys.readouterr()
    assert cli.main(["evaluate", str(cuda_checkpoint), "--episodes", "2"]) == 0
    out, notes = _note(capsys)
    assert notes == [NOTE]
    assert "2 episodes, deterministic" in out and "team (sum)" in out
    gif = tmp_path / "ep.gif"
    assert cli.main(["render", str(cuda_checkpoint), "--out", str(gif), "--steps", "3",
                     "--size", "32"]) == 0
    out, notes = _note(capsys)
    assert notes == [NOTE] and gif.is_file() and "4 frames" in out


def test_export_a_cuda_run_on_the_cpu(cuda_checkpoint, tmp_path, capsys):
    out = tmp_path / "agent_0.pt"
    assert cli.main(["export", str(cuda_checkpoint), "--agent", "agent_0",
                     "--out", str(out)]) == 0
    agent = torch.jit.load(str(out))
    z = agent.message(torch.zeros(2, 22))
    assert z.device.type == "cpu" and torch.isfinite(z).all()
