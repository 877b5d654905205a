"""PNG figures in the style of the paper's Figs. 2–5 (matplotlib, Agg backend).

* :func:`plot_trajectories` — closed-loop traces over the workspace: every region drawn and
  named, the start marked, one colour per run (method) — Figs. 2a–5a;
* :func:`plot_curves` — normalised reward (return / episode length, see
  :mod:`ltlcert.rl.train`) against training steps, mean over seeds with a ±1 standard
  deviation band across seeds (within a bin when there is a single seed) — Figs. 2b–5b.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ltlcert.outputs import atomic_file

__all__ = ["plot_trajectories", "plot_curves", "plot_diagnostics", "binned_curve",
           "save_png"]

_COLOURS = ("black", "red", "tab:blue", "tab:green", "tab:orange", "tab:purple")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, path: str | os.PathLike, dpi: int = 120, bbox_inches: str | None = "tight"
             ) -> Path:
    """Atomic PNG write (temporary file in the same directory, then os.replace), so that a
    kill never leaves half a figure; shared by the reproduction's figures."""
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches=bbox_inches)
    return Path(path)


def plot_trajectories(workspace, traces: Mapping[str, np.ndarray], path: str | os.PathLike,
                      title: str = "") -> Path:
    """Draw traces over the workspace.

    Parameters
    ----------
    workspace : Workspace (bounds and named boxes).
    traces : label → (T, 2+) array of (x, y, …) along one trace, or (K, T, 2+) for several.
    path : output PNG.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    b = workspace.bounds
    for name, box in workspace.regions.items():
        ax.add_patch(plt.Rectangle((box.xmin, box.ymin), box.xmax - box.xmin,
                                   box.ymax - box.ymin, color="tab:blue", alpha=0.35))
        ax.text((box.xmin + box.xmax) / 2, (box.ymin + box.ymax) / 2, name, ha="center",
                va="center", fontsize=12)
    for i, (label, tr) in enumerate(traces.items()):
        tr = np.asarray(tr)
        tr = tr[None] if tr.ndim == 2 else tr
        c = _COLOURS[i % len(_COLOURS)]
        for j, one in enumerate(tr):
            ax.plot(one[:, 0], one[:, 1], color=c, lw=1.2, label=label if j == 0 else None)
            ax.plot(one[0, 0], one[0, 1], "o", color=c, ms=6)
    ax.plot([], [], "o", color="gray", label="start")
    ax.set_xlim(b.xmin, b.xmax)
    ax.set_ylim(b.ymin, b.ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(loc="lower right", fontsize=8)
    if title:
        ax.set_title(title)
    out = save_png(fig, path)
    plt.close(fig)
    return out


def binned_curve(steps: np.ndarray, values: np.ndarray, members: np.ndarray, n_bins: int,
                 max_step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin episodes by their end step; mean and spread over members per bin.

    Returns centres (n_bins,), mean (n_bins,), std (n_bins,) (NaN where a bin is empty).
    The spread is the standard deviation across members' bin means, or within the bin for a
    single member.
    """
    edges = np.linspace(0, max_step, n_bins + 1)
    b = np.clip(np.searchsorted(edges, steps, side="right") - 1, 0, n_bins - 1)
    ids = np.unique(members)
    per = np.full((len(ids), n_bins), np.nan)
    for j, m in enumerate(ids):
        sel = members == m
        sums = np.bincount(b[sel], values[sel], n_bins)
        cnt = np.bincount(b[sel], minlength=n_bins)
        per[j] = np.where(cnt > 0, sums / np.maximum(cnt, 1), np.nan)
    with warnings.catch_warnings():   # empty bins give NaN on purpose
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(per, axis=0)
        if len(ids) > 1:
            std = np.nanstd(per, axis=0)
        else:
            cnt = np.maximum(np.bincount(b, minlength=n_bins), 1)
            sq = np.bincount(b, values ** 2, n_bins) / cnt
            std = np.sqrt(np.maximum(sq - mean ** 2, 0))
    return (edges[:-1] + edges[1:]) / 2, mean, std


def plot_curves(curves: Mapping[str, Sequence[Mapping[str, float]]], path: str | os.PathLike,
                n_bins: int = 50, title: str = "") -> Path:
    """Normalised reward against training steps, one curve and band per label (method).

    ``curves`` maps a label to rows of ``curves.csv`` (dicts with ``step``, ``member``,
    ``normalized_reward``).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    colours = ("tab:blue", "red", "black", "tab:green")
    for i, (label, rows) in enumerate(curves.items()):
        if not rows:
            continue
        steps = np.array([float(r["step"]) for r in rows])
        vals = np.array([float(r["normalized_reward"]) for r in rows])
        mem = np.array([int(r["member"]) for r in rows])
        x, m, s = binned_curve(steps, vals, mem, n_bins, int(steps.max()))
        c = colours[i % len(colours)]
        ax.plot(x, m, color=c, label=label)
        ax.fill_between(x, m - s, m + s, color=c, alpha=0.2)
    ax.set_xlabel("training steps")
    ax.set_ylabel("normalised reward (return / episode length)")
    ax.legend()
    if title:
        ax.set_title(title)
    out = save_png(fig, path)
    plt.close(fig)
    return out


#: Panels of :func:`plot_diagnostics`: (column of diagnostics.csv, axis label, log scale).
_DIAGNOSTIC_PANELS = (("critic_loss", "critic loss (mean squared TD error)", True),
                      ("actor_loss", "actor loss (−mean Q(s, π(s)))", False),
                      ("q", "mean Q(s, a) of the minibatch", False),
                      ("critic_grad_norm", "critic gradient norm", True),
                      ("actor_grad_norm", "actor gradient norm", True),
                      ("noise_rms", "exploration noise (RMS)", False))


def plot_diagnostics(diagnostics: Mapping[str, Sequence[Mapping[str, str]]],
                     path: str | os.PathLike, title: str = "") -> Path:
    """The training statistics of ``diagnostics.csv`` against steps: one line per label and
    member (seed), one panel per statistic — what a failed seed is diagnosed from (a critic
    loss that explodes, Q-values that drift, a gradient that vanishes)."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    colours = ("tab:blue", "red", "black", "tab:green")
    for i, (label, rows) in enumerate(diagnostics.items()):
        members = sorted({int(r["member"]) for r in rows})
        for k in members:
            mine = [r for r in rows if int(r["member"]) == k]
            x = np.array([float(r["step"]) for r in mine])
            for ax, (col, _, _) in zip(axes.flat, _DIAGNOSTIC_PANELS):
                ax.plot(x, [float(r[col]) for r in mine], color=colours[i % len(colours)],
                        lw=0.8, alpha=0.8,
                        label=f"{label}, seed {mine[0]['seed']}" if mine else None)
    for ax, (_, name, log) in zip(axes.flat, _DIAGNOSTIC_PANELS):
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("training steps", fontsize=8)
        if log:
            ax.set_yscale("log")
    if axes.flat[0].get_legend_handles_labels()[0]:
        axes.flat[0].legend(fontsize=6)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = save_png(fig, path)
    plt.close(fig)
    return out
