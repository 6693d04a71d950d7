"""The ``rllib`` console script (alias ``rllib-cohet``): train, evaluate, render, export, plot.

Ray 2.61 ships no ``rllib`` command; this one takes the former RLlib CLI's experiment YAML
(see :mod:`rllib_cohet.experiment`) and flags::

    rllib train --file configs/sampling_team.yaml [--stop JSON] [--set config.lr=1e-4 ...]
    rllib evaluate results/sampling_team [--episodes 10]
    rllib evaluate results/sampling_team results/sampling_hetgppo --out results.json
    rllib render results/sampling_team --out sampling.gif
    rllib export results/sampling_team --agent agent_0 --out agent_0.pt
    rllib plot results/sampling_team results/sampling_hetgppo --out plots
    rllib report results.json --out report --pair cohet_team:hetgppo
    rllib reproduce --report-only          # the paper's campaign (rllib_cohet.campaign)

Every user error (bad YAML, unknown or legacy key, wrong type or value) ends with one line
``rllib: error: ...`` on stderr and exit code 2, before Ray starts. A run whose trials fail
exits 1.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from rllib_cohet.experiment import build_config, load_experiment
from rllib_cohet.process_setup import setup_process
from rllib_cohet.quiet import quiet_notices
from rllib_cohet.settings import ExperimentError

#: Exit code of user errors (argparse's own).
USAGE_ERROR = 2
#: Help of ``-v`` where it only brings back what :mod:`rllib_cohet.quiet` silences.
VERBOSE_HELP = "also print Ray's, RLlib's and Tune's own notices"


def _parser(prog: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog, description="Train and evaluate HetGPPO / CoHet on VMAS with RLlib."
    )
    sub = parser.add_subparsers(dest="command", required=True,
                                metavar="{train,evaluate,render,export,plot,report,reproduce}")

    train = sub.add_parser("train", help="run an experiment YAML through Ray Tune")
    train.add_argument("-f", "--file", "--config-file", dest="file", required=True,
                       help="experiment YAML (e.g. configs/sampling_team.yaml)")
    train.add_argument("--stop", help='stop criteria as JSON, replacing the file\'s stop: '
                       '(e.g. \'{"training_iteration": 2}\')')
    train.add_argument("--checkpoint-freq", type=int, metavar="N",
                       help="checkpoint every N iterations (checkpoint_config."
                       "checkpoint_frequency)")
    train.add_argument("--storage-path", default="./results",
                       help="where Tune writes <experiment>/<trial>/ (default ./results)")
    train.add_argument("--ray-address", help="join this Ray cluster (e.g. auto); default: "
                       "start a private local Ray, dashboard on 127.0.0.1 only")
    train.add_argument("--num-cpus", type=int, help="CPUs of the local Ray (default: all)")
    train.add_argument("--num-samples", type=int, default=1, metavar="N",
                       help="trials; with runner.seed set, seeds seed .. seed+N-1")
    train.add_argument("--resume", action="store_true",
                       help="resume <storage-path>/<experiment> (unfinished and errored "
                       "trials continue from their last checkpoint)")
    train.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="override one value (dotted key, YAML "
                       "value): --set config.lr=1e-4 --set intrinsic.beta=0.1; repeatable")
    train.add_argument("-v", "--verbose", action="count", default=0,
                       help="Ray's, RLlib's and Tune's own notices and Tune's progress output "
                       "(-v status tables, -vv results)")

    ev = sub.add_parser("evaluate", help="deterministic episodes of a checkpoint, or (--out) "
                        "runs' evaluations and absolute metric as marl-eval JSON")
    ev.add_argument("runs", nargs="+", metavar="RUN", help="a checkpoint_* folder, or a trial "
                    "/ experiment folder (its newest checkpoint); with --out: trial or "
                    "experiment folders trained with evaluation.interval >= 1")
    ev.add_argument("--episodes", type=int, default=10, help="episodes (default 10; without "
                    "--out)")
    ev.add_argument("--out", help="write marl-eval's JSON layout here (e.g. results.json; "
                    "the final checkpoints' absolute metrics: results_final.json)")
    ev.add_argument("--name", action="append", default=[], help="the algorithm name of the "
                    "runs below each RUN, one per RUN (default: their variant)")
    ev.add_argument("-v", "--verbose", action="count", default=0, help=VERBOSE_HELP)
    ev.add_argument("--shift", action="append", default=[], metavar="KEY=VALUE[,VALUE...]",
                    help="evaluate under a shift, one row per value: obs_noise=<std>@<agent|all>, "
                    "comm_radius=<r>, drop=<agent>, environment.scenario_kwargs.<key>=<value> "
                    "(repeatable)")
    ev.add_argument("--shift-csv", default="shift.csv", metavar="PATH",
                    help="the CSV of the --shift rows (default ./shift.csv)")

    rend = sub.add_parser("render", help="one deterministic episode of a checkpoint as a GIF "
                          "or MP4")
    rend.add_argument("checkpoint", help="a checkpoint_* folder, or a folder with checkpoints "
                      "below it (the newest)")
    rend.add_argument("--out", default="episode.gif", help="the .gif (default episode.gif) "
                      "or .mp4 to write (MP4: pip install 'rllib-cohet[video]')")
    rend.add_argument("--steps", type=int, help="steps to draw (default: the episode length)")
    rend.add_argument("--fps", type=int, default=20, help="frames per second (default 20)")
    rend.add_argument("--seed", type=int, default=0, help="seed of the episode (default 0)")
    rend.add_argument("--size", type=int, default=400, help="width = height in pixels "
                      "(default 400)")
    rend.add_argument("-v", "--verbose", action="count", default=0, help=VERBOSE_HELP)

    exp = sub.add_parser("export", help="one agent's policy as a TorchScript file (no Ray "
                         "needed to run it)")
    exp.add_argument("checkpoint", help="a checkpoint_* folder, or a folder with checkpoints "
                     "below it (the newest)")
    exp.add_argument("--agent", required=True, help="the agent id, e.g. agent_0")
    exp.add_argument("--out", help="the .pt file to write (default <agent>.pt)")
    exp.add_argument("-v", "--verbose", action="count", default=0, help=VERBOSE_HELP)

    plot = sub.add_parser("plot", help="learning-curve PNGs from runs' progress.csv")
    plot.add_argument("runs", nargs="+", help="trial or experiment folders (searched for "
                      "progress.csv), e.g. results/sampling_team results/sampling_hetgppo")
    plot.add_argument("--out", default="plots", help="folder for the PNGs (default ./plots)")
    plot.add_argument("--mean-over-seeds", action="store_true",
                      help="one line per variant (mean +- std over its seeds), not per run")
    plot.add_argument("--x", choices=("env_steps", "iteration"), default="env_steps",
                      help="x axis (default env_steps)")
    plot.add_argument("--shift", action="store_true",
                      help="RUNS are CSVs of `evaluate --shift`: return against the shifted "
                      "value, one line per run")
    from rllib_cohet.evaluation.report import add_parser as add_report_parser

    add_report_parser(sub)
    sub.add_parser("reproduce", add_help=False, help="the paper's campaign: Table 1, the "
                   "beta search, Table 3, docs/results.md (rllib reproduce --help)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rllib`` / ``rllib-cohet``; returns the exit code.

    Args:
        argv: The arguments after the command name (default ``sys.argv[1:]``).
    """
    name = os.path.basename(sys.argv[0])
    prog = name if name in ("rllib", "rllib-cohet") else "rllib"
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["reproduce"]:  # its own flags: rllib_cohet.campaign.cli
        from rllib_cohet.campaign.cli import main as reproduce

        return reproduce(argv[1:], prog=f"{prog} reproduce")
    args = _parser(prog).parse_args(argv)
    setup_process()  # this process is ours: malloc and torch threads (not on import)
    try:
        with quiet_notices(getattr(args, "verbose", True)):  # plot starts no Ray
            code = COMMANDS[args.command](args, prog)
    except ExperimentError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        code = USAGE_ERROR
    return code


