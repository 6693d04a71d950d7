"""rllib_cohet.campaign (``rllib reproduce``): the plan, its resumable records, the sweep,
the report and the commits of the records."""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from trial_files import write_trial

from rllib_cohet.campaign import sweep as sweep_module
from rllib_cohet.campaign.cli import parse_args
from rllib_cohet.campaign.forget import forget
from rllib_cohet.campaign.git import commit_records, git_commit
from rllib_cohet.campaign.launch import command
from rllib_cohet.campaign.plan import chosen_beta, done_keys, plan, profile_beta
from rllib_cohet.campaign.records import (
    RunRecord,
    SearchRecord,
    append_records,
    read_curve,
    read_records,
    record,
    training_seconds,
)
from rllib_cohet.campaign.report import _left_line, write_report
from rllib_cohet.campaign.schedule import (
    RECENT,
    STARTUP_S,
    agents_scale,
    expected_seconds,
    format_duration,
    job_seconds,
    parse_duration,
)
from rllib_cohet.campaign.sweep import sweep
from rllib_cohet.campaign.verdicts import adjusted_verdict, verdict
from rllib_cohet.settings import ExperimentError

ROOT = Path(__file__).resolve().parent.parent
NAN = math.nan


def _args(tmp_path: Path, *extra: str):
    """The campaign's options of these flags, with its folders under ``tmp_path``; profile v1
    unless ``extra`` names one (v1's plan is the whole campaign: search and Table 3)."""
    profile = [] if "--profile" in extra else ["--profile", "reference_v1"]
    return parse_args(["--results", str(tmp_path / "res"), "--docs", str(tmp_path / "docs"),
                       "--results-md", str(tmp_path / "results.md"), *profile, *extra])[0]


def _search_row(scenario, variant, mode, beta, seed, agent_return):
    return SearchRecord(scenario, variant, mode, beta, seed, 10, 60000, agent_return,
                        2 * agent_return, -0.1, -0.01, "abc")


def test_plan_the_reference_campaign(tmp_path):
    args = _args(tmp_path)
    jobs = plan(args)
    kinds = [j.kind for j in jobs]
    # per scenario 2 CoHet variants x 5 betas of search (3 percent, 2 plain), 4 variants x 4
    # seeds; Table 3 6 x 2
    assert (kinds.count("search"), kinds.count("table1"), kinds.count("table3")) == (60, 96, 12)
    assert all((ROOT / j.config).is_file() and j.config.startswith("configs/reference/")
               for j in jobs)
    run, first = jobs[0], jobs[16]
    assert [j.key for j in jobs[:5]] == ["flocking_ippo_s0", "flocking_hetgppo_s0",
                                         "flocking_cohet_team_s0", "flocking_cohet_self_s0",
                                         "flocking_ippo_s1"]  # seed by seed, then the search
    assert [(j.key, j.kind, j.betas, j.beta_mode) for j in jobs[16:18]] == [
        ("flocking_cohet_team_percent_5", "search", (5.0,), "percent"),
        ("flocking_cohet_team_percent_20", "search", (20.0,), "percent")]
    assert [j.key for j in jobs[19:21]] == ["flocking_cohet_team_plain_0.1",
                                            "flocking_cohet_team_plain_1"]
    assert (run.iterations, run.seed) == (34, 0)  # 34 x 6000 env steps
    cmd = command(run, args, "new")
    assert cmd[1:6] == ["-m", "rllib_cohet.cli", "train", "-f", str(ROOT / run.config)]
    assert cmd[cmd.index("--stop") + 1] == '{"training_iteration": 34}'
    assert cmd[cmd.index("--num-samples") + 1] == "1"
    for setting in ("config.train_batch_size_per_learner=6000",
                    "runner.num_envs_per_env_runner=30", "runner.seed=0",
                    "checkpoint_config.checkpoint_frequency=5"):
        assert setting in cmd
    assert not any("minibatch" in c or "num_epochs" in c for c in cmd)  # the profile's own
    search = command(first, args, "new")
    assert search[1].endswith("tune_experiments/beta_search.py")
    assert search[search.index("--betas") + 1:search.index("--seeds")] == ["5"]
    assert search[search.index("--seeds") + 1] == "2" and "runner.seed=100" in search
    assert search[-2:] == ["--set", "intrinsic.beta_mode=percent"]
    assert command(run, args, "resume")[-3:] == ["--resume", "--num-cpus", "1"]
    t3 = [j for j in jobs if j.kind == "table3"]
    assert t3[-1].overrides[-1] == "environment.scenario_kwargs.n_agents=16"
    assert t3[-1].key == "navigation_cohet_team_n16_s1"


def test_chosen_beta_is_the_best_mean_and_adds_searched_runs(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--table3-steps", "0",
                 "--search-percent", "20", "--search-plain", "0.1", "0.01")
    rows = [_search_row("sampling", "cohet_team", "percent", 20.0, s, r)
            for s, r in ((100, 1.0), (101, 3.0))]  # mean 2
    rows += [_search_row("sampling", "cohet_team", "plain", 0.1, s, r)
             for s, r in ((100, 2.0), (101, 2.5))]  # mean 2.25: the pick
    rows += [_search_row("sampling", "cohet_team", "plain", 0.01, 100, NAN)]
    rows += [_search_row("sampling", "cohet_self", "percent", 20.0, 100, 9.0)]
    assert chosen_beta(rows, "sampling", "cohet_team") == (0.1, "plain")
    assert chosen_beta(rows, "sampling", "cohet_self") == (20.0, "percent")
    assert chosen_beta(rows, "navigation", "cohet_team") is None
    # the authors' beta comes from the profile's file: reverse transport's is 30, plain (v1:
    # 100, plain)
    assert profile_beta("configs/reference/sampling_team.yaml") == (20.0, "percent")
    assert profile_beta("configs/reference/reverse_transport_self.yaml") == (
        30.0, "plain")
    assert profile_beta("configs/reference/v1/reverse_transport_self.yaml") == (
        100.0, "plain")
    append_records(args.docs / "beta_search.csv", rows[:2])  # percent only: no pick yet
    assert not [j for j in plan(args) if j.beta_source == "searched"]
    append_records(args.docs / "beta_search.csv", rows[2:])
    jobs = plan(args)
    searched = [j for j in jobs if j.beta_source == "searched"]
    # only cohet_team's pick differs from the authors' (20, percent): 4 more seeds
    assert [j.key for j in searched] == [f"sampling_cohet_team_b0.1plain_s{s}" for s in range(4)]
    assert searched[0].overrides[-2:] == ("intrinsic.beta=0.1", "intrinsic.beta_mode=plain")
    # the search jobs (one per beta) with rows are done; cohet_self's plain ones have none,
    # so cohet_self has no pick yet, although its percent 20 has rows
    pending = [j.key for j in jobs if j.key not in done_keys(args)]
    assert [k for k in pending if "_plain_" in k or "_percent_" in k] == [
        "sampling_cohet_self_plain_0.1", "sampling_cohet_self_plain_0.01"]


