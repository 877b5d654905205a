"""Mutation fuzzing of the archive reader for a while (issue 29): counts of inputs, clean
refusals, valid results, tracebacks and hangs. `python benchmarks/fuzz_archive.py --minutes 10`
is the issue's check; `--seed S` replays one input. The harness is :mod:`ltlcert.fuzz`."""

import sys

from ltlcert.fuzz import main

if __name__ == "__main__":
    sys.exit(main("archive", sys.argv[1:]))
