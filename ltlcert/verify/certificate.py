"""Certifying a controller end to end: the simulation check, JSON and heat maps.

:func:`check_starts` runs the controller from every start of the evaluation sets and raises
:class:`~ltlcert.errors.SoundnessError` if a start the certificate covers does not succeed —
that would be a bug in the bounds, never a statistic. :func:`certificate_summary` is the
JSON-ready result (settings, coverage overall and per heading, the start sets, the refinement
history, versions and commit); :func:`plot_certificate` draws the heat maps;
:func:`finish_certificate` does all three after a certification, with the local gain, and
writes ``certify.json`` and ``certify.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ltlcert.errors import SoundnessError
from ltlcert.verify.controllers import simulate
from ltlcert.verify.refine import Certificate

__all__ = ["evaluation_sets", "check_starts", "certificate_summary", "plot_certificate",
           "finish_certificate", "figure_seconds"]


def evaluation_sets(cfg, task, n_tight: int = 1000) -> dict[str, np.ndarray]:
    """The start sets every certificate is checked on, as ``ltlcert reproduce`` evaluates:
    the config's n_initial states with its evaluation seed, and ``n_tight`` with seed + 1."""
    from ltlcert.envs import initial_states

    seed, n = int(cfg.evaluation.seed), int(cfg.evaluation.n_initial)
    return {f"eval{n}": initial_states(task.workspace, n, seed),
            f"eval{n_tight}": initial_states(task.workspace, n_tight, seed + 1)}


def check_starts(cert: Certificate, controller, task, sets: dict[str, np.ndarray],
                 horizon: int, success: dict[str, np.ndarray] | None = None
                 ) -> dict[str, dict]:
    """Simulate every start of every set (or take ``success[name]``, simulated before the
    search); raise SoundnessError if a certified one fails.

    Returns, per set: ``certified`` (n,) bool, ``success`` (n,) bool and the counts.
    """
    out = {}
    given = success
    for name, states in sets.items():
        states = np.asarray(states, dtype=float)
        covered = cert.covers(states)
        success = (simulate(controller, task, states, horizon) if given is None
                   else np.asarray(given[name], dtype=bool))
        bad = np.flatnonzero(covered & ~success)
        if len(bad):
            raise SoundnessError(
                f"{len(bad)} certified start(s) of the set {name!r} fail in simulation, e.g. "
                f"start {bad[0]} = {states[bad[0]].tolist()}: the certificate is unsound (a bug "
                "in ltlcert.verify's bounds or abstraction, not a statistic); please report it")
        n_ok = int(success.sum())
        out[name] = {"n": len(states), "success": n_ok, "certified": int(covered.sum()),
                     "certified_of_success": (int((covered & success).sum()) / n_ok
                                              if n_ok else None),
                     "certified_mask": covered, "success_mask": success}
    return out


def certificate_summary(cert: Certificate, starts: dict[str, dict], extra: dict | None = None
                        ) -> dict:
    """The JSON-ready result (masks of the start sets left out)."""
    from ltlcert.outputs import run_metadata

    cov = cert.coverage()
    return {**(extra or {}), "settings": cert.settings, "coverage": cov,
            "leaves": cert.partition.n_leaves, "history": cert.history,
            "starts": {k: {**{f: v for f, v in row.items() if not f.endswith("_mask")},
                           "certified_indices": np.flatnonzero(row["certified_mask"]).tolist(),
                           "failing_indices": np.flatnonzero(~row["success_mask"]).tolist()}
                       for k, row in starts.items()},
            "metadata": run_metadata()}


def finish_certificate(cert: Certificate, controller, task, sets: dict[str, np.ndarray],
                       horizon: int, dest, extra: dict | None = None,
                       success: dict[str, np.ndarray] | None = None,
                       gain: dict | None = None) -> dict:
    """What follows every certification: simulate every start (:func:`check_starts`, which
    raises on a soundness bug), summarise, add the controller's local gain along the first
    set's trajectories (:func:`~ltlcert.verify.steepness.local_gain`), and write
    ``dest/certify.json`` (schema ``ltlcert.certificate/1``) and ``dest/certify.png``.
    ``success`` and ``gain``: the simulations and the local gain, done before the search
    (``ltlcert certify`` does, so that its budget covers them). Returns the summary, with the
    paths of both files added ("json", "figure"; not in the file)."""
    from ltlcert.outputs import atomic_write_json, with_schema
    from ltlcert.verify.steepness import local_gain

    starts = check_starts(cert, controller, task, sets, horizon, success)
    res = with_schema("certificate", certificate_summary(cert, starts, extra))
    first = next(iter(sets))
    res["local_gain"] = gain if gain is not None else {
        "set": first, **local_gain(controller, task, sets[first], horizon)}
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    res["json"] = str(atomic_write_json(dest / "certify.json", res, indent=1))
    res["figure"] = str(plot_certificate(cert, task, starts, sets, dest / "certify.png"))
    return res


