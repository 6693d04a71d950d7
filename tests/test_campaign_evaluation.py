"""The campaign's held-out evaluation: the runs' --set flags, the marl-eval files it keeps and
joins, and docs/results.md's rliable section (on hand-made marl-eval files)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from trial_files import write_trial

from rllib_cohet.campaign.cli import parse_args
from rllib_cohet.campaign.launch import command
from rllib_cohet.campaign.marl_eval import algorithm_name, run_file
from rllib_cohet.campaign.plan import plan
from rllib_cohet.campaign.records import RunRecord, append_records, record
from rllib_cohet.campaign.report import write_report
from rllib_cohet.campaign.rliable_section import TITLE
from rllib_cohet.evaluation.marl_eval_layout import (
    EvalRun,
    EvalStep,
    read_marl_eval,
    write_marl_eval,
)

NAN = math.nan
VARIANTS = ("ippo", "hetgppo", "cohet_team", "cohet_self")
EVAL_SETS = ["evaluation.interval=10", "evaluation.episodes=32", "evaluation.write_json=true",
             "checkpoint_config.num_to_keep=null"]


def _args(tmp_path: Path, *extra: str):
    return parse_args(["--results", str(tmp_path / "res"), "--docs", str(tmp_path / "docs"),
                       "--results-md", str(tmp_path / "results.md"), *extra])[0]


def _sets(cmd: list[str]) -> list[str]:
    return [cmd[i + 1] for i, c in enumerate(cmd) if c == "--set"]


def test_table_runs_evaluate_and_keep_every_checkpoint_searches_do_not(tmp_path):
    # profile v1 plans every kind of job (v2 plans no beta search and no Table 3)
    args = _args(tmp_path, "--profile", "reference_v1", "--scenarios", "sampling")
    jobs = {j.kind: j for j in plan(args)}
    table1 = _sets(command(jobs["table1"], args, "new"))
    assert table1[-4:] == EVAL_SETS and "checkpoint_config.checkpoint_frequency=5" in table1
    assert _sets(command(jobs["table3"], args, "new"))[-4:] == EVAL_SETS
    assert not any(s.startswith("evaluation.") for s in _sets(command(jobs["search"], args,
                                                                      "new")))
    small = _args(tmp_path, "--eval-interval", "1", "--eval-episodes", "8", "--steps", "6000",
                  "--checkpoint-freq", "1")
    assert _sets(command(plan(small)[0], small, "new"))[-4:-2] == [
        "evaluation.interval=1", "evaluation.episodes=8"]
    off = _args(tmp_path, "--eval-interval", "0")
    assert not any(s.startswith("evaluation.") for s in _sets(command(plan(off)[0], off,
                                                                      "new")))
    # a run shorter than the interval would have no evaluation: none asked for
    short = _args(tmp_path, "--steps", "12000")
    assert not any(s.startswith("evaluation.") for s in _sets(command(plan(short)[0], short,
                                                                      "new")))
    dry = args.dry_run()  # one iteration: evaluated at it
    assert dry.eval_interval == 1
    assert "evaluation.interval=1" in _sets(command(plan(dry)[0], dry, "new"))


@pytest.mark.parametrize(("flags", "message"), [
    (["--eval-interval", "-1"], "--eval-interval must be >= 0"),
    (["--eval-episodes", "0"], "--eval-episodes must be >= 1"),
    (["--eval-interval", "7"], "--eval-interval 7 is not a multiple of --checkpoint-freq 5"),
])
def test_bad_evaluation_flags_exit_2_naming_the_flag(tmp_path, capsys, flags, message):
    with pytest.raises(SystemExit) as e:
        _args(tmp_path, *flags)
    assert e.value.code == 2 and message in capsys.readouterr().err


def _eval_run(task: str, algorithm: str, seed: int, absolute: float) -> EvalRun:
    """One run: an evaluation at 30000 steps of returns 0 and 10 (so min-max is 0..10 on
    every task), and the absolute metric ``absolute`` on each of 4 episodes."""
    return EvalRun("vmas", task, algorithm, seed, [EvalStep(30000, {"return": [0.0, 10.0]})],
                   {"return": [absolute] * 4})


def _row(scenario: str, variant: str, seed: int, source: str = "authors",
         beta: str = "20") -> RunRecord:
    beta, mode = (beta, "percent") if variant.startswith("cohet") else ("", "")
    key = f"{scenario}_{variant}_s{seed}" if source != "searched" else \
        f"{scenario}_{variant}_b{beta}{mode}_s{seed}"
    return RunRecord(key, "table1", scenario, variant, 3, beta, mode,
                     source if beta else "", seed, 34, 204000, 1.0, 3.0, NAN, NAN, NAN, 60.0,
                     "abc")


def test_results_md_without_evaluation_data_says_so_in_one_line(tmp_path):
    args = _args(tmp_path, "--scenarios", "sampling", "--table3-steps", "0",
                 "--search-steps", "0")
    append_records(args.docs / "table1.csv", [_row("sampling", v, 0) for v in VARIANTS])
    text = write_report(args).read_text()
    section = text.split(TITLE, 1)[1].split("\n## ", 1)[0].strip().splitlines()
    assert len(section) == 1 and section[0].startswith("No Table-1 run has held-out evaluation")
    assert not (args.docs / "marl_eval.json").exists()


def test_results_md_rliable_section_from_hand_made_marl_eval_files(tmp_path):
    args = _args(tmp_path, "--scenarios", "navigation", "sampling", "--table3-steps", "0",
                 "--search-steps", "0")
    # normalised absolute scores (bounds 0..10 on both scenarios): ippo 0.1, 0.3; hetgppo
    # 0.2, 0.4; cohet_team 0.6, 0.8; cohet_self the same as hetgppo
    absolute = {"ippo": (1.0, 3.0), "hetgppo": (2.0, 4.0), "cohet_team": (6.0, 8.0),
                "cohet_self": (2.0, 4.0)}
    rows = []
    for s in ("navigation", "sampling"):
        for v in VARIANTS:
            for seed in (0, 1):
                rows.append(_row(s, v, seed))
                path = run_file(args.docs, rows[-1].key)
                path.parent.mkdir(parents=True, exist_ok=True)
                # the trial's own file names it as rllib train does (variant, training seed)
                write_marl_eval([_eval_run(s, v, seed, absolute[v][seed])], path)
    # a third seed of cohet_team on sampling only, and a searched beta on sampling only:
    # both left out of the aggregates (rliable: every algorithm on every task, same seeds)
    rows.append(_row("sampling", "cohet_team", 2))
    rows.append(_row("sampling", "cohet_self", 0, source="searched", beta="5"))
    for r in rows[-2:]:
        write_marl_eval([_eval_run("sampling", r.variant, r.seed, 9.0)],
                        run_file(args.docs, r.key))
    rows.append(_row("sampling", "ippo", 3))  # a row without evaluations: not in the file
    append_records(args.docs / "table1.csv", rows)
    assert algorithm_name(rows[-2]) == "cohet_self_b5percent"

    text = write_report(args).read_text()
    campaign = read_marl_eval(args.docs / "marl_eval.json")
    assert len(campaign) == 18
    keys = {(r.task, r.algorithm, r.seed_key) for r in campaign}
    assert ("sampling", "cohet_self_b5percent", "seed_0") in keys
    assert ("sampling", "ippo", "seed_3") not in keys
    data = json.loads((args.docs / "marl_eval.json").read_text())
    assert data["vmas"]["navigation"]["hetgppo"]["seed_1"]["absolute_metrics"] == {
        "return": [4.0] * 4}

    section = text.split(TITLE, 1)[1].split("\n## ", 1)[0]
    assert "18 runs, 1 evaluation(s) per run of 2 episodes each, absolute metric 4 episodes" \
        in section
    assert ("Left out of the aggregates (rliable needs every algorithm on every scenario "
            "with one number of seeds): cohet_team seed_2 (not on every scenario); "
            "cohet_self_b5percent (not on every scenario aggregated).") in section
    lines = section.splitlines()
    # cohet_team: scores 0.6, 0.8 on both tasks: IQM = mean = median = 0.7, gap 0.3
    team = next(line for line in lines if line.startswith("| cohet_team | 2 |"))
    cells = [c.strip() for c in team.strip("|").split("|")]
    assert [c.split(" [")[0] for c in cells[2:]] == ["0.700", "0.700", "0.700", "0.300"]
    ippo = next(line for line in lines if line.startswith("| ippo | 2 |"))
    assert ippo.split("|")[3].strip().startswith("0.200")  # IQM of 0.1, 0.3, 0.1, 0.3
    # every cohet_team run beats every hetgppo run; cohet_self ties hetgppo everywhere
    assert "| cohet_team | hetgppo | 1.000 [1.000, 1.000] |" in section
    assert "| cohet_self | hetgppo | 0.500 [" in section  # point estimate: all ties
    assert "navigation: (0, 10), sampling: (0, 10)" in section
    for f in ("aggregates", "probability_of_improvement", "performance_profile"):
        assert f"![{f}](docs/rliable/{f}.png)" in section
        assert (args.docs / "rliable" / f"{f}.png").is_file()
    # beside the paper-metric tables: after Table 2, before the learning curves
    assert text.index("## Table 2") < text.index(TITLE) < text.index("## Figure 3")


def test_a_finished_run_keeps_its_marl_eval_file_in_docs(tmp_path):
    args = _args(tmp_path, "--profile", "reference_v1", "--scenarios", "sampling",
                 "--steps", "12000", "--search-steps", "0", "--table3-steps", "0")
    job = next(j for j in plan(args) if j.key == "sampling_hetgppo_s0")
    trial = job.storage(args.results) / "exp" / "t0"
    write_trial(trial, "hetgppo", 0, [NAN, 8.0])
    write_marl_eval([_eval_run("sampling", "hetgppo", 0, 5.0)], trial / "marl_eval.json")
    assert record(job, args, 12.5, commit="abc1234") is None
    (kept,) = read_marl_eval(run_file(args.docs, job.key))
    assert kept.absolute == {"return": [5.0] * 4}
