"""keep_freed_memory (rllib_cohet/allocator.py): the pages of freed large tensors are reused.

Each case runs in a fresh interpreter, as glibc's settings are per process: it repeats a
forward and backward pass whose activations are 41 MB each (10000 pages of 4 KiB; glibc maps
anything above 32 MiB apart) and counts the page faults of each pass (resource.getrusage)
once the heap has settled: the median of passes 9-12 (it settled within 6 passes in 5 runs
out of 5).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PAGES = 40000 * 256 * 4 // 4096  # one activation: 10000 pages

CHILD = """
import resource, statistics, torch
import rllib_cohet
from rllib_cohet.allocator import keep_freed_memory
torch.manual_seed(0)
layer, x = torch.nn.Linear(256, 256), torch.randn(40000, 256)
faults = []
for _ in range(12):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    layer(torch.tanh(layer(x))).sum().backward()
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(keep_freed_memory(), int(statistics.median(faults[-4:])), float(layer.weight.grad.sum()))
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
    assert faults < PAGES // 25  # median per pass: the freed pages come back without faults
    # glibc's defaults: every activation is a fresh mapping, each of its pages faults
    default, default_faults, default_grad = _child(RLLIB_COHET_MALLOC="default")
    assert default == "False"
    assert default_faults >= 2 * PAGES
    assert grad == default_grad  # the same arithmetic, bit for bit
