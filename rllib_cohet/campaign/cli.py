"""``rllib reproduce``: the paper's campaign from the command line.

    OMP_NUM_THREADS=1 rllib reproduce --jobs 2            # the campaign (resumable)
    OMP_NUM_THREADS=1 rllib reproduce --report-only       # docs/results.md

The flags build one :class:`~rllib_cohet.campaign.options.CampaignOptions`; the actions
(``--forget``, ``--build-only``, ``--report-only``, a sweep and its report) take it.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from rllib_cohet.campaign.constants import ROOT, SCENARIOS, TABLE3_AGENTS, VARIANTS
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.profiles import PROFILES
from rllib_cohet.campaign.schedule import parse_duration
from rllib_cohet.settings import ExperimentError

#: Flags that pick what to do rather than what the campaign is (not in CampaignOptions).
ACTIONS = ("report_only", "forget", "why", "dry_run", "build_only")


def _budget_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", choices=sorted(PROFILES), default="reference",
                   help="reference: configs/reference (the authors' settings, profile v2; "
                        "default: what v2 changes, rows labelled reference-v2, keys ending "
                        "in _v2); reference_v1: configs/reference/v1 (profile v1, the first "
                        "campaign's rows); project: configs/")
    p.add_argument("--steps", type=int, default=204000,
                   help="env steps per Table-1 run (default 204000 = 34 x 6000, 1/294 of the "
                        "paper's 6e7)")
    p.add_argument("--seeds", type=int, default=4, help="Table 1 seeds 0 .. N-1 (default 4)")
    p.add_argument("--scenarios", nargs="+", choices=SCENARIOS,
                   help="in the order run (default: the profile's; reference: reverse "
                        "transport, joint passage, simple spread, navigation, flocking, "
                        "sampling; the others: Table 1's order)")
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--batch", type=int, default=6000, help="env steps per iteration")
    p.add_argument("--envs", type=int, default=30,
                   help="sub-envs (default 30: 6000 / 30 = one 200-step episode each)")
    p.add_argument("--minibatch", type=int, help="default: the profile's (reference: 4096)")
    p.add_argument("--epochs", type=int, help="default: the profile's (reference: 40 or 45)")
    p.add_argument("--lr", type=float, help="default: the profile's (reference: 5e-5)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="more rllib train --set overrides, e.g. environment.device=cuda")
    p.add_argument("--search-steps", type=int,
                   help="env steps per beta-search trial (0: no search; default 60000, "
                        "profile reference: 0)")
    p.add_argument("--search-seeds", type=int, nargs="+", default=[100, 101],
                   help="consecutive seeds of the search (default 100 101)")
    p.add_argument("--search-percent", type=float, nargs="*", default=[5.0, 20.0, 50.0])
    p.add_argument("--search-plain", type=float, nargs="*", default=[0.1, 1.0])
    p.add_argument("--table3-steps", type=int,
                   help="env steps per Table-3 run (0: skip Table 3; default 204000, "
                        "profile reference: 0)")
    p.add_argument("--table3-seeds", type=int, default=2)
    p.add_argument("--table3-agents", nargs="+", type=int, default=list(TABLE3_AGENTS))


def _run_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--checkpoint-freq", type=int, default=5)
    p.add_argument("--eval-interval", type=int, default=10, metavar="N",
                   help="held-out evaluation of the Table-1 and Table-3 runs every N "
                        "iterations (evaluation.interval; 0: off; default 10: about 5%% of a "
                        "reference run's iterations); a multiple of --checkpoint-freq")
    p.add_argument("--eval-episodes", type=int, default=32, metavar="M",
                   help="episodes per evaluation (evaluation.episodes, default 32; the "
                        "absolute metric at the end: 10 x M)")
    p.add_argument("--jobs", type=int, default=1, help="runs at a time")
    p.add_argument("--cpus-per-job", type=int, default=1)
    p.add_argument("--time-limit", metavar="DURATION",
                   help="e.g. 2h40m: start only jobs expected to end within it, stop the "
                        "rest when it is reached, then write the report")
    p.add_argument("--ray-address", help="run every job on this Ray cluster")
    p.add_argument("--results", type=Path,
                   help="Tune folders and logs (not committed; default "
                        "results/reproduce_<profile>, reference: results/"
                        "reproduce_reference_v2, reference_v1: results/reproduce_reference)")
    p.add_argument("--docs", type=Path, default=ROOT / "docs" / "reproduce",
                   help="the CSVs, curves and figures (committed)")
    p.add_argument("--results-md", type=Path, default=ROOT / "docs" / "results.md")
    p.add_argument("--commit-records", action="store_true",
                   help="git commit --docs each time a job writes its rows, and --docs with "
                        "--results-md when the sweep stops (only those paths)")
    p.add_argument("--poll-s", type=float, default=5.0, help=argparse.SUPPRESS)


def _action_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--report-only", action="store_true", help="only write docs/results.md")
    p.add_argument("--forget", nargs="+", metavar="KEY", default=[],
                   help="make these done jobs pending again (rows, curves and Tune folders "
                        "removed; the next sweep, or the running one, runs them from scratch), "
                        "then exit; needs --why")
    p.add_argument("--why", help="the reason for --forget, kept in sweep_log.jsonl and the "
                                 "report")
    p.add_argument("--dry-run", action="store_true",
                   help="one iteration of each kind of job, in temp folders")
    p.add_argument("--build-only", action="store_true",
                   help="only build (validate) every job's config, then exit")


def parser(prog: str = "rllib reproduce") -> argparse.ArgumentParser:
    """The flags of ``rllib reproduce``."""
    p = argparse.ArgumentParser(
        prog=prog, description="The paper's experiments (section 5), CoHet as its authors "
        "ran it, at a stated budget: Table 1, the beta search, Table 3, docs/results.md.")
    _budget_flags(p)
    _run_flags(p)
    _action_flags(p)
    return p


def _check(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    seeds = args.search_seeds
    if seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        p.error(f"--search-seeds must be consecutive (the search runs seed .. seed+N-1), "
                f"got {seeds}")
    if args.forget and not args.why:
        p.error("--forget needs --why \"...\" (the reason goes into the report)")
    if args.eval_interval < 0:
        p.error(f"--eval-interval must be >= 0 (0: off), got {args.eval_interval}")
    if args.eval_episodes < 1:
        p.error(f"--eval-episodes must be >= 1, got {args.eval_episodes}")
    if args.eval_interval and (args.checkpoint_freq < 1
                               or args.eval_interval % args.checkpoint_freq):
        p.error(f"--eval-interval {args.eval_interval} is not a multiple of --checkpoint-freq "
                f"{args.checkpoint_freq} (the absolute metric re-evaluates the best evaluated "
                "policy: every evaluation needs its checkpoint)")
    if args.batch % args.envs:
        p.error(f"--batch {args.batch} is not a multiple of --envs {args.envs}")
    if args.time_limit is not None:
        try:
            args.time_limit = parse_duration(args.time_limit)
        except ValueError as e:
            p.error(f"--time-limit: {e}")


def parse_args(argv: Sequence[str] | None = None,
               prog: str = "rllib reproduce") -> tuple[CampaignOptions, argparse.Namespace]:
    """(the campaign's options, the action flags) of ``argv``; a bad flag exits 2."""
    p = parser(prog)
    args = p.parse_args(argv)
    _check(p, args)
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in vars(args).items()
              if k not in ACTIONS}
    values["results"] = args.results.resolve() if args.results else None
    return CampaignOptions(**values), argparse.Namespace(**{k: getattr(args, k)
                                                            for k in ACTIONS})


