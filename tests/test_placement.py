"""Bad devices and resources: exit 2 with one line before Ray starts (rllib_cohet.placement)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import torch
from waiting import run

from rllib_cohet.config import build_ppo_config
from rllib_cohet.placement import check_device, check_placement, trial_resources
from rllib_cohet.settings import ExperimentError, RunSettings

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
NO_CUDA = not torch.cuda.is_available()
#: Runs the CLI, then says whether Ray was ever initialised in the process.
CODE = ("import sys; from rllib_cohet.cli import main; rc = main(sys.argv[1:]); "
        "ray = sys.modules.get('ray'); print('ray started:', bool(ray and ray.is_initialized()));"
        " sys.exit(rc)")


def _train_error(tmp_path: Path, *sets: str, flags: tuple[str, ...] = ()) -> str:
    argv = ["train", "-f", str(SMOKE), "--storage-path", str(tmp_path), *flags]
    for s in sets:
        argv += ["--set", s]
    proc = run([sys.executable, "-c", CODE, *argv], cwd=ROOT, env=ENV)
    err = [line for line in proc.stderr.strip().splitlines() if "WARNING" not in line]
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stdout.strip() == "ray started: False"
    assert len(err) == 1 and err[0].startswith("rllib: error: "), err
    return err[0]


def test_unknown_device_exits_2_naming_the_key_and_this_machine(tmp_path):
    line = _train_error(tmp_path, "environment.device=tpu")
    assert "environment.device 'tpu' is not a torch device name" in line
    assert "this machine has cpu" in line


@pytest.mark.skipif(not NO_CUDA, reason="this machine has CUDA")
def test_cuda_without_cuda_exits_2(tmp_path):
    line = _train_error(tmp_path, "environment.device=cuda")
    assert "environment.device 'cuda' is not available" in line
    assert "cpu only (torch sees no CUDA device)" in line and "environment.device=cpu" in line


@pytest.mark.skipif(not NO_CUDA, reason="this machine has CUDA")
@pytest.mark.parametrize("sets, key", [
    (("runner.num_gpus_per_learner=1",), "runner.num_gpus_per_learner 1 "),
    (("runner.num_env_runners=1", "runner.num_gpus_per_env_runner=0.5"),
     "runner.num_gpus_per_env_runner 0.5"),
])
def test_gpus_this_machine_lacks_exit_2(tmp_path, sets, key):
    line = _train_error(tmp_path, *sets)
    assert key in line and "this machine has cpu only" in line


def test_gpus_per_env_runner_without_remote_runners_exits_2(tmp_path):
    line = _train_error(tmp_path, "runner.num_gpus_per_env_runner=0.5")
    assert "has no effect with runner.num_env_runners 0" in line


def test_cuda_env_in_a_process_without_a_gpu_exits_2():
    with pytest.raises(ExperimentError, match="Ray hides the GPU from EnvRunners"):
        from rllib_cohet.placement import check_gpu_placement

        check_gpu_placement(RunSettings.from_keywords(
            "navigation", device="cuda", num_env_runners=2))


def test_trial_that_never_fits_the_local_ray_exits_2_naming_num_cpus(tmp_path):
    line = _train_error(tmp_path, "runner.num_learners=2", flags=("--num-cpus", "2"))
    assert "a trial needs 3 CPU(s) and 0 GPU(s) (1 main process + 2 learner(s))" in line
    assert "the local Ray has 2 CPU(s)" in line and "--num-cpus 3" in line
    assert "runner.num_learners" in line


def _smoke_config(**settings):
    return build_ppo_config("navigation", num_envs_per_env_runner=4, max_steps=10, **settings)


def test_trial_resources_and_the_cluster_warning():
    run_settings = RunSettings.from_keywords("navigation", num_learners=2)
    config = _smoke_config(num_learners=2)
    need = trial_resources(config)
    assert (need.cpus, need.gpus) == (3.0, 0.0)
    warning = check_placement(run_settings, config, local_cpus=None,
                              cluster={"CPU": 2.0, "GPU": 0.0})
    assert warning.startswith("warning: a trial needs 3 CPU(s)") and "\n" not in warning
    assert check_placement(run_settings, config, local_cpus=None, cluster={"CPU": 4.0}) is None
    assert check_placement(run_settings, config, local_cpus=3) is None


def test_gpus_the_cluster_lacks_are_an_error():
    run_settings = RunSettings.from_keywords("navigation", num_gpus_per_learner=0.5)
    config = _smoke_config(num_gpus_per_learner=0.5)
    assert trial_resources(config).gpus == 0.5
    with pytest.raises(ExperimentError, match="the cluster has 0 GPU"):
        check_placement(run_settings, config, local_cpus=None, cluster={"CPU": 8.0})
    assert check_placement(run_settings, config, local_cpus=None,
                           cluster={"CPU": 8.0, "GPU": 1.0}) is None


def test_one_gpu_layout_asks_for_one_gpu_in_one_group():
    """docs/gpu.md's layout: learner 0.5 in the main process + 2 runners x 0.25 = 1 GPU."""
    config = _smoke_config(num_gpus_per_learner=0.5, num_env_runners=2,
                           num_gpus_per_env_runner=0.25)
    need = trial_resources(config)
    assert need.gpus == 1.0 and [b.get("GPU", 0) for b in need.bundles] == [0.5, 0.25, 0.25]
    assert config.num_gpus_per_env_runner == 0.25


def test_device_names():
    check_device("cpu")
    check_device("cuda", local=False)  # a cluster's GPUs are checked against the cluster
    with pytest.raises(ExperimentError, match="not a torch device name"):
        check_device("gpu0")
    with pytest.raises(ExperimentError, match="VMAS runs on 'cpu' or 'cuda' only"):
        check_device("meta")
