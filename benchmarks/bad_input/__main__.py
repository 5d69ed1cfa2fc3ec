"""``python -m benchmarks.bad_input``: run the bad-input table and write its report."""

import sys

from benchmarks.bad_input.cli import main
from skills.cli import run_main

if __name__ == "__main__":
    sys.exit(run_main(main))