def test_a_finished_run_gets_a_row_and_is_done_from_the_csv_alone(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--steps", "12000",
                 "--search-steps", "0", "--table3-steps", "0")
    job = next(j for j in plan(args) if j.key == "sampling_cohet_team_s1")
    assert job.iterations == 2 and job.state(args.results) == "new"
    trial = job.storage(args.results) / "exp" / "t0"
    write_trial(trial, "cohet_team", 1, [NAN], ([-0.5], [-0.3]))
    assert "stopped before 2 iterations" in record(job, args, 10.0)
    (job.storage(args.results) / "exp" / "tuner.pkl").write_bytes(b"")
    assert job.state(args.results) == "resume"
    shutil.rmtree(trial)  # ... and after --resume it has finished
    write_trial(trial, "cohet_team", 1, [NAN, 8.0], ([-0.5, -0.2], [-0.3, -0.4]))
    assert record(job, args, 12.5, commit="abc1234") is None
    (row,) = read_records(args.docs / "table1.csv", RunRecord)
    assert (row.key, row.seed, row.iterations, row.env_steps) == (job.key, 1, 2, 12000)
    assert row.commit == "abc1234"  # the code the run started from, not the one at its end
    assert (row.team_return, row.agent_return) == (8.0, 4.0)  # the only finite value
    # raw r_int: agent means -0.4 and -0.3, final = mean of both = -0.35; added = 0.05 x raw
    assert row.r_int_raw == pytest.approx(-0.35)
    assert row.r_int_added == pytest.approx(-0.0175)
    assert (row.beta, row.beta_mode, row.beta_source, row.wall_s) == ("0.05", "plain",
                                                                      "authors", 12.5)
    curve = read_curve(args.docs / "curves" / f"{job.key}.csv")
    assert list(curve["env_steps"]) == [6000, 12000] and math.isnan(curve["team_return"][0])
    assert job.key in done_keys(args)  # no Tune folder needed from here on


def _record_starts(monkeypatch) -> list[str]:
    """Makes every job a no-op subprocess that records nothing; returns the list of the keys
    started, filled as the sweep starts them."""
    started: list[str] = []
    monkeypatch.setattr(sweep_module, "command", lambda job, a, state: started.append(job.key)
                        or [sys.executable, "-c", "pass"])
    monkeypatch.setattr(sweep_module, "record", lambda job, a, wall, commit: None)
    return started


def test_sweep_runs_pending_jobs_and_skips_done_ones(tmp_path, monkeypatch, capsys):
    args = _args(tmp_path, "--scenarios", "sampling", "--variants", "ippo",
                 "hetgppo", "--seeds", "1", "--search-steps", "0", "--table3-steps", "0",
                 "--jobs", "2", "--poll-s", "0.05")
    done = RunRecord("sampling_ippo_s0", "table1", "sampling", "ippo", 2, "", "", "", 0, 34,
                     204000, 1.0, 2.0, NAN, NAN, NAN, 1.0, "abc")
    append_records(args.docs / "table1.csv", [done])
    started = _record_starts(monkeypatch)
    assert sweep(args) == []
    out = capsys.readouterr().out
    assert started == ["sampling_hetgppo_s0"]
    assert "1 of 2 jobs already done" in out and "jobs 2/2 done, ETA 0s" in out
    # a STOP file: the job started goes on, no new one starts; the next sweep removes it
    (args.results / "STOP").write_text("")
    monkeypatch.setattr(sweep_module, "command", lambda job, a, state: started.append(job.key)
                        or (args.results / "STOP").write_text("") or [sys.executable, "-c", "pass"])
    args, started[:] = replace(args, docs=tmp_path / "docs_stop", jobs=1), []
    assert sweep(args) == []
    assert started == ["sampling_ippo_s0"] and (args.results / "STOP").exists()
    assert "STOP exists: no new jobs" in capsys.readouterr().out
    monkeypatch.setattr(sweep_module, "record", lambda job, a, wall, commit: "it broke")
    monkeypatch.setattr(sweep_module, "command",
                        lambda job, a, state: [sys.executable, "-c", "pass"])
    args = replace(args, jobs=2, docs=tmp_path / "other_docs")
    assert sorted(sweep(args)) == ["sampling_hetgppo_s0", "sampling_ippo_s0"]
    assert "sampling_ippo_s0: FAILED (it broke)" in capsys.readouterr().out


def _row(scenario, variant, wall_s, n_agents=4, key="k", table="table1"):
    return RunRecord(key, table, scenario, variant, n_agents, "", "", "", 0, 34, 204000, 1.0,
                     2.0, NAN, NAN, NAN, wall_s, "abc")


def test_time_limit_parses_durations_and_names_a_bad_one(tmp_path):
    assert [parse_duration(t) for t in ("2h40m", "95m", "1.5h", "3600", "90s", "1h0m30s")] == [
        9600, 5700, 5400, 3600, 90, 3630]
    for bad in ("2 hours", "", "0m", "h", "40m2h"):
        with pytest.raises(ValueError, match="2h40m|more than 0"):
            parse_duration(bad)
    assert [format_duration(x) for x in (45, 750, 3900, 34060)] == [
        "45s", "12m30s", "1h05m", "9h27m"]
    assert _args(tmp_path, "--time-limit", "2h40m").time_limit == 9600
    with pytest.raises(SystemExit):
        _args(tmp_path, "--time-limit", "soon")


def test_a_jobs_seconds_come_from_the_latest_rows_of_its_kind(tmp_path):
    """STARTUP_S + iterations x trials x the median seconds per iteration (see
    rllib_cohet.campaign.schedule), numbers by hand; every row has 34 iterations."""
    assert (STARTUP_S, RECENT) == (60.0, 4)
    rows = [_row("reverse_transport", "ippo", 34 * 21, n_agents=8),  # 21 s per iteration
            _row("joint_passage", "hetgppo", 340, n_agents=2),  # 10
            _row("flocking", "hetgppo", 3400),  # 100, 4 agents
            _row("flocking", "hetgppo", 1700),  # 50
            _row("flocking", "cohet_team", 340),  # 10
            _row("navigation", "cohet_team", 680),  # 20
            *(_row("sampling", "ippo", 34 * r) for r in (1000, 1, 2, 3, 4))]

    def seconds(scenario, variant, iterations=34, **kw):
        return expected_seconds(rows, scenario=scenario, variant=variant,
                                iterations=iterations, **kw)

    assert (agents_scale("ippo", 8, 4), agents_scale("hetgppo", 8, 4),
            agents_scale("cohet_self", 2, 4)) == (2.0, 4.0, 0.25)
    assert seconds("flocking", "hetgppo") == 60 + 34 * 75  # its variant's: median(100, 50)
    assert seconds("sampling", "ippo") == 60 + 34 * 2.5  # the latest 4 only: 1, 2, 3, 4
    # no row of its own: its variant in the other scenarios, scaled to its agents (IPPO
    # linearly, the message passers by the square), the latest 4 of them
    assert seconds("flocking", "ippo") == 60 + 34 * 2.5  # sampling's, 4 agents as flocking
    assert seconds("joint_passage", "ippo") == 60 + 34 * 1.25  # sampling's 1-4 x 2 / 4
    # joint passage's 10 x (8 / 2)^2, flocking's 100 and 50 x (8 / 4)^2: median(160, 400, 200)
    assert seconds("reverse_transport", "hetgppo") == 60 + 34 * 200
    # none of its own: the scenario's other message passers come before the variant
    # elsewhere: navigation's CoHet_team (20 s), not HetGPPO's median(40, 100, 50) elsewhere
    assert seconds("navigation", "hetgppo") == 60 + 34 * 20
    assert seconds("flocking", "cohet_self") == 60 + 34 * 50  # median(100, 50, 10)
    # IPPO stands only for itself: not reverse transport's IPPO but CoHet_team elsewhere,
    # flocking's 10 and navigation's 20 x (8 / 4)^2: median(40, 80)
    assert seconds("reverse_transport", "cohet_team") == 60 + 34 * 60
    # nor elsewhere (no CoHet_self row anywhere): the scenario's other variants, as they are
    assert seconds("reverse_transport", "cohet_self") == 60 + 34 * 21
    # a search job: one beta x 2 seeds of 10 iterations, one after another
    assert seconds("flocking", "cohet_team", 10, trials=2) == 60 + 10 * 2 * 10
    # Table 3: no 8-agent row, so the 4-agent rate x (8 / 4)^2; a 4-agent one is as is
    assert seconds("navigation", "cohet_team", n_agents=8) == 60 + 34 * 80
    assert seconds("navigation", "cohet_team", n_agents=4) == 60 + 34 * 20
    # a scenario with no row: the slowest scenario's rate (flocking: median(100, 50, 10))
    assert seconds("simple_spread", "ippo") == 60 + 34 * 50
    assert expected_seconds([], scenario="flocking", variant="ippo", iterations=34) is None


