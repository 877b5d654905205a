"""`translate` is bounded in time and memory by its limits (issue 15, item 1).

The bounds are checked where they matter, in a child process under ``RLIMIT_AS`` = 1 GB
(address space, so a run that would need more fails with MemoryError instead of
swapping) and a wall-clock bound of 10 s at the default limits. The fuzz harness
``benchmarks/fuzz_translate.py`` runs the same check on ~700 formulas; a sample of its
hard families runs here.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ltlcert.automata import accepts, check_ldba, translate
from ltlcert.errors import TranslationLimitError
from ltlcert.ltl import holds, parse

ROOT = Path(__file__).resolve().parents[2]
FIVE_PAIRS = " & ".join(f"(GF a{i} -> GF b{i})" for i in range(1, 6))
HARD_TABLEAU = "G(X a1 | XX a2 | XXX a3 | XXXX a4 | XXXXX a5 | XXXXXX a6)"
LIMIT_S, MEMORY = 10.0, 1 << 30

_CHILD = """
import json, resource, sys, time
from ltlcert.automata import to_hoa, translate
from ltlcert.errors import TranslationLimitError
resource.setrlimit(resource.RLIMIT_AS, ({mem}, {mem}))   # after the imports: all of it counts
t = time.perf_counter()
try:   # what `ltlcert translate FORMULA` does: translate, then write HOA
    aut = translate(sys.argv[1])
    out = {{"outcome": "ok", "states": aut.n_states, "hoa_bytes": len(to_hoa(aut))}}
except TranslationLimitError as err:
    out = {{"outcome": "limit", "message": str(err)}}
except MemoryError:
    out = {{"outcome": "memory"}}
out["time_s"] = time.perf_counter() - t
out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def run_bounded(formula: str) -> dict:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _CHILD.format(mem=MEMORY), formula],
                          capture_output=True, text=True, timeout=60, cwd=ROOT,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    out["wall_s"] = time.perf_counter() - start
    return out


def test_five_strong_fairness_pairs_translate_within_10_s_and_1_gb():
    out = run_bounded(FIVE_PAIRS)
    assert out["outcome"] == "ok", out            # it translates (it used to need > 6.5 GB)
    assert out["time_s"] < LIMIT_S and out["rss_mb"] < MEMORY >> 20, out
    print(f"\nfive pairs: {out}")


def test_a_tableau_heavy_formula_stops_within_10_s_and_1_gb():
    # Too costly for the tableau at the default budget on a busy 2-core machine: it must
    # either finish or raise TranslationLimitError, in time and memory, never run on.
    out = run_bounded(HARD_TABLEAU)
    assert out["outcome"] in ("ok", "limit"), out
    assert out["time_s"] < LIMIT_S and out["rss_mb"] < MEMORY >> 20, out


def test_the_five_pair_automaton_is_right_on_lassos():
    aut = translate(FIVE_PAIRS)
    check_ldba(aut)
    assert aut.n_states == 34 and aut.n_acc == 5         # 1 Q_N state, 32 Q_D, 1 sink
    f = parse(FIVE_PAIRS)
    aps = aut.aps
    # Letters that set one a_i / b_i each, or all or none: loops that decide each pair.
    letters = [frozenset(), frozenset(aps)] + [frozenset([p]) for p in aps]
    rng = __import__("random").Random(15)
    for _ in range(300):
        prefix = tuple(rng.choice(letters) for _ in range(rng.randint(0, 2)))
        loop = tuple(frozenset(rng.sample(aps, rng.randint(0, len(aps))))
                     for _ in range(rng.randint(1, 4)))
        assert accepts(aut, prefix, loop) == holds(f, prefix, loop), (prefix, loop)


def test_max_work_is_a_deterministic_step_bound():
    with pytest.raises(TranslationLimitError, match=r"max_work=5000 steps"):
        translate(FIVE_PAIRS, max_work=5000)
    with pytest.raises(TranslationLimitError, match=r"max_work must be positive"):
        translate("F a", max_work=0)
    # The same formula and limits give the same outcome (no clock involved).
    for _ in range(2):
        with pytest.raises(TranslationLimitError, match=r"max_work=5000 steps"):
            translate(FIVE_PAIRS, max_work=5000, max_seconds=None)


def test_max_seconds_is_a_wall_clock_backstop():
    start = time.perf_counter()
    with pytest.raises(TranslationLimitError, match=r"took more than max_seconds=0\.2"):
        translate(HARD_TABLEAU, max_work=10**12, max_seconds=0.2)
    assert time.perf_counter() - start < 3.0
    with pytest.raises(TranslationLimitError, match=r"max_seconds must be positive"):
        translate("F a", max_seconds=0)


def test_the_cli_takes_both_budgets(capsys):
    from ltlcert.cli import main

    assert main(["translate", FIVE_PAIRS, "--max-work", "5000"]) == 2
    assert "max_work=5000" in capsys.readouterr().err
    assert main(["translate", HARD_TABLEAU, "--max-seconds", "0.2"]) == 2
    assert "max_seconds=0.2" in capsys.readouterr().err


def _fuzz():
    spec = importlib.util.spec_from_file_location("fuzz_translate",
                                                  ROOT / "benchmarks" / "fuzz_translate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_fuzz_families_sample_stays_within_the_bounds():
    fuzz = _fuzz()
    # Every 5th of the first 48 (n = 1..4, 12 families a size): 10 of the 12 families.
    sample = fuzz.families()[:48:5]
    for f in sample:
        res = fuzz.run_one(f, timeout=LIMIT_S + 5)
        assert res["outcome"] in ("ok", "limit"), (f, res)
        assert res["time_s"] < LIMIT_S and res["rss_mb"] < MEMORY >> 20, (f, res)


@pytest.mark.parametrize("formula", [
    "(a1 U (b1 U G c1)) | (a2 U (b2 U G c2))",       # "or" of nondeterministic parts
    "(GF a & FG b) | (GF c & FG d) | G e",
    "(GF a <-> GF b) & (GF c <-> GF d)",              # "and" of "or"s
    "(FG a | GF b) & G(c -> F d) & FG(a | c)",        # shared propositions
    "!((GF a -> GF b) & (GF c -> GF d) & (GF a -> GF c))",
    # Needs the parts' earlier jumps in the Q_N tuple: with only jumps made at the same
    # time (a mutant of compose) this one loses words (found by Spot on randltl pairs).
    "(G p1 xor GF(!p0 | p2)) & (F p1 R F p2)",
])
def test_composed_automata_are_right_on_lassos(formula):
    aut = translate(formula)
    check_ldba(aut)
    f = parse(formula)
    rng = __import__("random").Random(formula)
    for _ in range(400):
        prefix = tuple(frozenset(rng.sample(aut.aps, rng.randint(0, len(aut.aps))))
                       for _ in range(rng.randint(0, 3)))
        loop = tuple(frozenset(rng.sample(aut.aps, rng.randint(0, len(aut.aps))))
                     for _ in range(rng.randint(1, 4)))
        assert accepts(aut, prefix, loop) == holds(f, prefix, loop), (prefix, loop)
