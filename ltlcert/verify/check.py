"""The standalone check of a region certificate (``ltlcert check-certificate``, issue 27
item 2): re-verify every certified set of ``certify.json`` without the search that found it,
and simulate sampled states inside the sets.

A region certificate lists sets (box lo/hi, product state s = (q, V), k). Its claim: from
every car state of the box in s, the closed loop enters the accepting sink within k steps,
k ≤ H − 1 (so the evaluation's success criterion holds). The check of one set:

1. the record is well formed (:func:`read_sets`: a box inside X, a state that is neither
   trap nor sink with V full, an integer 1 ≤ k ≤ H − 1), else :class:`CertificateError`;
2. the box is propagated again as zonotopes
   (:func:`~ltlcert.verify.regions.propagate`, its splitting rule from the certificate's
   settings), with *this file's* sets as the only reusable ones: a piece at step j ≥ 1 in
   state s' is done when its hull lies in the union of the file's sets at s' (an exact test
   with comparisons only, :func:`boxes_cover`) whose largest bound k' has j + k' ≤ k;
   a piece in the sink is done at j + 1 ≤ k.

Since j ≥ 1, every set used by a proof has a smaller bound than the set proved, so the
proofs are well founded by induction on k in whatever order the file lists them: nothing of
the search (its order, its tiling, its simulations) is trusted. A set that fails makes the
certificate *rejected*: the sets that used it are not re-checked without it, so a rejected
certificate is to be thrown away whole.

3. ``samples`` states are drawn uniformly in the sets (as evenly as possible per set) and
   simulated from their (q, V full): each must enter the sink within its set's k.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np

from ltlcert.errors import LtlcertError

__all__ = ["CertificateError", "read_sets", "boxes_cover", "BoxUnion", "check_sets",
           "sample_sets", "check_certificate_file", "policy_digest"]


class CertificateError(LtlcertError, ValueError):
    """A certificate file that is not well formed (names the field and the set)."""


def policy_digest(path) -> str:
    """sha256 of the policy file a certificate is about."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_sets(records, tables, bounds, horizon: int) -> dict[str, np.ndarray]:
    """The sets of a certificate as arrays (lo, hi (M, 3), state, k (M,)), each record
    checked (module docstring, item 1)."""
    if not isinstance(records, list):
        raise CertificateError("regions.sets must be a list of sets")
    xmin, xmax, ymin, ymax = bounds
    full = int(tables.v_of.max())
    lo, hi, state, k = [], [], [], []
    for i, r in enumerate(records):
        where = f"regions.sets[{i}]"
        if not isinstance(r, dict) or not {"lo", "hi", "state", "q", "v", "steps"} <= set(r):
            raise CertificateError(f"{where} must have lo, hi, state, q, v and steps")
        try:
            a, b = np.asarray(r["lo"], dtype=float), np.asarray(r["hi"], dtype=float)
        except (TypeError, ValueError):
            raise CertificateError(f"{where}: lo and hi must be lists of 3 numbers") from None
        if a.shape != (3,) or b.shape != (3,) or not (np.isfinite(a).all() and
                                                      np.isfinite(b).all()):
            raise CertificateError(f"{where}: lo and hi must be lists of 3 finite numbers")
        if (a > b).any():
            raise CertificateError(f"{where}: lo > hi in dimension {int(np.argmax(a > b))}")
        if (a[0] < xmin or b[0] > xmax or a[1] < ymin or b[1] > ymax or a[2] < -np.pi
                or b[2] > np.pi):
            raise CertificateError(f"{where}: the box leaves the workspace × [−π, π]")
        s, steps = r["state"], r["steps"]
        if not (isinstance(s, int) and 0 <= s < tables.n_s):
            raise CertificateError(f"{where}: state must be a product state 0..{tables.n_s - 1}")
        if tables.trap[s] or tables.sink[s] or int(tables.v_of[s]) != full:
            raise CertificateError(f"{where}: state {s} is a trap, the sink or has V not full")
        if r["q"] != int(tables.q_of[s]) or r["v"] != int(tables.v_of[s]):
            raise CertificateError(f"{where}: q and v do not match state {s}")
        if not (isinstance(steps, int) and 1 <= steps <= horizon - 1):
            raise CertificateError(f"{where}: steps must be an integer in 1..{horizon - 1}")
        lo.append(a)
        hi.append(b)
        state.append(s)
        k.append(steps)
    return {"lo": np.reshape(lo, (-1, 3)), "hi": np.reshape(hi, (-1, 3)),
            "state": np.asarray(state, dtype=np.int64), "k": np.asarray(k, dtype=float)}


