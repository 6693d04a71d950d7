"""keep_freed_memory (rllib_cohet/allocator.py): the pages of freed large tensors are reused.

Each case runs in a fresh interpreter, as glibc's settings are per process: it repeats a
forward and backward pass whose activations are 41 MB each (10000 pages of 4 KiB; glibc maps
anything above 32 MiB apart) and counts the page faults (resource.getrusage) of passes
5-16, once the heap has mostly settled: in 12 runs of ours it settled within 5 passes, and
passes 5-16 still re-faulted one activation now and then (0-3 times), where glibc's defaults
fault at least two activations every pass.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PAGES = 40000 * 256 * 4 // 4096  # one activation: 10000 pages

CHILD = """
import resource, torch
from rllib_cohet.allocator import keep_freed_memory
applied = keep_freed_memory()  # what rllib_cohet.process_setup.setup_process does first
torch.manual_seed(0)
layer, x = torch.nn.Linear(256, 256), torch.randn(40000, 256)
faults = []
for _ in range(16):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    layer(torch.tanh(layer(x))).sum().backward()
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(applied, sum(faults[4:]), float(layer.weight.grad.sum()))
"""


def _child(**env: str) -> tuple[str, int, float]:
    out = subprocess.run([sys.executable, "-c", CHILD], env={**os.environ, **env},
                         capture_output=True, text=True, timeout=300, check=True).stdout
    applied, faults, grad = out.split()[-3:]
    return applied, int(faults), float(grad)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc only")
def test_freed_pages_are_reused_the_numbers_unchanged_unless_opted_out():
    applied, faults, grad = _child()
    assert applied == "True"
    # glibc's defaults: every activation is a fresh mapping, each of its pages faults
    default, default_faults, default_grad = _child(RLLIB_COHET_MALLOC="default")
    assert default == "False"
    assert default_faults >= 12 * 2 * PAGES  # passes 5-16, two activations or more each
    assert faults <= default_faults // 5  # ours: the freed pages come back, a few refaults
    assert grad == default_grad  # the same arithmetic, bit for bit
