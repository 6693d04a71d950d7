"""benchmarks/reproduce.py: which experiments a sweep (re)runs, and tables from partial results."""

from __future__ import annotations

import importlib.util
import math
import shutil
import sys
from pathlib import Path

import pytest
from trial_files import write_trial

ROOT = Path(__file__).resolve().parent.parent
NAN = math.nan


@pytest.fixture(scope="module")
def reproduce():
    spec = importlib.util.spec_from_file_location("reproduce", ROOT / "benchmarks" /
                                                  "reproduce.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["reproduce"] = module
    spec.loader.exec_module(module)
    return module


def _args(reproduce, tmp_path: Path, *extra: str):
    return reproduce.parse_args(["--results", str(tmp_path / "res"), "--docs",
                                 str(tmp_path / "docs"), "--steps", "12000",
                                 "--table3-steps", "6000", "--seeds", "2", *extra])


def test_plan_covers_tables_1_and_3_through_the_user_configs(reproduce, tmp_path):
    args = _args(reproduce, tmp_path)
    jobs = reproduce.plan(args)
    assert len(jobs) == 6 * 4 + 6
    assert all((ROOT / j.config).is_file() for j in jobs)
    first = jobs[0]
    assert (first.name, first.iterations) == ("flocking_ippo", 2)
    cmd = reproduce.command(first, args, "new")
    assert cmd[1:6] == ["-m", "rllib_cohet.cli", "train", "-f", str(ROOT / first.config)]
    assert "--num-samples" in cmd and cmd[cmd.index("--num-samples") + 1] == "2"
    assert "config.lr=0.0003" in cmd and "runner.seed=0" in cmd
    t3 = [j for j in jobs if j.name.startswith("navigation_team n=")]
    assert [j.overrides[-1] for j in t3][-1] == "environment.scenario_kwargs.n_agents=16"
    assert reproduce.command(t3[0], args, "resume")[-3:] == ["--resume", "--num-cpus", "1"]


def test_finished_experiments_are_skipped_and_unfinished_ones_resumed(reproduce, tmp_path):
    args = _args(reproduce, tmp_path)
    job = reproduce.plan(args)[0]
    assert job.state(2) == "new"  # nothing on disk
    write_trial(job.folder / "t0", "ippo", 0, [1.0, 2.0])
    assert job.state(2) == "new"  # one seed, and no Tune state to resume from
    (job.folder / "tuner.pkl").write_bytes(b"")
    assert job.state(2) == "resume"
    write_trial(job.folder / "t1", "ippo", 1, [1.0])  # seed 1 stopped after 1 of 2
    assert job.state(2) == "resume"
    shutil.rmtree(job.folder / "t1")  # ... and after --resume it has finished
    write_trial(job.folder / "t1", "ippo", 1, [1.0, 3.0])
    assert job.state(2) == "done"


def test_report_from_partial_results(reproduce, tmp_path):
    args = _args(reproduce, tmp_path, "--scenarios", "sampling", "navigation")
    table1 = args.results / "table1"
    # sampling: every variant, 2 seeds, 2 iterations; 2 agents -> agent return = team / 2.
    for k, v in enumerate(("ippo", "hetgppo", "cohet_team", "cohet_self")):
        for seed in (0, 1):
            r_int = ([-0.5, -0.1 * (k + seed)], [-0.5, -0.1 * (k + seed)]) if k >= 2 else None
            write_trial(table1 / f"sampling_{v}" / f"s{seed}", v, seed,
                        [NAN, 10.0 * k + 2.0 * seed], r_int)
    # navigation: only HetGPPO seed 0, and it stopped early (1 of 2 iterations).
    write_trial(table1 / "navigation_hetgppo" / "s0", "hetgppo", 0, [5.0], scenario="navigation")
    text = reproduce.report(args, reproduce.plan(args)).read_text()
    lines = {}  # scenario -> its Table 1 row (the first row naming it)
    for line in text.splitlines():
        if line.startswith("| "):
            lines.setdefault(line.split(" | ")[0].lstrip("| "), line)
    # hetgppo team returns 10 and 12: 11 +- 1.414; agent 5.5 +- 0.707.
    assert "| 11.000 ± 1.414 | 5.500 ± 0.707 |" in lines["sampling"]
    assert lines["navigation"].count("n/a") == 8  # the unfinished run is not counted
    ordering = [line for line in text.splitlines() if "cohet_self > cohet_team" in line]
    assert ordering and "| yes | yes | cohet_self |" in ordering[0]
    assert "| navigation | (incomplete) |" in text
    # Table 2: team r_int finals (-0.5 - 0.2) / 2, (-0.5 - 0.3) / 2 -> -0.375 +- 0.035 raw;
    # added = 0.05 x raw (plain mode, beta 0.05): -0.01875 +- 0.00177; |diff| 0.05 x 0.05.
    t2 = [line for line in text.splitlines() if line.startswith("| sampling | -")][0]
    assert t2 == ("| sampling | -0.019 ± 0.002 | -0.021 ± 0.002 | 0.0025 | -0.375 ± 0.035 | "
                  "-0.425 ± 0.035 |")
    assert "comparable to the *added* columns" in text
    assert "These runs: beta 0.05 plain." in text
    assert (args.docs / "sampling_team_return.png").is_file()