def test_a_resumed_jobs_seconds_leave_out_its_saved_iterations(tmp_path):
    """Checkpoint folder k of a trial holds iteration min((k + 1) x freq, iterations): a
    resume runs only the rest, and the estimate counts only the rest."""
    args = _args(tmp_path, "--scenarios", "flocking", "--table3-steps", "0")
    jobs = {j.key: j for j in plan(args)}
    run, search = jobs["flocking_hetgppo_s0"], jobs["flocking_cohet_team_percent_5"]
    assert (run.iterations, search.iterations, search.trials(2), args.checkpoint_freq) == (
        34, 10, 2, 5)
    rows = [_row("flocking", "hetgppo", 34 * 10)]  # 10 s per iteration
    assert run.iterations_saved(args.results, 5) == 0  # no folder at all
    assert job_seconds(run, args, rows) == 60 + 34 * 10

    def checkpoints(job, trial, *indices):
        for k in indices:
            (job.storage(args.results) / job.key / trial / f"checkpoint_{k:06d}").mkdir(
                parents=True)

    checkpoints(run, "PPO_0", 2, 3)  # num_to_keep removed 0 and 1: the latest is at 20
    (run.storage(args.results) / run.key / "PPO_0" / "checkpoint_tmp").mkdir()  # not Tune's
    assert run.iterations_saved(args.results, 5) == 20
    assert job_seconds(run, args, rows) == 60 + 14 * 10
    checkpoints(run, "PPO_0", 4, 5, 6)  # 6 is the one at the end: 34, not 35
    assert job_seconds(run, args, rows) == 60
    # a search: seed 100's trial finished (10 of 10), seed 101's saved 5 of 10
    checkpoints(search, "PPO_00000_seed=100", 0, 1, 2)
    checkpoints(search, "PPO_00001_seed=101", 0)
    assert search.iterations_saved(args.results, 5) == 15
    assert job_seconds(search, args, rows) == 60 + 5 * 10  # flocking hetgppo's rate


def test_sweep_with_a_time_limit_starts_what_fits_and_stops_at_the_limit(
        tmp_path, monkeypatch, capsys):
    import time

    args = _args(tmp_path, "--scenarios", "sampling", "--variants", "ippo",
                 "hetgppo", "--seeds", "2", "--search-steps", "0", "--table3-steps", "0",
                 "--jobs", "2", "--poll-s", "0.05", "--time-limit", "10m")
    # seed 0 done: ippo at 1000 s per iteration, hetgppo at 1 s
    append_records(args.docs / "table1.csv", [
        _row("sampling", "ippo", 34000, 3, key="sampling_ippo_s0"),
        _row("sampling", "hetgppo", 34, 3, key="sampling_hetgppo_s0")])
    started = _record_starts(monkeypatch)
    assert sweep(args) == []
    out = capsys.readouterr().out
    # ippo s1 (60 + 34 x 1000 s) does not fit in 10 minutes; hetgppo s1 (94 s) after it does
    assert started == ["sampling_hetgppo_s1"]
    assert "sampling_ippo_s1: about 9h27m, 10m00s left: not started" in out
    assert "1 pending job(s), none expected to end within the time limit: ending" in out
    # nothing is known (no rows): jobs start; at the limit the running ones are stopped
    args = replace(args, docs=tmp_path / "empty", jobs=1, time_limit=1.0)
    started[:] = []
    monkeypatch.setattr(sweep_module, "command", lambda job, a, state: started.append(job.key)
                        or [sys.executable, "-c", "import time; time.sleep(120)"])
    recorded = []
    monkeypatch.setattr(sweep_module, "record", lambda job, a, wall, commit: recorded.append(1))
    begin = time.monotonic()
    assert sweep(args) == []
    assert time.monotonic() - begin < 60  # not the 120 s the run would take
    assert started == ["sampling_ippo_s0"] and recorded == []
    assert "time limit reached: stopping 1 run(s)" in capsys.readouterr().out


def test_report_intervals_and_verdicts(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--table3-steps", "0",
                 "--search-steps", "0")

    def row(variant, seed, agent_return, r_int=NAN):
        beta, mode = ("20", "percent") if variant.startswith("cohet") else ("", "")
        return RunRecord(f"sampling_{variant}_s{seed}", "table1", "sampling", variant, 3,
                         beta, mode, "authors" if beta else "", seed, 34, 204000,
                         agent_return, 3 * agent_return, r_int, r_int / 10, NAN, 60.0, "abc")

    # hetgppo 1, 3 (mean 2); cohet_team 10, 11, 12, 11 (far above); cohet_self 1, 3 (equal);
    # ippo 0, 0.5 -> ippo - hetgppo = -1.75, Welch: s^2/n 0.0625 + 1, nu ~ 1.12: contains 0
    rows = [row("hetgppo", s, v) for s, v in enumerate((1.0, 3.0))]
    rows += [row("cohet_team", s, v, -0.2) for s, v in enumerate((10.0, 11.0, 12.0, 11.0))]
    rows += [row("cohet_self", s, v, -0.4) for s, v in enumerate((1.0, 3.0))]
    rows += [row("ippo", s, v) for s, v in enumerate((0.0, 0.5))]
    append_records(args.docs / "table1.csv", rows)
    (args.docs / "curves").mkdir(parents=True)
    for seed in (0, 1):  # learning curves of hetgppo only
        (args.docs / "curves" / f"sampling_hetgppo_s{seed}.csv").write_text(
            "iteration,env_steps,team_return,agent_return,r_int_raw,r_int_added,dynamics_loss\n"
            f"1,6000,,,,,\n2,12000,{3 * seed},{seed},,,\n")
    text = _report_text(args)
    # hetgppo: mean 2, s = 1.414, t_{.975,1} = 12.706 -> 2 +- 12.706 (-10.7, 14.7)
    assert "| sampling | hetgppo |  | v1 | 2 ± 1.4 [-10.7, 14.7] (n=2) | 17.81 |" in text
    # team - hetgppo = 9: s^2/n = (2/3)/4 + 2/2 = 1.1667, se = 1.0801,
    # nu = 1.1667^2 / (0.1667^2 / 3 + 1^2 / 1) = 1.349; t_{.975,1.349} ~ 7.1: 9 +- 7.6
    team = next(line for line in text.splitlines() if "cohet_team - hetgppo" in line)
    # detectable: (t_{.975,1.349} + t_{.8,1.349}) se = (7.060 + 1.199) 1.0801 = 8.92;
    # p = 2 (1 - F_{1.349}(9 / 1.0801)) = 0.0401 (scipy's ttest_ind, equal_var=False, agrees);
    # Holm over the family {team - hetgppo, self - hetgppo} (m = 2): 2 x 0.0401 = 0.080
    assert team == ("| sampling | cohet_team - hetgppo | +17.1 | 9 [1.37, 16.6] | 0.04 | 8.92 | "
                    "reproduced | 0.08 | not decidable at this budget |")
    # paper 34.86 - 17.81 = +17.05; cohet_self's added term is 4x r_ext: not comparable
    self_line = next(line for line in text.splitlines() if "cohet_self - hetgppo" in line)
    assert "| 0 [" in self_line and self_line.endswith(
        "| not comparable (added term 4x r_ext) | 1 | not comparable |")
    assert "1/294 of the paper's 6e7" in text and "16 of 132" not in text
    # 6 runs left (ippo, hetgppo, cohet_self: seeds 2, 3), each 60 s to start + 34 x 60 / 34;
    # all as long: the longest is the first in the plan's order
    assert ("- Left: 6 jobs, about 12m00s of runs one after another, 6m00s two at a time "
            in text and "the longest: sampling_ippo_s2, about 2m00s." in text)
    assert "| sampling | -0.02 ± 0 [-0.02, -0.02] (n=4) |" in text  # Table 2, team added
    # r_ext: hetgppo's mean agent return 2 over 6000 / 30 = 200 steps = 0.01 per agent-step;
    # |added| team 0.02 and self 0.04 are 2x and 4x of it
    table2 = next(line for line in text.splitlines() if line.startswith("| sampling | -0.02"))
    assert table2.endswith("| 0.01 |")
    assert ("(|added| / |r_ext|): sampling cohet_team (2x), sampling cohet_self (4x, not "
            "comparable). Above 3x" in text)
    assert (args.docs / "figure3_sampling.png").is_file()