def _train(args: argparse.Namespace, prog: str) -> int:
    if args.num_samples < 1:
        raise ExperimentError(f"--num-samples must be >= 1, got {args.num_samples}")
    if args.checkpoint_freq is not None and args.checkpoint_freq < 0:
        raise ExperimentError(f"--checkpoint-freq must be >= 0, got {args.checkpoint_freq}")
    if args.ray_address and args.num_cpus is not None:
        raise ExperimentError("--num-cpus sizes a local Ray; a cluster (--ray-address) has its own")
    exp = load_experiment(args.file, args.overrides, args.stop, args.checkpoint_freq)
    from rllib_cohet.placement import check_device, check_gpu_placement, check_placement

    check_device(exp.settings.environment.device, local=not args.ray_address)
    check_gpu_placement(exp.settings)
    config = build_config(exp)
    needed = 1 + exp.settings.runner.num_env_runners
    local_cpus = max(needed, args.num_cpus or os.cpu_count() or 1)
    if not args.ray_address:  # a trial that can never be placed: an error, not a wait
        check_placement(exp.settings, config, local_cpus=local_cpus)

    from rllib_cohet.ray_start import ray_session
    from rllib_cohet.train import experiment_dir, run_experiment

    exp_dir = experiment_dir(exp, args.storage_path, resume=args.resume)
    changes = [flag for flag, given in (
        ("--set", args.overrides), ("--stop", args.stop is not None),
        ("--checkpoint-freq", args.checkpoint_freq is not None),
        ("--num-samples", args.num_samples != 1), ("-v", args.verbose)) if given]
    if args.resume and changes:
        print(f"{prog}: note: --resume continues {exp_dir} with the settings it was "
              f"started with; {', '.join(changes)} given now are not applied", file=sys.stderr)
    with ray_session(args.ray_address, local_cpus):
        if args.ray_address:
            import ray

            warning = check_placement(exp.settings, config, local_cpus=None,
                                      cluster=ray.cluster_resources())
            if warning:
                print(f"{prog}: {warning}", file=sys.stderr, flush=True)
        grid = run_experiment(
            exp,
            config,
            storage_path=args.storage_path,
            num_samples=args.num_samples,
            resume=args.resume,
            verbose=args.verbose,
        )
        if exp.settings.evaluation.write_json or args.resume:
            _write_trial_results(grid)
    for result in grid:
        state = "ERROR" if result.error else "done"
        ckpt = result.checkpoint.path if result.checkpoint else "no checkpoint"
        print(f"{state}: {result.path}  ({ckpt})", flush=True)
    print(f"TensorBoard: tensorboard --logdir {exp_dir}", flush=True)
    if grid.errors:
        print(f"{len(grid.errors)} trial(s) failed; see error.txt in their folders",
              file=sys.stderr)
        return 1
    return 0


