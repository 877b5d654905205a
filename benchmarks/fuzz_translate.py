"""Fuzz `translate` for time and memory: every formula must translate or raise
TranslationLimitError within 10 s and 1 GB at the default limits (issue 15, item 1).

    python benchmarks/fuzz_translate.py [--random N] [--seed S] [--timeout T] [--json FILE]

Formulas: Spot's ``randltl`` (2–10 propositions, tree sizes 10–45, every operator, seeded)
and families chosen to be hard for a tableau: n strong-fairness pairs and their negations,
mixed GF/FG conjunctions and disjunctions, response conjunctions, U and X chains, nested
G/F/U. Each formula is translated and written as HOA (what ``ltlcert translate`` does) in
its own forked child under ``RLIMIT_AS`` = 1 GB (so the
memory bound is enforced, not sampled), is killed after ``--timeout`` seconds (default 30,
to see how far past 10 s a slow one goes), and its child's peak RSS comes from ``wait4``.
Prints the slowest formulas, the counts per outcome, and exits 1 if any formula took
longer than 10 s, ran out of memory or raised anything but TranslationLimitError.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ltlcert.automata import to_hoa, translate  # noqa: E402  (imported before forking)
from ltlcert.errors import TranslationLimitError  # noqa: E402

LIMIT_S = 10.0
MEMORY = 1 << 30


def families() -> list[str]:
    out = []
    for n in range(1, 7):
        sf = " & ".join(f"(GF a{i} -> GF b{i})" for i in range(1, n + 1))
        out += [sf, f"!({sf})", " | ".join(f"(GF a{i} -> GF b{i})" for i in range(1, n + 1)),
                " & ".join(f"(FG a{i} | GF b{i})" for i in range(1, n + 1)),
                " | ".join(f"(GF a{i} & FG b{i})" for i in range(1, n + 1)),
                " & ".join(f"G(a{i} -> F b{i})" for i in range(1, n + 1)),
                " & ".join(f"GF a{i}" for i in range(1, n + 1)) + " -> GF c",
                " & ".join(f"(a{i} U b{i})" for i in range(1, n + 1)),
                "F(" + " & F(".join(f"a{i}" for i in range(1, n + 1)) + ")" * n,
                "G(" + " | ".join(f"X" * i + f" a{i}" for i in range(1, n + 1)) + ")",
                " & ".join(f"(GF a{i} <-> GF b{i})" for i in range(1, n + 1)),
                " | ".join(f"(a{i} U (b{i} U G c{i}))" for i in range(1, n + 1))]
    out += ["G(a U (b U (c U (d U e))))", "FG(a U (b U (c U (d U e))))",
            "GF(a & X(b & X(c & X(d & X e))))", "G(F a & F b & F c & F d & F e & F f)",
            "(G F a1 | F G a2) & (G F a3 | F G a4) & (G F a5 | F G a6) & (G F a7 | F G a8)",
            "G(a -> X(b U c)) & G(d -> F(e & X f)) & GF(g | h) & FG(!i | j)"]
    return out


def randltl(n: int, seed: int) -> list[str]:
    import spot

    out = []
    per = max(1, n // 9)
    for k, aps in enumerate(range(2, 11)):
        for size in (10, 20, 30, 45):
            gen = spot.randltl(aps, per // 4 + 1, seed=seed + 100 * k + size,
                               tree_size=size, simplify=0)
            out += [str(f) for f in gen]
    return out[:n]


def run_one(formula: str, timeout: float) -> dict:
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:       # child: the bounds under test
        os.close(r)
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
        t = time.perf_counter()
        try:           # what `ltlcert translate FORMULA` does: translate, write HOA
            aut = translate(formula)
            res = {"outcome": "ok", "states": aut.n_states, "hoa_bytes": len(to_hoa(aut))}
        except TranslationLimitError as err:
            res = {"outcome": "limit", "message": str(err)[:200]}
        except MemoryError:
            res = {"outcome": "memory"}
        except BaseException as err:     # noqa: BLE001 - reported, and fails the run
            res = {"outcome": "error", "message": f"{type(err).__name__}: {err}"[:300]}
        res["time_s"] = time.perf_counter() - t
        os.write(w, json.dumps(res).encode())
        os._exit(0)
    os.close(w)
    start = time.perf_counter()
    while True:
        done, status, usage = os.wait4(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() - start > timeout:
            os.kill(pid, signal.SIGKILL)
            _, status, usage = os.wait4(pid, 0)
            os.close(r)
            return {"outcome": "timeout", "time_s": timeout, "rss_mb": usage.ru_maxrss / 1024}
        time.sleep(0.005)
    data = os.read(r, 1 << 16)
    os.close(r)
    res = json.loads(data) if data else {"outcome": "crash", "time_s": 0.0}
    res["rss_mb"] = usage.ru_maxrss / 1024
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random", type=int, default=600, help="randltl formulas (600)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--json", type=Path, help="write every result here")
    args = ap.parse_args(argv)
    formulas = families() + randltl(args.random, args.seed)
    results = []
    t0 = time.perf_counter()
    for i, f in enumerate(formulas):
        res = run_one(f, args.timeout)
        res["formula"] = f
        results.append(res)
        if res["time_s"] > LIMIT_S or res["outcome"] not in ("ok", "limit"):
            print(f"  !! {res['outcome']} {res['time_s']:.1f}s {f}", flush=True)
    wall = time.perf_counter() - t0
    counts: dict[str, int] = {}
    for res in results:
        counts[res["outcome"]] = counts.get(res["outcome"], 0) + 1
    slow = sorted(results, key=lambda r: -r["time_s"])[:10]
    print(f"{len(results)} formulas in {wall:.0f} s: {counts}")
    print(f"max time {slow[0]['time_s']:.2f} s, max peak RSS "
          f"{max(r['rss_mb'] for r in results):.0f} MB (limit {MEMORY >> 20} MB)")
    for res in slow:
        print(f"  {res['time_s']:6.2f} s {res['rss_mb']:6.0f} MB {res['outcome']:8} "
              f"{res.get('states', '')!s:>5} {res['formula'][:110]}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    bad = [r for r in results if r["time_s"] > LIMIT_S or r["outcome"] not in ("ok", "limit")]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