def test_report_left_line_with_nothing_left_or_nothing_to_estimate_from():
    from types import SimpleNamespace

    jobs = [SimpleNamespace(key="a"), SimpleNamespace(key="b")]
    assert _left_line([], []) == []
    assert _left_line(jobs, [None, None]) == [
        "- Left: 2 jobs, not estimated yet (no run has finished)."]
    assert "3h00m of runs one after another, 1h30m two at a time" in _left_line(
        jobs, [3600.0, 7200.0])[0]
    assert _left_line(jobs, [3600.0, 7200.0])[0].endswith("the longest: b, about 2h00m.")


def test_report_of_a_sweep_over_some_scenarios_keeps_the_others_rows(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--table3-steps", "0",
                 "--search-steps", "0")
    append_records(args.docs / "table1.csv", [
        RunRecord(f"{scenario}_hetgppo_s{seed}", "table1", scenario, "hetgppo", 3, "", "", "",
                  seed, 34, 204000, v, 3 * v, NAN, NAN, NAN, 60.0, "abc")
        for scenario in ("sampling", "flocking") for seed, v in enumerate((1.0, 3.0))])
    text = _report_text(args)
    # flocking's rows are reported although this sweep ran sampling only, in the default
    # order (flocking before sampling); navigation has no rows and is not reported
    assert "| flocking | hetgppo |  | v1 | 2 ± 1.4 [-10.7, 14.7] (n=2) |" in text
    assert text.index("| flocking | hetgppo |") < text.index("| sampling | hetgppo |")
    assert "| navigation |" not in text
    assert args.scenarios == ("sampling",)  # the caller's options are left as they were


def _report_text(args) -> str:
    return write_report(args).read_text()


def test_verdict_reads_the_interval_against_the_papers_sign():
    above, below = [10.0, 11.0, 12.0, 11.0], [1.0, 2.0, 1.5, 1.0]
    assert verdict(above, below, +1.0)[1] == "reproduced"
    assert verdict(above, below, -1.0)[1] == "contradicted"
    assert verdict([1.0, 3.0], [1.0, 3.0], +1.0)[1] == "not decidable at this budget"
    assert verdict([1.0], [2.0, 3.0], +1.0) == ("n/a", "too few seeds")
    # an added term above 3x r_ext: not comparable, whatever the interval says
    assert verdict(above, below, -1.0, ratio=84.7)[1] == "not comparable (added term 84.7x r_ext)"
    assert verdict(above, below, -1.0, ratio=3.0)[1] == "contradicted"  # 3x itself: comparable
    assert verdict(above, below, -1.0, ratio=NAN)[1] == "contradicted"
    # the Holm column reads the adjusted p at 0.05
    assert adjusted_verdict(2.0, 0.049, +1.0) == "reproduced"
    assert adjusted_verdict(2.0, 0.049, -1.0) == "contradicted"
    assert adjusted_verdict(2.0, 0.05, +1.0) == "not decidable at this budget"
    assert adjusted_verdict(2.0, 0.001, +1.0, ratio=5.0) == "not comparable"
    assert adjusted_verdict(2.0, NAN, +1.0) == "too few seeds"


def test_report_not_comparable_holm_and_the_budget_readings(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--table3-steps", "0",
                 "--search-steps", "0")

    def row(variant, seed, agent_return, added=NAN, commit="abc"):
        beta, mode = ("20", "percent") if variant.startswith("cohet") else ("", "")
        return RunRecord(f"sampling_{variant}_s{seed}", "table1", "sampling", variant, 3,
                         beta, mode, "authors" if beta else "", seed, 34, 204000,
                         agent_return, 3 * agent_return, 10 * added, added, NAN, 60.0, commit)

    # Two seeds a side, s^2 = 2 on every side: se = sqrt(2/2 + 2/2) = sqrt(2), nu = 2, where
    # Student's t has F(t) = 1/2 + t / (2 sqrt(2 + t^2)), so p = 1 - t / sqrt(2 + t^2).
    # hetgppo 1, 3 (mean 2: r_ext = 2 / 200 = 0.01 per agent-step);
    # cohet_team 4, 6, added -0.05 = 5x r_ext: d = 3, t = 2.121320, p = 0.167950;
    # cohet_self 8, 10, added -0.02 = 2x r_ext: d = 7, t = 4.949747, p = 1 - 4.949747 /
    # 5.147815 = 0.038476. Holm, m = 2: self 2 x 0.038476 = 0.076952, team max(0.0770, 0.1680)
    rows = [row("hetgppo", 0, 1.0, commit="abc-dirty"), row("hetgppo", 1, 3.0)]
    rows += [row("cohet_team", s, v, -0.05) for s, v in enumerate((4.0, 6.0))]
    rows += [row("cohet_self", s, v, -0.02, commit="def") for s, v in enumerate((8.0, 10.0))]
    append_records(args.docs / "table1.csv", rows)
    lines = _report_text(args).splitlines()
    text = "\n".join(lines)

    def line(what):
        return next(x for x in lines if f"| {what} |" in x)

    # interval: d +- t_{.975,2} sqrt(2) = d +- 6.084870; detectable (4.302653 + 1.060660)
    # sqrt(2) = 7.584870
    assert line("cohet_team - hetgppo") == (
        "| sampling | cohet_team - hetgppo | +17.1 | 3 [-3.08, 9.08] | 0.17 | 7.58 | "
        "not comparable (added term 5x r_ext) | 0.17 | not comparable |")
    assert line("cohet_self - hetgppo") == (
        "| sampling | cohet_self - hetgppo | +13.9 | 7 [0.915, 13.1] | 0.038 | 7.58 | "
        "reproduced | 0.077 | not decidable at this budget |")
    # team - self (d = -4, t = 2.828427, p = 1 - 2.828427 / sqrt(10) = 0.105573) is outside
    # the Holm family, and not comparable through cohet_team
    assert line("cohet_team - cohet_self").endswith(
        "| -4 [-10.1, 2.08] | 0.11 | 7.58 | not comparable (added term 5x r_ext) | | "
        "not comparable |")
    assert "family of the 2 CoHet - HetGPPO comparisons" in text
    assert "sampling cohet_team (5x, not comparable), sampling cohet_self (2x)." in text
    # both budget readings: 204,000 = 6e7 / 294 = 1.02 x 2e5
    assert "(1/294 of the paper's 6e7 under reading A, 1.02x its 2e5 under reading B)" in text
    assert "**Reading B** (the caption, literally): **2e5 env steps per run**" in text
    # final: the last 3 of 34 iterations, 30 sub-envs of 200-step episodes
    assert ("iterations 32-34 of 34, the episodes that ended in env steps 186,000-204,000"
            in text and "that is 30 episodes per iteration and 90 per seed" in text)
    # provenance: 6 rows from 3 commits, one of them -dirty
    assert ("Table 1: 6 rows from 3 commits, 1 of them `-dirty`: sampling_hetgppo_s0 "
            "(abc-dirty)." in text)
    # the metric note, and sampling's scale row (HetGPPO's mean 2 beside the paper's 17.81)
    assert "`episode_reward_mean`" in text and "| sampling | 17.81 | 2 |  | none known" in text
    assert "never reached" not in text and "never tested" not in text