def _write_trial_results(grid) -> None:
    """``evaluation.write_json``: each finished trial's marl-eval file in its folder.

    Read from each trial's own settings (its ``params.json``), so a ``--resume`` (which runs
    with the settings the trial was started with) writes it too.
    """
    import json
    from pathlib import Path

    from rllib_cohet.evaluate import TRIAL_RESULTS_FILE, read_trial_evaluations, write_results

    for result in grid:
        if not result.error:
            trial = Path(result.path)
            params = json.loads((trial / "params.json").read_text())
            stored = ((params.get("learner_config_dict") or {}).get("rllib_cohet") or {})
            if not (stored.get("evaluation") or {}).get("write_json"):
                continue
            out = trial / TRIAL_RESULTS_FILE
            write_results([read_trial_evaluations(trial)], out)
            print(f"wrote {out}", flush=True)


def _evaluate(args: argparse.Namespace, prog: str) -> int:
    if args.out is not None:
        if args.shift:
            raise ExperimentError("--shift writes its own CSV (--shift-csv); give it without "
                                  "--out (marl-eval results)")
        return _evaluate_to_marl_eval(args)
    if args.episodes < 1:
        raise ExperimentError(f"--episodes must be >= 1, got {args.episodes}")
    if len(args.runs) > 1 or args.name:
        raise ExperimentError("several RUNs or --name need --out results.json (one checkpoint "
                              "is evaluated without it)")
    from rllib_cohet.evaluate import evaluate, find_checkpoint
    from rllib_cohet.ray_start import ray_session

    checkpoint = find_checkpoint(args.runs[0])  # a bad path is an error before Ray starts
    shifts = []
    if args.shift:
        from rllib_cohet.shift import checkpoint_facts, parse_shift

        facts = checkpoint_facts(checkpoint)
        shifts = [s for spec in args.shift for s in parse_shift(spec, facts)]
    with ray_session():
        if shifts:
            from rllib_cohet.shift import evaluate_shift, report, write_csv

            rows = evaluate_shift(checkpoint, shifts, args.episodes)
            print(report(rows), flush=True)
            print(f"wrote {write_csv(rows, args.shift_csv)}")
        else:
            print(evaluate(args.runs[0], args.episodes).report(), flush=True)
    return 0


