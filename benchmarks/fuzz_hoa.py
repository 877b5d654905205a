"""Mutation fuzzing of the hoa reader for a while (issue 29): counts of inputs, clean
refusals, valid results, tracebacks and hangs. `python benchmarks/fuzz_hoa.py --minutes 10`
is the issue's check; `--seed S` replays one input. The harness is :mod:`ltlcert.fuzz`."""

import sys

from ltlcert.fuzz import main

if __name__ == "__main__":
    sys.exit(main("hoa", sys.argv[1:]))
