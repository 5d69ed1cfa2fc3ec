"""``python -m benchmarks.safety``: the command line of the fault-injection benchmark."""

import sys

from benchmarks.safety.cli import main
from skills.cli import run_main

if __name__ == "__main__":  # not in the spawned workers, which import this as __mp_main__
    sys.exit(run_main(main))
