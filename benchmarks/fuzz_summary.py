"""Mutation fuzzing of the summary reader for a while (issue 29): counts of inputs, clean
refusals, valid results, tracebacks and hangs. `python benchmarks/fuzz_summary.py --minutes 10`
is the issue's check; `--seed S` replays one input. The harness is :mod:`ltlcert.fuzz`."""

import sys

from ltlcert.fuzz import main

if __name__ == "__main__":
    sys.exit(main("summary", sys.argv[1:]))
