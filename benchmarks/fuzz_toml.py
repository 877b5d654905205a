"""Mutation fuzzing of the toml reader for a while (issue 29): counts of inputs, clean
refusals, valid results, tracebacks and hangs. `python benchmarks/fuzz_toml.py --minutes 10`
is the issue's check; `--seed S` replays one input. The harness is :mod:`ltlcert.fuzz`."""

import sys

from ltlcert.fuzz import main

if __name__ == "__main__":
    sys.exit(main("toml", sys.argv[1:]))
