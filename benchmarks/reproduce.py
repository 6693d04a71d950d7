"""Alias of ``rllib reproduce`` (:mod:`rllib_cohet.campaign`): the paper's campaign."""

import sys

from rllib_cohet.campaign.cli import main

if __name__ == "__main__":
    sys.exit(main(prog="python benchmarks/reproduce.py"))
