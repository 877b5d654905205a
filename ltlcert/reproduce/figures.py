"""Figures 1–3 of a reproduction (PNG, matplotlib's Agg backend).

1. ``figure1_trajectories.png`` — closed-loop trajectories of every seed from the paper's
   start points (the ``evaluation.starts`` of each config), over the regions;
2. ``figure2_learning_curves.png`` — what can be compared across methods
   (``ltlcert.rl.curves``): the success of the current actor on the 30 states from q_0 at
   the checkpoints of ``progress.csv``, and the normalised reward (return / episode length) of
   the training episodes that start in q_0, binned; mean over seeds with a ±1 std band;
3. ``figure3_success.png`` — success rates with pooled 95% Clopper–Pearson intervals beside
   the paper's numbers and the satisfiable fraction.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any, Container, Mapping, Sequence

import numpy as np

from ltlcert.reproduce.jobs import METHODS, Job
from ltlcert.reproduce.report import finished_evaluations
from ltlcert.reproduce.runner import load_result
from ltlcert.rl.plot import save_png

__all__ = ["write_figures", "draw_trajectories"]

COLOURS = {"fixed": "tab:orange", "uniform": "tab:blue"}


def _evals(finished: Mapping[tuple[str, str], list[Job]], work: Path, stem: str,
           method: str) -> list[dict[str, Any]]:
    return [load_result(work, j.id) for j in finished.get((stem, method), [])]


def _draw_regions(ax, cfg_data: Mapping[str, Any]) -> None:
    from matplotlib.patches import Rectangle

    b = cfg_data["workspace"]["bounds"]
    for name, (x0, x1, y0, y1) in cfg_data["workspace"]["regions"].items():
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.85", ec="0.4"))
        ax.text((x0 + x1) / 2, (y0 + y1) / 2, name, ha="center", va="center")
    ax.set_xlim(b[0], b[1])
    ax.set_ylim(b[2], b[3])
    ax.set_aspect("equal")


def _progress_curve(learning: list[dict[str, Any]]):
    """(steps, (seeds, points) success rates) at the checkpoints all seeds share."""
    rows = [dict(zip(lr["progress"]["step"], np.divide(lr["progress"]["successes"],
                                                       lr["progress"]["n"])))
            for lr in learning]
    steps = sorted(set.intersection(*(set(r) for r in rows))) if rows else []
    if not steps:
        return None, None
    return np.array(steps), np.array([[r[t] for t in steps] for r in rows])


def _reward_curve(learning: list[dict[str, Any]]):
    """(bin ends, (seeds, bins) mean normalised reward of q_0 episodes; NaN: none)."""
    if not learning:
        return None, None
    x = np.array(learning[0]["reward_q0"]["bin_end"])
    y = np.array([[np.nan if v is None else v for v in lr["reward_q0"]["normalized_reward"]]
                  for lr in learning if len(lr["reward_q0"]["bin_end"]) == len(x)])
    keep = ~np.all(np.isnan(y), axis=0)
    return (x[keep], y[:, keep]) if keep.any() else (None, None)


def draw_trajectories(configs: Mapping[str, Mapping[str, Any]],
                      traces: Mapping[tuple[str, str], Sequence[Mapping[str, Any]]],
                      path: Path, suffix: str = "") -> Path:
    """Figure 1: a row per config (``configs``: stem → config data), a column per method, the
    traces (dicts with ``xy`` (T, 2) and ``success``) of ``traces[stem, method]`` over the
    regions, the paper's start points starred."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(configs), 2, figsize=(8, 4 * len(configs)), squeeze=False)
    for r, (stem, cfg) in enumerate(configs.items()):
        for c, method in enumerate(METHODS):
            ax = axes[r, c]
            _draw_regions(ax, cfg)
            for tr in traces.get((stem, method), []):
                xy = np.asarray(tr["xy"])
                ax.plot(xy[:, 0], xy[:, 1], color=COLOURS[method], alpha=0.8, lw=1,
                        ls="-" if tr["success"] else ":")
            for s in cfg["evaluation"]["starts"]:
                ax.plot(s[0], s[1], "k*", ms=10)
            ax.set_title(f"{stem} — {method}", fontsize=9)
    fig.suptitle("Trajectories from the paper's start points (dotted: not satisfied)"
                 + suffix, fontsize=10)
    fig.tight_layout()
    save_png(fig, path, dpi=80, bbox_inches=None)
    plt.close(fig)
    return Path(path)


