"""Importing the package changes nothing in the process (rllib_cohet/process_setup.py).

Each case runs in a fresh interpreter with torch's thread variables unset: glibc's malloc
settings and torch's thread pool are per process. What is observable of each setting:

- torch's threads: ``torch.get_num_threads()`` (compared with a fresh interpreter that only
  imports torch) and ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` in ``os.environ``, which
  :func:`~rllib_cohet.threads.pin_torch_threads` sets;
- malloc: whether a 64 MiB ``malloc`` is served by ``mmap`` (glibc's ``mallinfo2().hblks``,
  the count of mmapped chunks, goes up by one under glibc's defaults; ``M_MMAP_MAX`` 0, which
  :func:`~rllib_cohet.allocator.keep_freed_memory` sets, serves it from the heap).

The probe is shown to see both settings: after
:func:`~rllib_cohet.process_setup.setup_process` it finds them changed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

PROBE = """
import ctypes, json, os, sys

class MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]

def big_malloc_is_mmapped():
    libc = ctypes.CDLL(None)
    libc.mallinfo2.restype, libc.malloc.restype = MallInfo2, ctypes.c_void_p
    libc.malloc.argtypes = (ctypes.c_size_t,)
    libc.free.argtypes = (ctypes.c_void_p,)
    before = libc.mallinfo2().hblks
    block = libc.malloc(64 << 20)
    after = libc.mallinfo2().hblks
    libc.free(block)
    return after == before + 1

def state():
    import torch
    return {"threads": torch.get_num_threads(), "mmapped": big_malloc_is_mmapped(),
            "env": sorted(k for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS") if k in os.environ)}
"""

IMPORT_ONLY = PROBE + """
import rllib_cohet, rllib_cohet.settings, rllib_cohet.experiment, rllib_cohet.cli
import rllib_cohet.allocator
imported = state()
assert rllib_cohet.allocator._applied is None  # keep_freed_memory never ran
from rllib_cohet.process_setup import setup_process
setup_process()
print(json.dumps({"imported": imported, "set_up": state()}))
"""

TORCH_ONLY = PROBE + "print(json.dumps(state()))"

WITHOUT_TORCH = """
import importlib.abc, sys

class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in ("torch", "ray"):
            raise ImportError(f"{name} may not be imported here")
        return None

sys.meta_path.insert(0, Refuse())
import rllib_cohet, rllib_cohet.settings, rllib_cohet.experiment
from rllib_cohet.settings import RunSettings
run = RunSettings.create("navigation", "cohet_team", intrinsic={"beta": 0.1})
print(run.intrinsic.beta, sorted(m for m in sys.modules if m.partition(".")[0] in ("torch", "ray")))
"""


def _child(code: str) -> str:
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "RLLIB_COHET_MALLOC")}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().splitlines()[-1]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc only")
def test_import_leaves_torch_threads_and_malloc_as_they_were():
    fresh = json.loads(_child(TORCH_ONLY))
    seen = json.loads(_child(IMPORT_ONLY))
    assert fresh["mmapped"] and fresh["env"] == []  # glibc's defaults, no thread variables
    assert seen["imported"] == fresh  # the same threads, malloc's defaults, no variables
    # the probe sees both settings once a process of ours sets them up
    assert seen["set_up"] == {"threads": 1, "mmapped": False,
                              "env": ["MKL_NUM_THREADS", "OMP_NUM_THREADS"]}


def test_settings_import_without_torch_or_ray():
    assert _child(WITHOUT_TORCH) == "0.1 []"
