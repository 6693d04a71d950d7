"""The ``rllib`` console script (alias ``rllib-cohet``): ``train`` and ``evaluate``.

Ray 2.61 ships no ``rllib`` command; this one takes the former RLlib CLI's experiment YAML
(see :mod:`rllib_cohet.experiment`) and flags::

    rllib train --file configs/sampling_team.yaml [--stop JSON] [--set config.lr=1e-4 ...]
    rllib evaluate results/sampling_team [--episodes 10]

Every user error (bad YAML, unknown or legacy key, wrong type or value) ends with one line
``rllib: error: ...`` on stderr and exit code 2, before Ray starts. A run whose trials fail
exits 1.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from rllib_cohet.experiment import ExperimentError, build_config, load_experiment

#: Exit code of user errors (argparse's own).
USAGE_ERROR = 2


def _parser(prog: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog, description="Train and evaluate HetGPPO / CoHet on VMAS with RLlib."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="{train,evaluate}")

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
                       help="trials; with config.seed set, seeds seed .. seed+N-1")
    train.add_argument("--resume", action="store_true",
                       help="resume <storage-path>/<experiment> (unfinished and errored "
                       "trials continue from their last checkpoint)")
    train.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="override one value (dotted key, YAML "
                       "value): --set config.lr=1e-4 --set cohet.beta=0.1; repeatable")
    train.add_argument("-v", "--verbose", action="count", default=0,
                       help="Tune's own progress output (-v status tables, -vv results)")

    ev = sub.add_parser("evaluate", help="deterministic episodes of a checkpoint")
    ev.add_argument("checkpoint", help="a checkpoint_* folder, or a trial / experiment "
                    "folder (its newest checkpoint)")
    ev.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rllib`` / ``rllib-cohet``; returns the exit code.

    Args:
        argv: The arguments after the command name (default ``sys.argv[1:]``).
    """
    name = os.path.basename(sys.argv[0])
    prog = name if name in ("rllib", "rllib-cohet") else "rllib"
    args = _parser(prog).parse_args(argv)
    try:
        code = _train(args, prog) if args.command == "train" else _evaluate(args)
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
    config = build_config(exp)

    from rllib_cohet.train import experiment_dir, init_ray, run_experiment

    exp_dir = experiment_dir(exp, args.storage_path, resume=args.resume)
    changes = [flag for flag, given in (
        ("--set", args.overrides), ("--stop", args.stop is not None),
        ("--checkpoint-freq", args.checkpoint_freq is not None),
        ("--num-samples", args.num_samples != 1), ("-v", args.verbose)) if given]
    if args.resume and changes:
        print(f"{prog}: note: --resume continues {exp_dir} with the settings it was "
              f"started with; {', '.join(changes)} given now are not applied", file=sys.stderr)
    needed = 1 + exp.config.get("num_env_runners", 0)
    started = init_ray(args.ray_address, max(needed, args.num_cpus or os.cpu_count() or 1))
    try:
        grid = run_experiment(
            exp,
            config,
            storage_path=args.storage_path,
            num_samples=args.num_samples,
            resume=args.resume,
            verbose=args.verbose,
        )
    finally:
        if started:
            import ray

            ray.shutdown()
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


def _evaluate(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ExperimentError(f"--episodes must be >= 1, got {args.episodes}")
    from rllib_cohet.evaluate import evaluate, find_checkpoint
    from rllib_cohet.train import init_ray

    find_checkpoint(args.checkpoint)  # a bad path is an error before Ray starts
    started = init_ray(None)
    try:
        print(evaluate(args.checkpoint, args.episodes).report(), flush=True)
    finally:
        if started:
            import ray

            ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
