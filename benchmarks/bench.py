"""Benchmarks of the harness on the default rock pile; writes benchmarks/RESULTS.md.

    python benchmarks/bench.py            # full run (about 40 min on 2 cores)
    python benchmarks/bench.py --quick    # smaller sizes

The measurements live in `figures.py`. This entry script imports nothing heavy at module level
because the worker processes that `run_batch` spawns (figure 3) re-run the main module's
top-level imports: importing the harness, OpenCV and the profiler here would make every worker
start slower than a worker of the `harness` command does, and distort the throughput figure.
"""

from __future__ import annotations

import sys


def main() -> int:
    from figures import main as run_benchmarks

    return run_benchmarks(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
