"""``python -m benchmarks.compare_strategies``: the command line of the strategy benchmark."""

import sys

from benchmarks.compare_strategies.cli import main
from skills.cli import run_main

if __name__ == "__main__":  # not in the spawned workers, which import this as __mp_main__
    sys.exit(run_main(main))
