"""``python -m rllib_cohet ...`` is the ``rllib`` command (e.g. ``python -m rllib_cohet train
-f configs/smoke.yaml``): one command line, one set of defaults (the experiment files')."""

import sys

from rllib_cohet.cli import main

if __name__ == "__main__":
    sys.exit(main())