def _sweep_and_report(options: CampaignOptions, dry_run: bool, argv: Sequence[str]) -> int:
    from rllib_cohet.campaign.plan import done_keys, plan
    from rllib_cohet.campaign.report import write_report
    from rllib_cohet.campaign.sweep import commit_now, sweep
    from rllib_cohet.campaign.sweep_log import log_entry

    options.results.mkdir(parents=True, exist_ok=True)
    options.docs.mkdir(parents=True, exist_ok=True)
    log_entry(options.docs, command=" ".join(["rllib", "reproduce", *argv]))
    failed = sweep(options)
    if dry_run:
        print("dry run: " + (f"FAILED {failed}" if failed else "every job ran"))
        return 1 if failed else 0
    if failed:
        print(f"{len(failed)} job(s) failed: {' '.join(failed)}", flush=True)
    print(f"wrote {write_report(options)}")
    done, total = len(done_keys(options)), len(plan(options))
    commit_now(options, f"campaign: sweep stopped, {done} of {total} jobs done; results.md "
               f"regenerated", report=True)
    return 0


def run(options: CampaignOptions, actions: argparse.Namespace,
        argv: Sequence[str] = ()) -> int:
    """Does what ``actions`` ask with ``options``; returns the exit code."""
    if actions.dry_run:
        options = options.dry_run()
        shutil.rmtree(options.results, ignore_errors=True)
    if actions.forget:
        from rllib_cohet.campaign.forget import forget

        forget(options, actions.forget, actions.why)
        return 0
    if actions.build_only:
        from rllib_cohet.campaign.launch import build_all
        from rllib_cohet.campaign.plan import plan

        jobs = plan(options)
        failed = build_all(jobs, options)
        print(f"built {len(jobs) - len(failed)} of {len(jobs)} configs")
        return 1 if failed else 0
    if not actions.report_only:
        return _sweep_and_report(options, actions.dry_run, argv)
    from rllib_cohet.campaign.report import write_report

    print(f"wrote {write_report(options)}")
    return 0


def main(argv: Sequence[str] | None = None, prog: str = "rllib reproduce") -> int:
    """Entry point of ``rllib reproduce``; returns the exit code (2: a user error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    options, actions = parse_args(argv, prog)
    try:
        return run(options, actions, argv)
    except ExperimentError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2

