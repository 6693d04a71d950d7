"""Ray Tune grid search over CoHet's beta (x seeds) for one scenario and variant.

Locally, on 2 CPUs with a small budget (two trials at a time, one CPU each)::

    OMP_NUM_THREADS=1 python tune_experiments/beta_search.py \\
        --config configs/sampling_team.yaml --betas 0 0.02 0.05 0.2 --seeds 2 --iterations 10

On a Ray cluster only the flags change (the cluster's CPUs run the trials in parallel)::

    ray submit tune_experiments/cluster/aws.yaml tune_experiments/beta_search.py -- \\
        --ray-address auto --config configs/sampling_team.yaml \\
        --betas 0 0.01 0.02 0.05 0.1 0.2 0.5 --seeds 4 --iterations 1000 --scheduler asha

Every trial is the experiment YAML's run (``rllib train`` would run the same) with its own
beta (``intrinsic.beta``) and seed. Tune writes the trials under ``<storage-path>/<name>/``;
at the end this script writes ``beta_search.csv`` (beta, seed, iterations, final extrinsic
team and agent return, mean intrinsic reward, status) and ``beta_search.png`` (final team
return vs beta) there and prints the table. ``--resume`` continues an interrupted search.
``--scheduler asha`` stops weak trials early on the extrinsic team return (a trial it stopped
has fewer iterations in the table). Ray's, RLlib's and Tune's own notices are silenced as in
``rllib train`` (:mod:`rllib_cohet.quiet`); ``-v`` prints them and Tune's status tables.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # a checkout without pip install

from rllib_cohet.experiment import build_config, load_experiment  # noqa: E402
from rllib_cohet.process_setup import setup_process  # noqa: E402
from rllib_cohet.settings import ExperimentError  # noqa: E402


def _args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", "-f", default="configs/sampling_team.yaml",
                        help="a CoHet experiment YAML (default configs/sampling_team.yaml)")
    parser.add_argument("--betas", nargs="+", type=float, default=[0.0, 0.02, 0.05, 0.2],
                        help="the grid (default 0 0.02 0.05 0.2; 0 = HetGPPO's reward)")
    parser.add_argument("--seeds", type=int, default=2, help="seeds runner.seed .. +N-1")
    parser.add_argument("--iterations", type=int, default=10,
                        help="training iterations per trial (the budget)")
    parser.add_argument("--scheduler", choices=("none", "asha"), default="none")
    parser.add_argument("--grace-period", type=int, default=2,
                        help="ASHA: iterations before a trial can be stopped (default 2)")
    parser.add_argument("--name", help="experiment folder (default <config name>_beta_search)")
    parser.add_argument("--storage-path", default="./results",
                        help="Tune's storage: a folder, or a cluster's shared path / s3://...")
    parser.add_argument("--ray-address", help="join this Ray cluster (auto inside `ray submit`"
                        " / `ray job submit`); default: a private local Ray")
    parser.add_argument("--num-cpus", type=int, help="CPUs of the local Ray (default: all)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override one YAML value, as rllib train --set")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted search")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="Ray's, RLlib's and Tune's own notices and Tune's status tables")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.iterations < 1:
        parser.error("--seeds and --iterations must be >= 1")
    return args


def resolve_config(path: str) -> Path:
    """``path`` as given, else relative to the project checkout rllib_cohet is installed from.

    ``ray submit`` copies only this script to the head and runs it from the home folder;
    the cluster YAMLs install the checkout there (``pip install -e ~/rllib-cohet``), so
    ``--config configs/sampling_team.yaml`` still names the same file.
    """
    import rllib_cohet

    given = Path(path).expanduser()
    project = Path(rllib_cohet.__file__).resolve().parents[1] / path
    if given.is_file() or given.is_absolute() or not project.is_file():
        return given  # a missing file is reported by load_experiment, with its path
    return project


def main(argv: list[str] | None = None) -> int:
    args = _args(argv)
    setup_process()  # this process is ours: malloc and torch threads (not on import)
    from rllib_cohet.quiet import quiet_notices

    with quiet_notices(args.verbose):
        return _search(args)


def _search(args: argparse.Namespace) -> int:
    try:
        from rllib_cohet.beta_search import asha, check_betas, param_space

        betas = check_betas(args.betas)
        stop = json.dumps({"training_iteration": args.iterations})
        exp = load_experiment(resolve_config(args.config), args.overrides, stop)
        config = build_config(exp)
        space = param_space(config, exp, betas, args.seeds)
        scheduler = asha(args.iterations, args.grace_period) if args.scheduler == "asha" else None
        if args.ray_address and args.num_cpus is not None:
            raise ExperimentError("--num-cpus sizes a local Ray; a cluster has its own")
    except ExperimentError as e:
        print(f"beta_search: error: {e}", file=sys.stderr)
        return 2
    from ray import tune

    from rllib_cohet.beta_search import results_table
    from rllib_cohet.ray_start import ray_session
    from rllib_cohet.train import IterationLine, TrialsDone, ppo_trainable

    name = args.name or f"{exp.name}_beta_search"
    storage = args.storage_path
    if "://" not in storage:
        storage = str(Path(storage).expanduser().resolve())
    exp_path = f"{storage.rstrip('/')}/{name}"
    with ray_session(args.ray_address, args.num_cpus):
        if args.resume:
            if not tune.Tuner.can_restore(exp_path):
                print(f"beta_search: error: --resume: no search at {exp_path}", file=sys.stderr)
                return 2
            tuner = tune.Tuner.restore(exp_path, trainable=ppo_trainable(),
                                       resume_errored=True)
        else:
            tuner = tune.Tuner(
                ppo_trainable(),
                param_space=space,
                tune_config=tune.TuneConfig(scheduler=scheduler),
                run_config=tune.RunConfig(
                    name=name,
                    storage_path=storage,
                    stop=exp.stop,
                    checkpoint_config=tune.CheckpointConfig(**exp.checkpoint),
                    failure_config=tune.FailureConfig(
                        max_failures=exp.settings.fault_tolerance.max_trial_failures),
                    callbacks=[IterationLine(exp.stop),
                               TrialsDone(len(betas) * args.seeds)],
                    verbose=args.verbose,
                ),
            )
        print(f"beta search: {exp.source}, betas {betas}, {args.seeds} seed(s), "
              f"{args.iterations} iterations per trial -> {exp_path}", flush=True)
        grid = tuner.fit()
        rows = results_table(grid)
    _report(rows, exp_path, f"{exp.scenario} {exp.variant}: return vs beta")
    return 1 if grid.errors else 0


def _report(rows: list, exp_path: str, title: str) -> None:
    """Writes ``beta_search.csv`` and ``.png`` next to the trials and prints the table."""
    from rllib_cohet.beta_search import plot_return_vs_beta, summary, write_csv

    local = Path(exp_path) if "://" not in exp_path else Path(".")
    csv_path = write_csv(rows, local / "beta_search.csv")
    png_path = plot_return_vs_beta(rows, local / "beta_search.png", title)
    print(f"{'beta':>8} {'seed':>4} {'iters':>5} {'team_return':>12} {'agent_return':>12} "
          f"{'r_int':>9} status")
    for r in rows:
        print(f"{r.beta:8.4g} {r.seed!s:>4} {r.iterations:5d} {r.team_return:12.3f} "
              f"{r.agent_return:12.3f} {r.intrinsic_reward:9.4f} {r.status}")
    for beta, mean, std, n in summary(rows):
        print(f"beta {beta:g}: team return {mean:.3f} +- {std:.3f} over {n} trial(s)")
    print(f"wrote {csv_path}\nwrote {png_path}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