def boxes_cover(hlo: np.ndarray, hhi: np.ndarray, blo: np.ndarray, bhi: np.ndarray) -> bool:
    """Whether the closed box [hlo, hhi] (3,) lies in the union of the closed boxes
    [blo, bhi] (M, 3). Exact: the box is cut at every face of the boxes inside it; each
    piece (a product of closed intervals between consecutive cuts) must lie in one box,
    which is decided by comparisons alone."""
    if not len(blo):
        return False
    clo, chi = np.maximum(blo, hlo), np.minimum(bhi, hhi)
    meet = (clo <= chi).all(axis=1)
    if not meet.any():
        return False
    blo, bhi, clo, chi = blo[meet], bhi[meet], clo[meet], chi[meet]
    axes = []
    for d in range(3):
        if hlo[d] == hhi[d]:
            axes.append((np.array([hlo[d]]), np.array([hhi[d]])))
            continue
        cuts = np.unique(np.concatenate([[hlo[d], hhi[d]], clo[:, d], chi[:, d]]))
        axes.append((cuts[:-1], cuts[1:]))
    ix, iy, it = np.meshgrid(*(np.arange(len(a[0])) for a in axes), indexing="ij")
    plo = np.stack([axes[d][0][i.ravel()] for d, i in enumerate((ix, iy, it))], axis=1)
    phi = np.stack([axes[d][1][i.ravel()] for d, i in enumerate((ix, iy, it))], axis=1)
    inside = ((blo[None] <= plo[:, None]) & (phi[:, None] <= bhi[None])).all(axis=2)
    return bool(inside.any(axis=1).all())


class BoxUnion:
    """The ``cover`` of :func:`~ltlcert.verify.regions.propagate` over a list of sets: a
    hull (clipped to the workspace, whose walls the env clips to; θ taken modulo 2π) is held
    at state s when it lies in the union of the sets at s (:func:`boxes_cover`); its bound
    is the largest k of the sets it meets. Sets are bucketed on a grid of their median
    size, with copies shifted by ±2π in θ."""

    def __init__(self, sets: dict[str, np.ndarray], bounds):
        lo, hi, st, k = sets["lo"], sets["hi"], sets["state"], sets["k"]
        shift = np.array([0.0, 0.0, 2 * np.pi])
        self.lo = np.concatenate([lo, lo + shift, lo - shift])
        self.hi = np.concatenate([hi, hi + shift, hi - shift])
        self.state, self.k = np.tile(st, 3), np.tile(k, 3)
        self.bounds = bounds
        self.cell = (np.median(hi - lo, axis=0) if len(lo) else np.ones(3)).clip(min=1e-3)
        self.origin = np.array([bounds[0], bounds[2], -3 * np.pi])
        self.buckets: dict[tuple, list[int]] = {}
        a = np.floor((self.lo - self.origin) / self.cell).astype(np.int64)
        b = np.floor((self.hi - self.origin) / self.cell).astype(np.int64)
        for i in range(len(self.lo)):
            for key in np.ndindex(*(b[i] - a[i] + 1)):
                self.buckets.setdefault((int(self.state[i]), *(a[i] + key)), []).append(i)

    def __call__(self, hlo: np.ndarray, hhi: np.ndarray, state: np.ndarray) -> np.ndarray:
        xmin, xmax, ymin, ymax = self.bounds
        out = np.full(len(hlo), np.inf)
        for n in range(len(hlo)):
            lo, hi = hlo[n].copy(), hhi[n].copy()
            if hi[2] - lo[2] >= 2 * np.pi:
                continue
            lo[:2] = np.maximum(lo[:2], [xmin, ymin])
            hi[:2] = np.minimum(hi[:2], [xmax, ymax])
            turn = 2 * np.pi * np.round(0.5 * (lo[2] + hi[2]) / (2 * np.pi))
            lo[2], hi[2] = lo[2] - turn, hi[2] - turn
            a = np.floor((lo - self.origin) / self.cell).astype(np.int64)
            b = np.floor((hi - self.origin) / self.cell).astype(np.int64)
            if np.prod(b - a + 1) > 512:
                continue
            ids = sorted({i for key in np.ndindex(*(b - a + 1))
                          for i in self.buckets.get((int(state[n]), *(a + key)), ())})
            if not ids:
                continue
            ids = np.asarray(ids)
            meet = ((self.lo[ids] <= hi) & (self.hi[ids] >= lo)).all(axis=1)
            ids = ids[meet]
            if len(ids) and boxes_cover(lo, hi, self.lo[ids], self.hi[ids]):
                out[n] = self.k[ids].max()
        return out


def check_sets(controller, task, sets: dict[str, np.ndarray], settings: dict, *,
               deadline: float = np.inf, batch: int = 200) -> np.ndarray:
    """(M,) reason index (:data:`~ltlcert.verify.regions.REASONS`; 0: proved) of every set,
    re-propagated with the certificate's own sets as the only reusable ones."""
    from ltlcert.verify.abstraction import AutomatonTables
    from ltlcert.verify.regions import propagate

    tables = AutomatonTables.from_task(task)
    bounds = task.workspace.bounds.as_tuple()
    cover = BoxUnion(sets, bounds)
    keys = ("order", "split_width", "max_unstable", "max_pieces", "max_steps", "max_extent")
    missing = [k for k in keys if k not in settings]
    if missing:
        raise CertificateError(f"settings lacks {', '.join(missing)}: not a region certificate")
    dyn = {k: settings[k] for k in keys}
    out = np.zeros(len(sets["k"]), dtype=np.int64)
    for a in range(0, len(out), batch):
        b = slice(a, a + batch)
        res = propagate(controller.net, controller.n_q, controller.m, tables, sets["lo"][b],
                        sets["hi"][b], sets["state"][b], sets["k"][b], cover, dt=task.dt,
                        integrator=task.integrator, bounds=bounds, deadline=deadline, **dyn)
        out[b] = np.where(res.proved & (res.steps <= sets["k"][b]), 0,
                          np.maximum(res.reason, 1))
    return out


