"""``python -m benchmarks.robustness``: the command line of the robustness sweep."""

import sys

from benchmarks.robustness.cli import main
from skills.cli import run_main

if __name__ == "__main__":  # not in the spawned workers, which import this as __mp_main__
    sys.exit(run_main(main))
