"""The table of the committed 10-minute fuzz runs (experiments/results/fuzz/SURFACE-COMMIT-
fromSEED.txt, each the output of `python benchmarks/fuzz_SURFACE.py --minutes 10 --start
SEED` at COMMIT): one row per run, the last run of each surface marked. `python
experiments/scripts/fuzz_table.py` prints it."""

from __future__ import annotations

import re
from pathlib import Path

FUZZ = Path(__file__).resolve().parents[2] / "experiments" / "results" / "fuzz"
_LINE = re.compile(r"(\w+): (\d+) inputs, (\d+) clean refusals, (\d+) valid results, (\d+) "
                   r"tracebacks, (\d+) hangs, (\d+) silent accepts")
_NAME = re.compile(r"(\w+)-([0-9a-f]{7})-from(\d+)\.txt")


def runs(folder: Path = FUZZ) -> list[dict]:
    out = []
    for path in folder.glob("*.txt"):
        surface, commit, start = _NAME.fullmatch(path.name).groups()
        counts = [int(x) for x in _LINE.match(path.read_text()).groups()[1:]]
        out.append({"surface": surface, "commit": commit, "start": int(start),
                    **dict(zip(("inputs", "refused", "valid", "tracebacks", "hangs",
                                "silent"), counts))})
    out.sort(key=lambda r: (r["surface"], r["start"]))
    last = {r["surface"]: r for r in out}
    for r in out:
        r["last"] = last[r["surface"]] is r
    return out


def markdown(rows: list[dict], last_only: bool = False) -> str:
    lines = ["| surface | commit | inputs | clean refusals | valid results | tracebacks | "
             "hangs | silent accepts |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if last_only and not r["last"]:
            continue
        lines.append(f"| {r['surface']} | {r['commit']} | {r['inputs']:,} | {r['refused']:,} "
                     f"| {r['valid']:,} | {r['tracebacks']} | {r['hangs']} | {r['silent']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    import sys

    print(markdown(runs(), last_only="--last" in sys.argv[1:]), end="")