def sample_sets(controller, task, sets: dict[str, np.ndarray], horizon: int, samples: int,
                seed: int = 0, deadline: float = np.inf, chunk: int = 20000) -> dict:
    """Simulate ``samples`` states drawn uniformly in the sets (round robin over the sets),
    each from its set's (q, V full); a state that does not enter the sink within its set's k
    is a violation. Stops at ``deadline`` (the states still open then are not counted);
    returns the counts and the first violations."""
    from ltlcert.verify.regions import time_to_accept

    m = len(sets["k"])
    rng = np.random.default_rng(seed)
    tables_q = _q_of(task)
    done, decided, bad, first = 0, 0, 0, []
    if not m:
        return {"samples": 0, "violations": 0, "first_violations": []}
    while done < samples and time.perf_counter() < deadline:
        n = min(chunk, samples - done)
        idx = (np.arange(done, done + n)) % m
        pts = rng.uniform(sets["lo"][idx], sets["hi"][idx])
        t = time_to_accept(controller, task, pts, tables_q[sets["state"][idx]], horizon,
                           deadline)
        fail = np.flatnonzero(t > sets["k"][idx])      # NaN (cut by the deadline): no verdict
        bad += len(fail)
        first += [{"set": int(idx[i]), "state": pts[i].tolist(), "steps": float(t[i])}
                  for i in fail[:max(0, 5 - len(first))]]
        decided += int((~np.isnan(t)).sum())
        done += n
    return {"samples": int(decided), "violations": int(bad), "first_violations": first}


def _q_of(task) -> np.ndarray:
    from ltlcert.verify.abstraction import AutomatonTables

    return AutomatonTables.from_task(task).q_of


def check_certificate_file(path, *, run=None, samples: int = 100_000, seed: int = 0,
                           budget: float = np.inf) -> dict:
    """Load ``certify.json`` and its policy (``run``, default the file's own), check every
    set and simulate ``samples`` states in them (module docstring). Returns the result;
    raises :class:`CertificateError` when the file is not a region certificate."""
    import json

    import torch

    from ltlcert.config import build_task, config_from_dict
    from ltlcert.rl.train import load_agent
    from ltlcert.verify.controllers import PolicyController
    from ltlcert.verify.regions import REASONS

    t0 = time.perf_counter()
    deadline = t0 + budget
    torch.set_num_threads(1)
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CertificateError(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CertificateError(f"{path}: not JSON ({err})") from None
    if not isinstance(data, dict) or data.get("schema") != "ltlcert.certificate/1":
        raise CertificateError(f"{path}: not an ltlcert.certificate/1 file")
    reg = data.get("regions")
    if not isinstance(reg, dict) or "sets" not in reg:
        raise CertificateError(f"{path}: no regions.sets: not a region certificate "
                               "(certify --engine regions writes them)")
    src = Path(run if run is not None else data.get("run", ""))
    agent, meta = load_agent(src)
    policy = src / "policy.npz" if src.is_dir() else src
    want = reg.get("policy_sha256")
    if want is not None and policy.is_file() and policy_digest(policy) != want:
        raise CertificateError(f"{policy}: its sha256 differs from the certificate's "
                               "policy_sha256 (another policy)")
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    settings = data.get("settings", {})
    horizon = settings.get("horizon")
    if not isinstance(horizon, int) or horizon < 2:
        raise CertificateError("settings.horizon must be an integer ≥ 2")
    ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                            member=int(data.get("member", 0)),
                            arithmetic=str(data.get("arithmetic", "float32")))
    from ltlcert.verify.abstraction import AutomatonTables

    tables = AutomatonTables.from_task(task)
    sets = read_sets(reg["sets"], tables, task.workspace.bounds.as_tuple(), horizon)
    reasons = check_sets(ctrl, task, sets, settings, deadline=deadline)
    rejected = np.flatnonzero(reasons != 0)
    sim = sample_sets(ctrl, task, sets, horizon, samples, seed, deadline)
    return {"file": str(path), "sets": int(len(reasons)), "verified": int((reasons == 0).sum()),
            "rejected": [{"set": int(i), "reason": REASONS[int(reasons[i])]}
                         for i in rejected[:20]],
            "n_rejected": int(len(rejected)), **sim,
            "accepted": bool(len(reasons) and not len(rejected) and sim["violations"] == 0
                             and sim["samples"] >= min(samples, 1)),
            "seconds": time.perf_counter() - t0}