def test_final_values_average_only_the_episodes_of_their_iterations():
    """What the report says *final* averages: RLlib's default smoothing window, and an
    iteration's episode-return mean that holds that iteration's episodes only."""
    from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
    from ray.rllib.utils.metrics.metrics_logger import MetricsLogger

    from rllib_cohet.campaign.constants import SMOOTHING_EPISODES
    from rllib_cohet.runs import FINAL_ITERATIONS

    assert AlgorithmConfig().metrics_num_episodes_for_smoothing == SMOOTHING_EPISODES == 100
    assert FINAL_ITERATIONS == 3
    runner, algo = MetricsLogger(root=False), MetricsLogger(root=True)  # as RLlib builds them
    means = []
    for it in range(4):  # 30 episodes an iteration, returns it*100 + 0..29 (mean it*100 + 14.5)
        for e in range(30):
            runner.log_value("ret", float(100 * it + e), window=SMOOTHING_EPISODES)
        algo.aggregate([runner.reduce()], key="env_runners")
        means.append(float(algo.reduce()["env_runners"]["ret"]))
    # a 100-episode window across iterations would give (0..29, 100..129, 200..229, 300..309)
    assert means == pytest.approx([14.5, 114.5, 214.5, 314.5])


def test_training_seconds_come_from_tune_over_resumes():
    from rllib_cohet.runs import Run

    run = Run(Path("t"), "e", "sampling", "ippo", 0, 2,
              {"time_total_s": np.array([10.0, 21.5, NAN])})
    assert training_seconds(run, 3.0) == 21.5  # the last iteration that has one
    assert training_seconds(Run(Path("t"), "e", "s", "ippo", 0, 2, {}), 3.0) == 3.0


def test_report_keeps_the_beta_search_in_one_table_and_the_plots_after_it(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "joint_passage",
                 "--table3-steps", "0", "--search-percent", "5", "20", "--search-plain")
    rows = [_search_row(s, "cohet_team", "percent", beta, seed, ret)
            for s in ("sampling", "joint_passage") for beta, ret in ((5.0, 1.0), (20.0, 2.0))
            for seed in (100, 101) if (s, beta) != ("joint_passage", 20.0)]
    append_records(args.docs / "beta_search.csv", rows)
    lines = _report_text(args).splitlines()
    start = lines.index("| scenario | variant | mode | beta: mean agent return (trials) | pick |")
    end = lines.index("", start)  # a Markdown table ends at its first non-row line
    table = lines[start:end]
    assert [line.split(" | ")[0] for line in table[2:]] == ["| sampling", "| joint_passage"]
    assert table[2] == "| sampling | cohet_team | percent | 5: 1 (2); 20: 2 (2) | beta 20 percent |"
    # a search with a beta still to run has no pick yet
    assert table[3] == ("| joint_passage | cohet_team | percent | 5: 1 (2) "
                        "| waits for 1 of 2 betas |")
    plots = [line for line in lines[end:] if line.startswith("![beta search")]
    assert [p.split("(")[0] for p in plots] == ["![beta search sampling]",
                                                 "![beta search joint_passage]"]
    assert plots[1].endswith("/beta_search_joint_passage.png)")


def test_forget_makes_done_jobs_pending_again_and_the_report_says_why(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--table3-steps", "0")
    runs = [RunRecord(f"sampling_{v}_s0", "table1", "sampling", v, 3, "", "", "", 0, 34,
                      204000, r, 3 * r, NAN, NAN, NAN, 60.0, "abc")
            for v, r in (("ippo", 1.0 / 3), ("hetgppo", 2.0))]
    append_records(args.docs / "table1.csv", runs)
    append_records(args.docs / "beta_search.csv", [
        _search_row("sampling", v, "percent", 20.0, 100, 1.0)
        for v in ("cohet_team", "cohet_self", "cohet_team")])
    (args.docs / "curves").mkdir()
    for v in ("ippo", "hetgppo"):
        (args.docs / "curves" / f"sampling_{v}_s0.csv").write_text(
            "iteration,env_steps,team_return,agent_return,r_int_raw,r_int_added,dynamics_loss\n"
            "1,6000,1,1,,,\n")
        (args.results / "table1" / f"sampling_{v}_s0" / "exp").mkdir(parents=True)
    (args.results / "search" / "sampling_cohet_team_percent_20").mkdir(parents=True)
    kept_line = (args.docs / "table1.csv").read_text().splitlines()[2]
    before = {p: p.read_bytes() for p in args.docs.rglob("*.csv")}
    for keys, message in ((["sampling_ippo_s0", "navigation_ippo_s0"],
                           "navigation_ippo_s0: not a job of this plan"),
                          (["sampling_ippo_s0", "sampling_ippo_s1"],
                           "sampling_ippo_s1: no row yet")):
        with pytest.raises(ExperimentError, match=message):
            forget(args, keys, "test")
        assert {p: p.read_bytes() for p in args.docs.rglob("*.csv")} == before  # unchanged
    with pytest.raises(SystemExit):  # --forget needs a reason
        parse_args(["--forget", "sampling_ippo_s0"])

    forget(args, ["sampling_ippo_s0", "sampling_cohet_team_percent_20"],
                     "resumed before the fix")
    assert [r.key for r in read_records(args.docs / "table1.csv", RunRecord)] == [
        "sampling_hetgppo_s0"]
    assert (args.docs / "table1.csv").read_text().splitlines()[1] == kept_line  # as written
    search = (args.docs / "beta_search.csv").read_text().splitlines()
    assert len(search) == 2 and ",cohet_self," in search[1]  # both cohet_team trials went
    assert not (args.docs / "curves" / "sampling_ippo_s0.csv").exists()
    assert (args.docs / "curves" / "sampling_hetgppo_s0.csv").exists()
    assert not (args.results / "table1" / "sampling_ippo_s0").exists()
    assert not (args.results / "search" / "sampling_cohet_team_percent_20").exists()
    assert (args.results / "table1" / "sampling_hetgppo_s0").exists()
    done = done_keys(args)
    assert "sampling_hetgppo_s0" in done and "sampling_cohet_self_percent_20" in done
    assert not {"sampling_ippo_s0", "sampling_cohet_team_percent_20"} & done
    text = _report_text(args)
    assert ("): sampling_ippo_s0, sampling_cohet_team_percent_20. Why: resumed before the fix"
            in text)
    assert "- Sweeps: none logged." in text  # a --forget is not a sweep


def test_report_table3_lists_every_agent_count_with_the_papers_number(tmp_path):
    args = _args(tmp_path, "--scenarios", "navigation", "--search-steps", "0",
                 "--table3-agents", "2", "16")
    append_records(args.docs / "table3.csv", [
        RunRecord(f"navigation_cohet_team_n2_s{s}", "table3", "navigation", "cohet_team", 2,
                  "20", "percent", "authors", s, 34, 204000, r, 2 * r, -0.01, -0.001, NAN,
                  60.0, "abc") for s, r in ((0, 1.0), (1, 2.0))])
    lines = _report_text(args).splitlines()
    # n=2: mean 1.5, s 0.7071, t_{.975,1} 12.706 -> 1.5 +- 6.35
    assert ("| 2 | 1.5 ± 0.71 [-4.85, 7.85] (n=2) | -0.01 ± 0 [-0.01, -0.01] (n=2) | 1.6803 |"
            in lines)
    assert "| 16 | not run yet |  | 2.967 |" in lines


def test_the_commit_is_dirty_only_when_what_a_run_executes_changed(tmp_path):
    def git(*a):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *a], cwd=tmp_path,
                       check=True, capture_output=True)

    for name in ("rllib_cohet/x.py", "configs/a.yaml", "README.md", "docs/reproduce/t.csv"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("1\n")
    git("init", "-q")
    git("add", "-A")
    git("commit", "-q", "-m", "c")
    clean = git_commit(tmp_path)
    assert len(clean) >= 7 and not clean.endswith("-dirty")
    (tmp_path / "README.md").write_text("2\n")
    (tmp_path / "docs/reproduce/t.csv").write_text("2\n")
    (tmp_path / "rllib_cohet/new.py").write_text("untracked\n")
    assert git_commit(tmp_path) == clean  # docs, README, untracked files
    git("commit", "-q", "-am", "records and README")  # a records commit moves HEAD, not the code
    assert git_commit(tmp_path) == clean
    for name in ("configs/a.yaml", "rllib_cohet/x.py"):
        (tmp_path / name).write_text("2\n")
        assert git_commit(tmp_path) == clean + "-dirty"
        git("checkout", "--", name)
    # the report's own code is not what a run executes: neither dirty nor a new commit
    (tmp_path / "rllib_cohet/campaign").mkdir()
    (tmp_path / "rllib_cohet/campaign/report.py").write_text("1\n")
    (tmp_path / "rllib_cohet/campaign/job.py").write_text("1\n")
    git("add", "rllib_cohet/campaign/report.py")
    git("commit", "-q", "-m", "the report's code")
    assert git_commit(tmp_path) == clean
    (tmp_path / "rllib_cohet/campaign/report.py").write_text("2\n")
    assert git_commit(tmp_path) == clean
    git("add", "rllib_cohet/campaign/job.py")
    git("commit", "-q", "-m", "a job's code")
    assert git_commit(tmp_path) != clean and not git_commit(tmp_path).endswith("-dirty")


def _git(repo: Path, *a: str) -> str:
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *a], cwd=repo,
                          check=True, capture_output=True, text=True).stdout