def _stem_config(jobs: Sequence[Job], stem: str) -> Mapping[str, Any]:
    return next(j.params["config"] for j in jobs if j.id == f"satisfiable/{stem}")


def write_figures(jobs: Sequence[Job], work: Path, out: Path, summary: Mapping[str, Any],
                  done: Container[str], label: str | None = None) -> list[Path]:
    """Write the three PNGs into ``out`` from the finished jobs (ids in ``done``); returns
    their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stems = list(summary)
    finished = finished_evaluations(jobs, done)
    paths = []
    suffix = "\n" + "\n".join(textwrap.wrap(label, 70)) if label else ""

    traces = {(stem, method): [tr for res in _evals(finished, work, stem, method)
                               for tr in res.get("trajectories", [])]
              for stem in stems for method in METHODS}
    paths.append(draw_trajectories({stem: _stem_config(jobs, stem) for stem in stems}, traces,
                                   out / "figure1_trajectories.png", suffix))

    fig, axes = plt.subplots(2, len(stems), figsize=(max(4.5 * len(stems), 8), 7.5),
                             squeeze=False)
    for c, stem in enumerate(stems):
        for method in METHODS:
            learning = [r["learning"] for r in _evals(finished, work, stem, method)
                        if "learning" in r]
            n = f"{method} ({len(learning)} seed{'s' if len(learning) != 1 else ''})"
            for ax, (x, y) in zip(axes[:, c], (_progress_curve(learning),
                                               _reward_curve(learning))):
                if x is None:
                    continue
                m, sd = np.nanmean(y, axis=0), np.nanstd(y, axis=0)
                ax.plot(x, m, color=COLOURS[method], marker=".", label=n)
                ax.fill_between(x, m - sd, m + sd, color=COLOURS[method], alpha=0.25)
        axes[0, c].set_title(stem, fontsize=9)
        axes[0, c].set_ylabel("success from q₀ (30 states)")
        axes[0, c].set_ylim(-0.05, 1.05)
        axes[1, c].set_ylabel("normalised reward, episodes from q₀")
        axes[1, c].set_xlabel("training steps")
        for ax in axes[:, c]:
            if ax.get_legend_handles_labels()[0]:     # a config with no curve has no legend
                ax.legend(fontsize=7)
    fig.suptitle("Learning, mean ± std over seeds: success of the current actor from q₀, and "
                 "the normalised reward of the training episodes that start in q₀" + suffix,
                 fontsize=9)
    fig.tight_layout()
    paths.append(out / "figure2_learning_curves.png")
    save_png(fig, paths[-1], dpi=80, bbox_inches=None)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(max(2.2 * len(stems) + 2, 8), 4))
    x = np.arange(len(stems))
    for k, method in enumerate(METHODS):
        es = [summary[s][method] for s in stems]
        mean = np.array([e.get("success_mean", np.nan) if e["seeds"] else np.nan for e in es])
        ci = np.array([e.get("success_ci_pooled", [np.nan, np.nan]) for e in es])
        pos = x + (k - 0.5) * 0.35
        ax.bar(pos, mean, 0.35, color=COLOURS[method], label=method,
               yerr=np.abs(np.stack([mean - ci[:, 0], ci[:, 1] - mean])), capsize=3)
        paper = [e.get("paper_success") for e in es]
        ax.plot(pos, [np.nan if p is None else p for p in paper], "kx", ms=8,
                label="paper" if k == 0 else None)
    sat = [summary[s]["uniform"].get("satisfiable_fraction", np.nan) for s in stems]
    ax.plot(x, sat, "g_", ms=30, mew=2, label="satisfiable fraction")
    ax.set_xticks(x, stems, fontsize=8)
    ax.set_ylim(0, 1.2)
    ax.set_ylabel("success rate (30 states)")
    ax.legend(fontsize=7, ncol=4, loc="upper center")
    ax.set_title("Success with pooled 95% Clopper–Pearson intervals" + suffix, fontsize=9)
    fig.tight_layout()
    paths.append(out / "figure3_success.png")
    save_png(fig, paths[-1], dpi=80, bbox_inches=None)
    plt.close(fig)
    return paths