def _evaluate_to_marl_eval(args: argparse.Namespace) -> int:
    from rllib_cohet.evaluate import (
        check_results_out,
        collect_trials,
        final_path,
        summary,
        write_results,
    )
    from rllib_cohet.ray_start import ray_session

    out = check_results_out(args.out)  # bad input: an error before Ray starts
    trials = collect_trials(args.runs, args.name)
    with ray_session():
        results = write_results(trials, out)
    for result in results:
        print(summary(result), flush=True)
    print(f"wrote {out} (absolute_metrics: best checkpoint by evaluation return) and "
          f"{final_path(out)} (final checkpoint)", flush=True)
    return 0


def _render(args: argparse.Namespace, prog: str) -> int:
    if args.steps is not None and args.steps < 1:
        raise ExperimentError(f"--steps must be >= 1, got {args.steps}")
    if args.fps < 1:
        raise ExperimentError(f"--fps must be >= 1, got {args.fps}")
    if not 16 <= args.size <= 2000:
        raise ExperimentError(f"--size must be in 16..2000 pixels, got {args.size}")
    from rllib_cohet.evaluate import find_checkpoint
    from rllib_cohet.ray_start import ray_session
    from rllib_cohet.render import check_output, render

    check_output(args.out)
    find_checkpoint(args.checkpoint)  # a bad path is an error before Ray starts
    with ray_session():
        done = render(args.checkpoint, args.out, max_steps=args.steps, fps=args.fps,
                      seed=args.seed, size=args.size)
    print(f"wrote {done.path}: {done.frames} frames {done.size[0]}x{done.size[1]}, "
          f"team return {done.team_return:.3f}", flush=True)
    return 0


def _export(args: argparse.Namespace, prog: str) -> int:
    from rllib_cohet.evaluate import find_checkpoint
    from rllib_cohet.export import check_request, export_agent

    out = args.out or f"{args.agent}.pt"
    check_request(find_checkpoint(args.checkpoint), args.agent, out)  # before RLlib loads
    done = export_agent(args.checkpoint, args.agent, out)
    m = done.meta
    print(f"wrote {done.path}: {done.agent} of {m['checkpoint']}, obs [B, {m['obs_size']}], "
          f"message z [B, {m['z_dim']}], action [B, {m['action_dim']}], comm_radius "
          f"{m['comm_radius']:g}", flush=True)
    return 0


def _plot(args: argparse.Namespace, prog: str) -> int:
    if args.shift:
        from rllib_cohet.plots import plot_shift
        from rllib_cohet.shift import read_csv

        for path in plot_shift([read_csv(p) for p in args.runs], args.out):
            print(f"wrote {path}")
        return 0
    from rllib_cohet.plots import plot_learning_curves
    from rllib_cohet.runs import ENV_STEPS, ITERATION, find_runs

    try:
        runs = find_runs(args.runs)
    except FileNotFoundError as e:
        raise ExperimentError(str(e)) from None
    x = ENV_STEPS if args.x == "env_steps" else ITERATION
    written = plot_learning_curves(runs, args.out, x=x, mean_over_seeds=args.mean_over_seeds)
    print(f"{len(runs)} run(s): " + ", ".join(f"{r.experiment}/{r.label} "
                                             f"({r.iterations} it)" for r in runs))
    for path in written:
        print(f"wrote {path}")
    if not written:
        print(f"{prog}: no finite metric to plot yet (no episode ended?)", file=sys.stderr)
        return 1
    return 0


def _report(args: argparse.Namespace, prog: str) -> int:
    from rllib_cohet.evaluation.report import run

    return run(args, prog)


COMMANDS = {"train": _train, "evaluate": _evaluate, "render": _render, "export": _export,
            "plot": _plot, "report": _report}


if __name__ == "__main__":
    sys.exit(main())