def plot_certificate(cert: Certificate, task, starts: dict[str, dict], sets: dict, path,
                     headings=(0.0, 0.5 * np.pi, np.pi, -0.5 * np.pi)) -> Path:
    """Heat maps of the initial automaton state: one panel per heading (leaves containing
    it: certified / unknown / failing in simulation at the centre) and one of the largest
    start set (certified / succeeds only in simulation / fails)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    from ltlcert.outputs import atomic_file

    p, col = cert.partition, cert._column(None)
    status = np.where(cert.certified[:, col], 2, np.where(cert.refuted[:, col], 0, 1))
    colours = np.array(["#d62728", "#cccccc", "#2ca02c"])
    fig, axes = plt.subplots(1, len(headings) + 1, figsize=(4 * (len(headings) + 1), 4.2))
    xmin, xmax, ymin, ymax = p.bounds
    cmap = ListedColormap(colours)
    for ax, th in zip(axes, headings):
        t = th if th < np.pi else th - 2 * np.pi
        sel = np.flatnonzero((p.lo[:, 2] <= t) & (p.hi[:, 2] >= t))
        ax.imshow(_raster(p, sel, status), cmap=cmap, vmin=0, vmax=2, origin="lower",
                  extent=(xmin, xmax, ymin, ymax), interpolation="nearest")
        ax.set_title(f"θ = {th / np.pi:+.2f}π")
    big = max(sets, key=lambda k: len(sets[k]))
    st, row = np.asarray(sets[big]), starts[big]
    kind = np.where(row["certified_mask"], 2, np.where(row["success_mask"], 1, 0))
    axes[-1].scatter(st[:, 0], st[:, 1], s=6, c=colours[kind])
    axes[-1].set_title(f"{big}: {int(row['certified'])} certified, "
                       f"{int(row['success'])} succeed")
    for ax in axes:
        for name, r in task.workspace.regions.items():
            ax.add_patch(Rectangle((r.xmin, r.ymin), r.xmax - r.xmin, r.ymax - r.ymin,
                                   fill=False, lw=1.2, ec="k"))
            ax.text(r.xmin + 0.05, r.ymax - 0.35, name)
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal")
    fig.suptitle("certified (green) / unknown (grey) / failing in simulation (red), q₀, V full")
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return Path(path)


#: Pixels per side of a heat map: its cost no longer grows with the leaves (tens of
#: thousands of patches took seconds a panel, past the budget's figure reserve).
RASTER = 440


def _raster(p, sel: np.ndarray, status: np.ndarray, n: int = RASTER) -> np.ndarray:
    """(n, n) masked image (rows y, columns x) of the leaves ``sel`` coloured by ``status``
    (2 certified, 1 unknown, 0 failing); a leaf narrower than a pixel still colours the pixel
    holding its lower corner."""
    xmin, xmax, ymin, ymax = p.bounds
    fx, fy = n / (xmax - xmin), n / (ymax - ymin)
    x0 = np.clip(np.floor((p.lo[sel, 0] - xmin) * fx), 0, n - 1).astype(int)
    y0 = np.clip(np.floor((p.lo[sel, 1] - ymin) * fy), 0, n - 1).astype(int)
    x1 = np.maximum(np.round((p.hi[sel, 0] - xmin) * fx).astype(int), x0 + 1)
    y1 = np.maximum(np.round((p.hi[sel, 1] - ymin) * fy).astype(int), y0 + 1)
    img = np.full((n, n), -1)
    # certified leaves first, so that where leaves meet at a pixel the worse one shows: a
    # pixel is green only if every leaf drawn on it is certified
    for i in np.argsort(-status[sel], kind="stable"):
        img[y0[i]:y1[i], x0[i]:x1[i]] = status[sel[i]]
    return np.ma.masked_less(img, 0)


def figure_seconds() -> float:
    """Seconds this process takes now to draw and save a one-panel figure of 400 patches
    (in memory): the unit in which ``ltlcert certify`` estimates what its figures will cost
    on a machine whose load it does not know."""
    import io
    import time

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    t = time.perf_counter()
    fig, ax = plt.subplots(figsize=(4, 4))
    ax.add_collection(PatchCollection([Rectangle((i % 20, i // 20), 1, 1) for i in range(400)]))
    ax.set_xlim(0, 20)
    ax.set_ylim(0, 20)
    fig.savefig(io.BytesIO(), format="png", dpi=110)
    plt.close(fig)
    return time.perf_counter() - t
