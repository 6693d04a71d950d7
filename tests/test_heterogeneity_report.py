"""The heterogeneity result (issue 39 item 4): its CSV row and its section of results.md."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from rllib_cohet.campaign.cli import parse_args
from rllib_cohet.campaign.heterogeneity import (
    COLUMNS,
    CSV_NAME,
    NOISE,
    HetJob,
    noise_column,
    plan,
    report_lines,
    row_of,
)
from rllib_cohet.campaign.report import write_report
from rllib_cohet.runs import AGENT_RETURN, ENV_STEPS, ITERATION, TEAM_RETURN, Run

NAN = math.nan


def _row(scenario: str, variant: str, seed: int, team: float, snd: float,
         noisy: tuple[float, ...]) -> dict:
    return {"key": f"{scenario}_{variant}_s{seed}", "scenario": scenario, "variant": variant,
            "seed": seed, "iterations": 4, "env_steps": 24000, "team_return": team,
            "agent_return": team / 4, "snd": snd, "eval_episodes": 30, "eval_snd": snd,
            **{noise_column(s): v for s, v in zip(NOISE, noisy, strict=True)},
            "commit": "abc1234"}


def _write(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def test_plan_is_18_runs_scenario_by_scenario_then_seed_by_seed():
    jobs = plan(4, 6000, 30, 3)
    assert len(jobs) == 18 and len({j.key for j in jobs}) == 18
    assert [j.key for j in jobs[:3]] == ["navigation_hetgppo_s0", "navigation_homgppo_s0",
                                         "navigation_cohet_team_s0"]
    assert {j.config for j in jobs} == {f"configs/{s}_{v}.yaml" for s in ("navigation",
                                        "sampling") for v in ("hetgppo", "homgppo", "team")}
    cmd = jobs[4].train_command(Path("res"), resume=False)
    assert cmd[cmd.index("--stop") + 1] == '{"training_iteration": 4}'
    assert "diversity.snd_interval=1" in cmd and "runner.seed=1" in cmd  # navigation, seed 1
    assert jobs[4].train_command(Path("res"), resume=True)[-3:] == ["--resume", "--num-cpus",
                                                                    "1"]
    ev = jobs[0].evaluate_command(Path("trial"), 30, Path("out.csv"))
    assert ev[ev.index("--shift") + 1] == "obs_noise=0@agent_0,0.1@agent_0,0.3@agent_0,1@agent_0"


def test_a_runs_row_holds_its_final_values_and_the_evaluations_returns():
    columns = {ITERATION: np.array([1.0, 2, 3, 4]), ENV_STEPS: np.array([6e3, 12e3, 18e3, 24e3]),
               TEAM_RETURN: np.array([NAN, 2.0, 4.0, 9.0]),
               AGENT_RETURN: np.array([NAN, 1.0, 2.0, 4.5]),
               "diversity/snd": np.array([0.5, 0.1, 0.2, 0.3])}
    run = Run(Path("t"), "exp", "sampling", "hetgppo", 1, 2, columns)
    shift = [{"x": f"{s:g}", "episodes": "30", "snd": "0.25", "team_return_mean": f"{10 - s:g}"}
             for s in NOISE]
    row = row_of(HetJob("sampling", "homgppo", 1, 4, 6000, 30), run, shift, "abc1234")
    assert list(row) == list(COLUMNS)
    assert (row["key"], row["iterations"], row["env_steps"]) == ("sampling_homgppo_s1", 4, 24000)
    assert row["team_return"] == pytest.approx(5.0)  # (2 + 4 + 9) / 3: the last 3 with a value
    assert row["agent_return"] == pytest.approx(2.5)
    assert row["snd"] == pytest.approx(0.2)  # (0.1 + 0.2 + 0.3) / 3
    assert (row["eval_snd"], row["eval_episodes"]) == ("0.25", "30")
    assert [row[noise_column(s)] for s in NOISE] == ["10", "9.9", "9.7", "9"]


def test_the_section_gives_mean_and_t_interval_over_seeds_per_cell(tmp_path):
    args = parse_args(["--results", str(tmp_path / "res"), "--docs", str(tmp_path / "docs"),
                       "--results-md", str(tmp_path / "results.md")])[0]
    assert "Heterogeneity" not in write_report(args).read_text()  # no CSV: no section
    rows = [_row("navigation", "hetgppo", s, team, 0.1 * (s + 1), (team, team - 1, team - 2,
                                                                   team - s))
            for s, team in enumerate((1.0, 2.0, 3.0))]
    rows += [_row("navigation", "homgppo", s, 5.0, 0.0, (5.0, 5.0, 5.0, 5.0)) for s in (0, 1)]
    _write(args.docs / CSV_NAME, rows)
    text = write_report(args).read_text()
    # seeds 1, 2, 3: mean 2, s = 1, t_{0.975,2} = 4.3027: half-width 4.3027 / sqrt(3) = 2.484
    # SND 0.1, 0.2, 0.3: 0.2 +- 0.2484; noise 1 = team - seed = 1 for each seed; drop at
    # noise 1 = (team - seed) - team: 0, -1, -2 -> -1 +- 2.484
    assert ("| navigation | hetgppo | 2 [-0.484, 4.48] | 0.2 [-0.0484, 0.448] | "
            "2 [-0.484, 4.48] | 1 [-1.48, 3.48] | 0 [-2.48, 2.48] | 1 [1, 1] | "
            "-1 [-3.48, 1.48] | 3 |") in text
    # identical seeds: a zero-width interval; HomGPPO's SND exactly 0
    assert "| navigation | homgppo | 5 [5, 5] | 0 [0, 0] | 5 [5, 5] |" in text
    section = text[text.index("## Heterogeneity"):text.index("## What a full-budget")]
    assert "| sampling |" not in section  # no rows: not reported
    assert "4 iterations, 24,000 env steps per run" in text
    assert "obs_noise=0@agent_0,0.1@agent_0,0.3@agent_0,1@agent_0" in text
    # placed after the paper's tables, before the full-budget section
    assert text.index("## Beta search") < text.index("## Heterogeneity") < text.index(
        "## What a full-budget run needs")
    assert ("- Not run yet: 13 of 18 runs (navigation_cohet_team_s0, navigation_cohet_team_s1, "
            "navigation_homgppo_s2, navigation_cohet_team_s2, sampling_hetgppo_s0, ") in text
    assert report_lines([]) == []
