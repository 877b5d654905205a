"""Steps and wall minutes until a run first reaches the paper's success rate, per (config,
method, variant), guided and unguided side by side, from the committed learning records.

    python benchmarks/time_to_success.py [RUN_DIR_OR_ARCHIVE ...] [--out FILE.md]

With no argument it reads every committed archive: ``experiments/results/archive`` (the
reproduction, unguided) and every ``experiments/results/**/archive`` (the experiments, guided
ones included), each labelled by its folder. A run's
record is its ``progress.csv`` (success on the 30 evaluation states from q₀, every 50,000
steps in the reproduction, every 25,000 in the guided runs: a step is exact up to that
spacing); the target is the paper's rate of the (config, method), 80% for the patrol
(``ltlcert.reproduce.time_to_success``). The ratio column is the variant's median step over
the unguided median of the same (config, method): the issue's goal is ≤ 0.25.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ltlcert.reproduce.time_to_success import format_table, group_times

ROOT = Path(__file__).resolve().parent.parent / "experiments" / "results"


def _label(archive: Path) -> str:
    """The experiment an archive belongs to: ``reproduction`` for the paper's, else its
    folder under experiments/results (``guided/screen``, ``ablation_penalize``, …)."""
    try:
        rel = archive.resolve().relative_to(ROOT.resolve())
    except ValueError:
        return archive.name
    return "reproduction" if rel.parts == ("archive",) else "/".join(rel.parts[:-1])


def run_dirs(paths: list[str]) -> list[tuple[Path, str]]:
    """(run directory with progress.csv, experiment label) under the given paths, or the
    committed archives."""
    roots = [Path(p) for p in paths] or [ROOT / "archive", *sorted(ROOT.glob("**/archive"))]
    found: dict[Path, str] = {}
    for r in roots:
        runs = [r] if (r / "progress.csv").is_file() else sorted(
            p.parent for p in r.glob("**/progress.csv") if (p.parent / "config.json").is_file())
        for d in runs:
            found.setdefault(d, _label(r))
    return list(found.items())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="*", help="run directories or archives (default: committed)")
    ap.add_argument("--out", help="also write the table to this Markdown file")
    args = ap.parse_args()
    table = format_table(group_times(run_dirs(args.paths)))
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")


if __name__ == "__main__":
    main()