def test_commit_records_commits_the_records_when_a_job_ends_and_when_the_sweep_stops(
        tmp_path, monkeypatch, capsys):
    repo = tmp_path / "repo"
    (repo / "docs").mkdir(parents=True)
    (repo / "README.md").write_text("1\n")
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-q", "-m", "start")
    (repo / "other.txt").write_text("staged, not the campaign's\n")
    _git(repo, "add", "other.txt")
    flags = ["--results", str(tmp_path / "res"), "--docs", str(repo / "docs" / "reproduce"),
             "--results-md", str(repo / "docs" / "results.md"), "--commit-records",
             "--scenarios", "sampling", "--variants", "ippo", "--seeds", "1",
             "--search-steps", "0", "--table3-steps", "0", "--poll-s", "0.05",
             "--profile", "reference_v1"]
    options = parse_args(flags)[0]
    assert commit_records([options.docs], "nothing yet") is None  # no records: no commit

    def finish(job, a, wall, commit):  # the run's row, as record() writes it
        append_records(a.docs / "table1.csv", [RunRecord(
            job.key, "table1", "sampling", "ippo", 3, "", "", "", 0, 34, 204000, 1.0, 3.0,
            NAN, NAN, NAN, wall, "abc")])

    monkeypatch.setattr(sweep_module, "command", lambda job, a, state: [sys.executable, "-c",
                                                                        "pass"])
    monkeypatch.setattr(sweep_module, "record", finish)
    assert sweep(options) == []
    assert _git(repo, "log", "-1", "--format=%s") == "campaign: sampling_ippo_s0 done (1 of 1 " \
                                                    "jobs)\n"
    assert _git(repo, "show", "--name-only", "--format=", "HEAD").split() == [
        "docs/reproduce/table1.csv"]
    assert _git(repo, "status", "--porcelain").splitlines() == ["A  other.txt"]  # left staged
    # a sweep with nothing left stops at once: the report and the sweep log are committed
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(repo)
        from rllib_cohet.cli import main

        assert main(["reproduce", *flags]) == 0
    assert _git(repo, "log", "-1", "--format=%s") == (
        "campaign: sweep stopped, 1 of 1 jobs done; results.md regenerated\n")
    assert sorted(_git(repo, "show", "--name-only", "--format=", "HEAD").split()) == [
        "docs/reproduce/sweep_log.jsonl", "docs/results.md"]
    assert "- Campaign: 1 of 1 jobs done." in (repo / "docs" / "results.md").read_text()
    assert "committed " in capsys.readouterr().out


def test_rllib_reproduce_report_only_and_its_user_errors(tmp_path, capsys):
    from rllib_cohet.cli import main

    flags = ["--results", str(tmp_path / "res"), "--docs", str(tmp_path / "docs"),
             "--results-md", str(tmp_path / "results.md"), "--scenarios", "sampling",
             "--profile", "reference_v1"]
    assert main(["reproduce", "--report-only", *flags]) == 0
    text = (tmp_path / "results.md").read_text()
    assert text.startswith("# Reproducing the paper")
    assert "- Campaign: 0 of 38 jobs done" in text  # 16 runs, 10 searches, 12 Table 3
    assert "Written by `rllib reproduce --report-only`" in text
    assert not (tmp_path / "res").exists()  # a report runs nothing
    capsys.readouterr()
    assert main(["reproduce", "--forget", "sampling_ippo_s0", "--why", "x", *flags]) == 2
    assert capsys.readouterr().err.startswith(
        "rllib reproduce: error: --forget: sampling_ippo_s0: no row yet")
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--batch", "100", "--envs", "30"])
    assert e.value.code == 2


# -- profile versions (issue 40: the v2 re-run) ----------------------------------------------

REAL_DOCS = ROOT / "docs" / "reproduce"
CARRIED = {(s, v) for s in ("navigation", "flocking", "sampling") for v in ("ippo", "hetgppo")}


