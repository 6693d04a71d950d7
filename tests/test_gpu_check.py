"""The GPU check's Ray-free tier runs on a machine without Ray, on the CPU where no CUDA is."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
#: Python run with Ray (and the packages GPU machines lack) made unimportable.
NO_RAY = ("import sys\n"
          "for m in ('ray', 'tree', 'lz4', 'ormsgpack', 'jsonschema', 'tensorboardX'):\n"
          "    sys.modules[m] = None\n")


def _python(code: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "CUDA_VISIBLE_DEVICES": "", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", NO_RAY + code, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)


def test_tier_one_imports_without_ray():
    proc = _python(
        "import rllib_cohet.envs.vmas_batch, rllib_cohet.envs.scenario_probe\n"
        "import rllib_cohet.nn.joint_trunk, rllib_cohet.intrinsic\n"
        "import rllib_cohet.learners.joint_ppo_terms\n"
        "from rllib_cohet.nn import HetGPPOConv\n"
        "print('ray' in sys.modules and sys.modules['ray'] is None)\n")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True"]


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the CPU fallback")
def test_gpu_check_runs_on_the_cpu_without_ray():
    proc = _python("import runpy; sys.argv = ['gpu_check.py', '--quick']\n"
                   "runpy.run_path('benchmarks/gpu_check.py', run_name='__main__')\n")
    lines = proc.stdout.strip().splitlines()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for check in ("batch", "parity", "sampling", "update"):
        assert any(line.startswith(f"ok   {check}") for line in lines), (check, lines)
    assert "skip rllib: Ray is not installed" in proc.stdout
    assert lines[-1].startswith("gpu_check: all 4 checks passed ON THE CPU"), lines[-1]
    syncs = [line for line in lines if "host syncs/step" in line]
    assert len(syncs) == 2  # the two --quick sizes


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_require_cuda_without_a_gpu_exits_2():
    proc = _python("import runpy; sys.argv = ['gpu_check.py', '--require-cuda']\n"
                   "runpy.run_path('benchmarks/gpu_check.py', run_name='__main__')\n")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stdout.strip().splitlines()[-1].startswith(
        "gpu_check: FAILED: --require-cuda but torch")
