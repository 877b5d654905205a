"""Learning curves of a training run, as comparable across methods (Figure 2).

With ``uniform`` q_init an episode may start anywhere in the automaton — in example 1's
accepting sink it lasts one step and scores r_g — so the mean normalised reward of all
episodes is not comparable with the standard method's, whose episodes all start in q_0.
Two curves are: the success of the current actor on the evaluation states from q_0
(``progress.csv``, written during training) and the normalised reward of the training
episodes that *start in q_0* (``curves.csv`` rows with ``q_init == q_0``), binned over the
training steps.

A run directory has ``curves.csv``; a committed policy directory (``ltlcert.reproduce.archive``)
has the binned form, ``learning.csv``, instead. :func:`learning_record` reads either.

:func:`stage_success_bins` counts the training episodes' successes by the automaton state they
started in (``stages.csv`` in a committed policy directory): with ``uniform`` q_init it shows
which stages of the task a run has learnt, and when — e.g. a reward that teaches the last
stage first and never reaches q_0.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import numpy as np

from ltlcert.errors import ConfigError

__all__ = ["q0_reward_bins", "learning_record", "read_csv_rows", "stage_success_bins",
           "LEARNING_FIELDS", "STAGE_FIELDS", "N_BINS", "N_STAGE_BINS"]

#: Bins of the q_0 reward curve over the training budget.
N_BINS = 50
LEARNING_FIELDS = ("member", "seed", "bin_end", "episodes", "normalized_reward")
#: Bins of the per-stage success counts over the training budget.
N_STAGE_BINS = 10
STAGE_FIELDS = ("member", "seed", "q_init", "bin_end", "episodes", "successes")


def read_csv_rows(path: str | os.PathLike) -> list[dict[str, str]]:
    """The rows of a CSV file with a header; ConfigError naming the file if unreadable."""
    try:
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ConfigError(f"{path}: cannot read ({type(e).__name__}: {e})") from e


def q0_reward_bins(rows: list[dict[str, str]], member: int, q0: int, steps: int,
                   n_bins: int = N_BINS) -> dict[str, list]:
    """Member ``member``'s mean normalised reward of the episodes that started in ``q0``,
    in ``n_bins`` equal bins of the ``steps`` training steps (by the step an episode ended).

    Returns ``{"bin_end": [...], "episodes": [...], "normalized_reward": [...]}`` with
    ``None`` for a bin without such an episode."""
    mine = [r for r in rows if int(r["member"]) == member and int(r["q_init"]) == q0]
    step = np.array([int(r["step"]) for r in mine], dtype=np.int64)
    val = np.array([float(r["normalized_reward"]) for r in mine])
    edges = np.linspace(0, steps, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, step, side="left") - 1, 0, n_bins - 1)
    count = np.bincount(idx, minlength=n_bins)
    total = np.bincount(idx, weights=val, minlength=n_bins)
    mean = [None if c == 0 else float(t / c) for t, c in zip(total, count)]
    return {"bin_end": [int(round(e)) for e in edges[1:]], "episodes": count.tolist(),
            "normalized_reward": mean}


def stage_success_bins(rows: list[dict[str, str]], member: int, n_q: int, steps: int,
                       n_bins: int = N_STAGE_BINS) -> dict[str, Any]:
    """Member ``member``'s training episodes by start state q_init and by bin of the ``steps``
    training steps (the step an episode ended): ``bin_end`` (n_bins,), ``episodes`` and
    ``successes`` (n_q, n_bins) int arrays."""
    mine = [r for r in rows if int(r["member"]) == member]
    step = np.array([int(r["step"]) for r in mine], dtype=np.int64)
    q = np.array([int(r["q_init"]) for r in mine], dtype=np.int64)
    ok = np.array([int(r["success"]) for r in mine], dtype=np.int64)
    if len(q) and not (0 <= q.min() and q.max() < n_q):
        raise ConfigError(f"q_init outside 0..{n_q - 1} in the training curves")
    edges = np.linspace(0, steps, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, step, side="left") - 1, 0, n_bins - 1)
    cell = q * n_bins + idx
    count = np.bincount(cell, minlength=n_q * n_bins).reshape(n_q, n_bins)
    wins = np.bincount(cell, weights=ok, minlength=n_q * n_bins).reshape(n_q, n_bins)
    return {"bin_end": [int(round(e)) for e in edges[1:]], "episodes": count,
            "successes": wins.astype(np.int64)}


def learning_record(run_dir: str | os.PathLike, member: int, q0: int, steps: int
                    ) -> dict[str, Any]:
    """Member ``member``'s learning curves: ``progress`` (step, successes, n from
    ``progress.csv``; empty lists if the run has none) and ``reward_q0``
    (:func:`q0_reward_bins`, from ``curves.csv`` or a committed ``learning.csv``)."""
    run_dir = Path(run_dir)
    prog: dict[str, list] = {"step": [], "successes": [], "n": []}
    if (run_dir / "progress.csv").exists():
        for r in read_csv_rows(run_dir / "progress.csv"):
            if int(r["member"]) == member:
                for k in prog:
                    prog[k].append(int(r[k]))
    if (run_dir / "curves.csv").exists():
        reward = q0_reward_bins(read_csv_rows(run_dir / "curves.csv"), member, q0, steps)
    else:
        rows = [r for r in read_csv_rows(run_dir / "learning.csv")
                if int(r["member"]) == member]
        reward = {"bin_end": [int(r["bin_end"]) for r in rows],
                  "episodes": [int(r["episodes"]) for r in rows],
                  "normalized_reward": [None if r["normalized_reward"] == "" else
                                        float(r["normalized_reward"]) for r in rows]}
    return {"progress": prog, "reward_q0": reward}
