"""Figures of the audit (matplotlib, Agg backend, written atomically)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ltlcert.outputs import atomic_file

__all__ = ["audit_figure", "save_figure"]


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure atomically (tmp file in the same directory, then replace)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _cell_map(values: np.ndarray, inst, ab, mask: np.ndarray) -> np.ndarray:
    """Mean over headings of per-product-state values at (s, q₀, full), as an (nx, ny) map."""
    g = ab.grid
    s = inst.prod.state_s[mask]
    xy = s // g.nt
    acc = np.bincount(xy, weights=values[mask], minlength=g.nx * g.ny)
    cnt = np.bincount(xy, minlength=g.nx * g.ny)
    with np.errstate(invalid="ignore"):
        return (acc / cnt).reshape(g.nx, g.ny)


def audit_figure(res: dict, inst, ab, path) -> Path:
    """Three panels: failing states over (γ, r_g); Pmax − P_π* and failures at q₀ over (x, y)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gammas, r_gs = res["gammas"], res["r_gs"]
    grid = np.zeros((len(r_gs), len(gammas)))
    for row in res["sweep"]:
        grid[r_gs.index(row["r_g"]), gammas.index(row["gamma"])] = row["fail_all"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    im = ax[0].imshow(grid, cmap="Reds", aspect="auto", origin="lower")
    ax[0].set_xticks(range(len(gammas)), [f"{g:g}" for g in gammas], rotation=45)
    ax[0].set_yticks(range(len(r_gs)), [f"{r:g}" for r in r_gs])
    for (i, j), v in np.ndenumerate(grid):
        ax[0].text(j, i, f"{int(v)}", ha="center", va="center", fontsize=8)
    ax[0].set_xlabel("γ"), ax[0].set_ylabel("r_g")
    ax[0].set_title(f"{res['name']}: states with Pmax>0, P_π*=0\n(of {res['satisfiable']})")
    fig.colorbar(im, ax=ax[0])
    maps = res.get("_maps", {})
    init = inst.initial & maps["sat"]
    # show the sweep point of the paper's r_g with the most failures (the largest γ if none)
    r0 = float(res["meta"].get("paper_r_g", r_gs[0]))
    r0 = r0 if r0 in r_gs else r_gs[0]
    rows = [r for r in res["sweep"] if r["r_g"] == r0]
    worst = max(rows, key=lambda r: (r["fail_initial"], r["fail_all"], r["gamma"]))
    key = (r0, worst["gamma"])
    b = ab.grid.bounds
    ext = (b[0], b[1], b[2], b[3])
    if maps.get("gap"):
        gap = _cell_map(maps["gap"][key], inst, ab, init)
        im = ax[1].imshow(gap.T, origin="lower", extent=ext, cmap="viridis", vmin=0, vmax=1)
        fig.colorbar(im, ax=ax[1])
    ax[1].set_title(f"Pmax − P_π* at q₀ (mean over θ)\nr_g={key[0]:g}, γ={key[1]:g}")
    fail = _cell_map(maps["fail"][key].astype(float), inst, ab, init)
    im = ax[2].imshow(fail.T, origin="lower", extent=ext, cmap="Reds", vmin=0, vmax=1)
    fig.colorbar(im, ax=ax[2])
    ax[2].set_title(f"fraction of headings where π* fails at q₀\nr_g={key[0]:g}, γ={key[1]:g}")
    for a, col in zip(ax[1:], ("w", "k")):
        for name, box in inst.meta.get("regions", {}).items():
            a.add_patch(plt.Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2],
                                      fill=False, ec=col, lw=1))
            a.text(box[0], box[3], name, color=col, fontsize=8)
    return save_figure(fig, path)