def _real_campaign(tmp_path: Path, *extra: str, v1_only: bool = False):
    """Options over a copy of the committed CSVs (the first campaign's 268 rows, all v1, and
    the v2 re-run's rows so far; ``v1_only``: without those, as before the re-run)."""
    docs = tmp_path / "docs"
    docs.mkdir()
    for name in ("table1.csv", "table3.csv", "beta_search.csv"):
        shutil.copy(REAL_DOCS / name, docs / name)
    if v1_only:
        with open(docs / "table1.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        with open(docs / "table1.csv", "w", newline="") as f:
            out = csv.DictWriter(f, fieldnames=list(rows[0]))
            out.writeheader()
            out.writerows(r for r in rows if r["profile"] == "reference-v1")
    return _args(tmp_path, *extra)


def test_the_committed_v1_rows_are_v1s_whole_campaign(tmp_path):
    # the v2 re-run appends its own rows (profile reference-v2) to table1.csv only
    t1_all = read_records(REAL_DOCS / "table1.csv", RunRecord)
    t1 = [r for r in t1_all if r.profile == "reference-v1"]
    t3 = read_records(REAL_DOCS / "table3.csv", RunRecord)
    searched = read_records(REAL_DOCS / "beta_search.csv", SearchRecord)
    assert (len(t1), len(t3), len(searched)) == (136, 12, 120)
    assert {r.profile for r in t1_all} <= {"reference-v1", "reference-v2"}
    assert {r.profile for r in [*t3, *searched]} == {"reference-v1"}
    dirty = sorted(r.key for r in [*t1, *t3] if r.commit.endswith("-dirty"))
    assert dirty == ["joint_passage_ippo_s1", "sampling_cohet_self_s1", "sampling_cohet_self_s2",
                     "sampling_cohet_self_s3", "sampling_hetgppo_s0", "sampling_hetgppo_s2",
                     "sampling_ippo_s0"]
    v1 = _real_campaign(tmp_path, "--profile", "reference_v1")
    # the first campaign's Tune folders; v2's go elsewhere
    assert parse_args(["--profile", "reference_v1"])[0].results.name == "reproduce_reference"
    assert parse_args([])[0].results.name == "reproduce_reference_v2"
    assert len(plan(v1)) == 208 and {j.key for j in plan(v1)} == done_keys(v1)


def test_plan_of_profile_v2_is_what_v2_changes(tmp_path):
    """Issue 40 item 4: reverse transport, then joint passage and simple spread (all 4
    variants), then CoHet of navigation, flocking, sampling; their HetGPPO and IPPO carry
    over from v1, but for the -dirty rows; no beta search, no Table 3; seeds 0-3, 34 x 6000."""
    args = _real_campaign(tmp_path, "--profile", "reference", v1_only=True)
    assert (args.search_steps, args.table3_steps, args.seeds) == (0, 0, 4)
    jobs, done = plan(args), done_keys(args)
    assert len(jobs) == 96 and all(j.kind == "table1" and j.iterations == 34 for j in jobs)
    assert all(j.key.endswith("_v2") and "/" not in j.key for j in jobs)
    assert all(j.config.startswith("configs/reference/") and "/v1/" not in j.config
               for j in jobs)
    left = [j for j in jobs if j.key not in done]
    cells: dict[tuple[str, str], list[int]] = {}
    for j in left:
        cells.setdefault((j.scenario, j.variant), []).append(j.seed)
    assert list(dict.fromkeys(s for s, _ in cells)) == [
        "reverse_transport", "joint_passage", "simple_spread", "navigation", "flocking",
        "sampling"]  # the order they run in
    for s in ("reverse_transport", "joint_passage", "simple_spread"):
        for v in ("ippo", "hetgppo", "cohet_team", "cohet_self"):
            assert cells.pop((s, v)) == [0, 1, 2, 3]
    for s in ("navigation", "flocking", "sampling"):
        for v in ("cohet_team", "cohet_self"):
            assert cells.pop((s, v)) == [0, 1, 2, 3]
    # what is left of the carried cells: the -dirty rows, run again under v2
    assert cells == {("sampling", "ippo"): [0], ("sampling", "hetgppo"): [0, 2]}
    assert len(left) == 75 and len(done) == 21
    rt = next(j for j in left if j.scenario == "reverse_transport")
    assert (rt.key, rt.n_agents) == ("reverse_transport_ippo_s0_v2", 3)  # v1: 8 agents
    # a carried job is done by its v1 row: forgetting it is done under v1, not here
    with pytest.raises(ExperimentError, match="sampling_ippo_s1_v2: done by a clean "
                                              "reference-v1 row"):
        forget(args, ["sampling_ippo_s1_v2"], "test")
    # the v1 row carries over only at its budget
    assert not {j.key for j in plan(replace(args, steps=12000))} & done_keys(
        replace(args, steps=12000))
    # the report's Left line: the 75 v2 jobs, estimated from the v1 rows
    text = _report_text(args)
    assert "- Campaign: 21 of 96 jobs done; missing: reverse_transport_ippo_s0_v2," in text
    assert "- Left: 75 jobs, about " in text


def test_rows_without_the_profile_column_read_as_v1_and_are_rewritten_with_it(tmp_path):
    path = tmp_path / "table1.csv"
    header = ("key,table,scenario,variant,n_agents,beta,beta_mode,beta_source,seed,iterations,"
              "env_steps,agent_return,team_return,r_int_raw,r_int_added,dynamics_loss,wall_s,"
              "commit")
    old = "sampling_ippo_s0,table1,sampling,ippo,3,,,,0,34,204000,69.47714614835783,nan,nan," \
          "nan,nan,872.1,b562337-dirty"
    path.write_text(f"{header}\n{old}\n")
    (row,) = read_records(path, RunRecord)
    assert (row.profile, row.agent_return, row.commit) == ("reference-v1", 69.47714614835783,
                                                           "b562337-dirty")
    new = replace(row, key="sampling_ippo_s0_v2", commit="abc1234", profile="reference-v2")
    append_records(path, [new])
    assert path.read_text().splitlines() == [f"{header},profile", f"{old},reference-v1",
                                             new.key + old[len(row.key):].replace(
                                                 "b562337-dirty", "abc1234") + ",reference-v2"]
    (tmp_path / "bad.csv").write_text("key,table\nk,table1\n")
    with pytest.raises(ValueError, match="no column scenario, variant"):
        read_records(tmp_path / "bad.csv", RunRecord)


def test_a_v2_run_writes_a_v2_row_that_only_v2_counts_done(tmp_path):
    v2 = _args(tmp_path, "--profile", "reference", "--scenarios", "sampling",
               "--steps", "12000")
    v1 = replace(v2, profile="reference_v1")
    job = next(j for j in plan(v2) if j.key == "sampling_cohet_team_s1_v2")
    write_trial(job.storage(v2.results) / "exp" / "t0", "cohet_team", 1, [NAN, 8.0],
                ([-0.5, -0.2], [-0.3, -0.4]))
    assert record(job, v2, 12.5, commit="abc1234") is None
    (row,) = read_records(v2.docs / "table1.csv", RunRecord)
    assert (row.key, row.profile) == ("sampling_cohet_team_s1_v2", "reference-v2")
    assert (v2.docs / "curves" / "sampling_cohet_team_s1_v2.csv").is_file()
    assert job.key in done_keys(v2)
    assert not done_keys(v1)  # v1's sampling_cohet_team_s1 is still to run
    forget(v2, [job.key], "test")
    assert not read_records(v2.docs / "table1.csv", RunRecord)


def test_report_tags_each_cell_with_the_versions_it_reads(tmp_path):
    args = _args(tmp_path, "--profile", "reference", "--scenarios", "sampling")

    def row(variant, seed, ret, profile="reference-v1", commit="abc"):
        cohet = variant.startswith("cohet")
        return RunRecord(f"sampling_{variant}_s{seed}" + ("_v2" if profile.endswith("2")
                                                          else ""),
                         "table1", "sampling", variant, 3, "20" if cohet else "",
                         "percent" if cohet else "", "authors" if cohet else "", seed, 34,
                         204000, ret, 3 * ret, NAN, NAN, NAN, 60.0, commit, profile)

    rows = [row("hetgppo", 0, 100.0, commit="abc-dirty"), row("hetgppo", 1, 1.0),
            row("hetgppo", 0, 2.0, "reference-v2"),  # replaces the dirty seed 0
            row("ippo", 0, 1.0), row("ippo", 1, 3.0),  # carried, not re-run: v1
            row("cohet_team", 0, 9.0), row("cohet_team", 1, 9.0),  # replaced as a whole
            row("cohet_team", 0, 4.0, "reference-v2"),
            row("cohet_self", 0, 5.0), row("cohet_self", 1, 7.0),  # not re-run yet: v1
            row("cohet_team", 0, 1.0, "project")]  # another profile's: not read
    append_records(args.docs / "table1.csv", rows)
    lines = _report_text(args).splitlines()
    table = {line.split(" | ")[1]: line for line in lines if line.startswith("| sampling | ")
             and "(n=" in line and " - " not in line.split(" | ")[1]}
    assert table["hetgppo"].startswith("| sampling | hetgppo |  | v1+v2 | 1.5 ± 0.71 ")
    assert table["ippo"].startswith("| sampling | ippo |  | v1 | 2 ± 1.4 ")
    assert table["cohet_team"].startswith("| sampling | cohet_team | 20 percent | v2 | 4 ± 0 ")
    assert table["cohet_self"].startswith("| sampling | cohet_self | 20 percent | v1 | 6 ± 1.4")
    assert any(line.startswith("- Profile versions: each Table 1 row says which version")
               for line in lines)
    # differences only between cells that ran one version's settings: cohet_team was re-run
    # (v2), cohet_self not yet (v1); hetgppo and ippo are carried cells (the same settings in
    # both versions), comparable with either
    diffs = {line.split(" | ")[1]: line for line in lines
             if line.startswith("| sampling | ") and " - " in line.split(" | ")[1]}
    assert diffs["cohet_team - cohet_self"] == (
        "| sampling | cohet_team - cohet_self | | not compared (v2 vs v1) | | | not compared "
        "| | |")
    assert "not compared" not in diffs["cohet_self - hetgppo"]
    assert "not compared" not in diffs["cohet_team - hetgppo"]  # both v2 (n/a: one seed)
    assert "not compared" not in diffs["ippo - hetgppo"]  # both carried cells
    # profile v1's report reads v1 rows only
    v1_lines = _report_text(replace(args, profile="reference_v1")).splitlines()
    assert any(line.startswith("| sampling | hetgppo |  | v1 | 50.5 ± 70 ") for line in v1_lines)
    assert not any(line.startswith("- Profile versions") for line in v1_lines)


def test_the_rerun_section_gives_each_claim_under_v1_beside_v2(tmp_path):
    args = _args(tmp_path, "--profile", "reference", "--scenarios", "sampling")

    def row(variant, seed, ret, profile="reference-v1"):
        cohet = variant.startswith("cohet")
        return RunRecord(f"sampling_{variant}_s{seed}" + ("_v2" if profile.endswith("2")
                                                          else ""),
                         "table1", "sampling", variant, 3, "20" if cohet else "",
                         "percent" if cohet else "", "authors" if cohet else "", seed, 34,
                         204000, ret, 3 * ret, NAN, NAN, NAN, 60.0, "abc", profile)

    append_records(args.docs / "table1.csv", [
        row("hetgppo", 0, 1.0), row("hetgppo", 1, 3.0),  # carried: both versions read it
        row("cohet_team", 0, 10.0), row("cohet_team", 1, 12.0),  # v1, replaced by v2 below
        row("cohet_team", 0, 0.0, "reference-v2"), row("cohet_team", 1, 2.0, "reference-v2"),
        row("cohet_self", 0, 5.0), row("cohet_self", 1, 7.0)])  # not re-run: v1 on both sides
    lines = _report_text(args).splitlines()
    start = lines.index("## The re-run: CoHet - HetGPPO under v1 and under v2")
    table = {line.split(" | ")[1]: line.split(" | ") for line in lines[start:]
             if line.startswith("| sampling | ")}
    # by hand: Welch se = sqrt(2/2 + 2/2) = 1.4142, 2 df, t_0.975 = 4.3027: +-6.0849
    team = table["cohet_team - hetgppo (+17.1)"]
    assert team[2:4] == ["9 [2.92, 15.1]", "reproduced"]  # v1: 11 - 2
    assert team[5] == "v2 vs v1"
    assert team[6:8] == ["-1 [-7.08, 5.08]", "not decidable at this budget"]  # v2: 1 - 2
    self_ = table["cohet_self - hetgppo (+13.9)"]
    assert self_[2] == self_[6] == "4 [-2.08, 10.1]" and self_[5] == "v1 vs v1"
    # a profile without an older version has no such section
    assert not any(line.startswith("## The re-run") for line in
                   _report_text(replace(args, profile="reference_v1")).splitlines())


def test_the_carried_cells_are_those_whose_v1_and_v2_files_are_the_same_settings():
    from rllib_cohet.campaign.constants import SCENARIOS, VARIANTS
    from rllib_cohet.campaign.profiles import PROFILES
    from rllib_cohet.experiment import load_experiment

    v2 = PROFILES["reference"]
    assert v2.carried == CARRIED and v2.carried_from == PROFILES["reference_v1"].version
    same = {(s, v) for s in SCENARIOS for v in VARIANTS
            if load_experiment(ROOT / PROFILES["reference_v1"].config(s, v)).settings
            == load_experiment(ROOT / v2.config(s, v)).settings}
    assert same == CARRIED


@pytest.mark.parametrize(("scenario", "variant"), sorted(CARRIED))
def test_a_carried_cells_v1_and_v2_files_build_the_same_ppo_config(scenario, variant):
    from golden.record import SKIPPED, normalise

    from rllib_cohet.campaign.profiles import PROFILES
    from rllib_cohet.experiment import build_config, load_experiment

    built = [normalise({k: x for k, x in build_config(load_experiment(
        ROOT / PROFILES[p].config(scenario, variant))).to_dict().items() if k not in SKIPPED})
        for p in ("reference_v1", "reference")]
    assert built[0] == built[1]


def test_a_carried_cell_trains_the_same_first_iteration_in_v1_and_v2(ray_session):
    """sampling HetGPPO (two of its v1 rows are -dirty and run again under v2), one tiny
    iteration on seed 0: the same returns and losses to the bit; seed 1 differs."""
    from rllib_cohet.campaign.profiles import PROFILES
    from rllib_cohet.experiment import build_config, load_experiment

    tiny = ["config.train_batch_size_per_learner=120", "runner.num_envs_per_env_runner=2",
            "config.minibatch_size=60", "config.num_epochs=1", "environment.max_steps=60"]

    def first_iteration(profile: str, seed: int) -> list[float]:
        exp = load_experiment(ROOT / PROFILES[profile].config("sampling", "hetgppo"),
                              [*tiny, f"runner.seed={seed}"])
        algo = build_config(exp).build_algo()
        try:
            result = algo.train()
        finally:
            algo.stop()
        learners = result["learners"]
        return [result["env_runners"]["team_episode_return_mean"],
                *(float(learners[f"agent_{k}"][m]) for k in range(3)
                  for m in ("policy_loss", "vf_loss"))]

    v1 = first_iteration("reference_v1", 0)
    assert all(np.isfinite(v1))
    assert first_iteration("reference", 0) == v1
    assert first_iteration("reference", 1) != v1
