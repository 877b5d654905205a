"""Spot (``spottl``, Spot 2.13) as a second outside oracle for the translator.

For the literature formulas and 240 random ones (Spot's ``randltl``, every operator, seeded),
Spot reads the HOA ltlcert writes (with ε composed away, and with ε kept as the proposition
``epsilon``) and decides ``spot.are_equivalent(automaton, formula)``. Each decision runs in
a forked child: it first decides the cheap half, L(A) ⊆ L(φ) (A × Spot's automaton of ¬φ
is empty), which must hold, then gets :data:`TIMEOUT_S` seconds of CPU time
(``RLIMIT_CPU``: CPU, not wall-clock, so a loaded CI machine does not turn proofs into
timeouts) for the equivalence (complementing a nondeterministic automaton can take long). A
formula that times out is counted and reported, never passed, and a large majority must be
proven equivalent. A disagreement fails with Spot's separating word.
"""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import sys
import time

import pytest
import spot

from ltlcert.automata import to_hoa, translate
from ltlcert.automata.catalog import LITERATURE

TIMEOUT_S = 3
"""CPU seconds for each equivalence check."""
WALL_S = 120.0
"""Wall-clock safety net per formula (translation, parse and inclusion take milliseconds)."""
N_RANDOM = 240
MIN_PROVEN = 0.95
"""Share of formulas that must be proven equivalent (the rest timed out, half proven)."""


def _decide(formula: str) -> dict:
    """In the child: parse our HOA with Spot, then inclusion, then equivalence."""
    # the work budget alone: the default wall-clock budget (8 s) made the test depend on
    # the machine's load (a formula that takes 1 s of CPU took 9 s on 2 busy cores)
    aut = translate(formula, max_seconds=None)
    hoa, hoa_eps = to_hoa(aut), to_hoa(aut, keep_epsilon=True)
    a = spot.automaton(hoa)
    a_eps = spot.automaton(hoa_eps)
    out = {"parsed": a.num_states() == aut.n_states and a_eps.num_states() == aut.n_states
           and "epsilon" in [str(p) for p in a_eps.ap()]}
    f = spot.formula(formula)
    word = a.intersecting_word(spot.translate(spot.formula_Not(f)))
    out["included"] = word is None
    out["word"] = None if word is None else str(word)
    yield out
    if word is None:
        used = resource.getrusage(resource.RUSAGE_SELF)
        cpu = math.ceil(used.ru_utime + used.ru_stime + TIMEOUT_S)
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))    # SIGXCPU ends the child
        out["equivalent"] = bool(spot.are_equivalent(a, f))
        if not out["equivalent"]:   # the separating word, for the message
            out["word"] = str(spot.translate(f).intersecting_word(spot.complement(a)))
        yield out


def check(formula: str, timeout: float = WALL_S) -> dict:
    """The child's last report: {"parsed", "included", "equivalent"?, "word"} (no
    "equivalent" key: timed out after the inclusion)."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            for report in _decide(formula):
                os.write(w, (json.dumps(report) + "\n").encode())
        except BaseException as err:   # noqa: BLE001 - sent to the parent, which fails
            os.write(w, (json.dumps({"error": f"{type(err).__name__}: {err}"}) + "\n").encode())
        os._exit(0)
    os.close(w)
    start, chunks = time.perf_counter(), []
    os.set_blocking(r, False)
    while True:
        try:
            data = os.read(r, 1 << 16)
        except BlockingIOError:
            data = None
        if data:
            chunks.append(data)
        done, _ = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() - start > timeout:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            break
        time.sleep(0.002)
    try:
        chunks.append(os.read(r, 1 << 16))
    except BlockingIOError:
        pass
    os.close(r)
    lines = b"".join(chunks).decode().splitlines()
    return json.loads(lines[-1]) if lines else {"timeout": "before the inclusion check"}


def random_formulas(n: int = N_RANDOM, seed: int = 15) -> list[str]:
    """Spot's randltl over 1–4 propositions, tree sizes 5–25, simplification off."""
    out = []
    for k, aps in enumerate((1, 2, 3, 4)):
        gen = spot.randltl(aps, n // 4, seed=seed + k, tree_size=(5, 25), simplify=0)
        out += [str(f) for f in gen]
    return out


def _run(formulas: list[str]) -> dict:
    tally = {"equivalent": 0, "timed out": [], "n": len(formulas)}
    for f in formulas:
        res = check(f)
        assert "error" not in res, f"{f}: {res['error']}"
        assert "parsed" in res, f"{f}: {res}"      # our translation + Spot's parse: fast
        assert res["parsed"], f"Spot read a different automaton from our HOA for {f}"
        assert res["included"], f"{f}: we accept {res['word']}, which violates the formula"
        if "equivalent" not in res:
            tally["timed out"].append(f)
            continue
        assert res["equivalent"], f"{f}: we reject {res['word']}, which satisfies the formula"
        tally["equivalent"] += 1
    return tally


def _report(tally: dict, what: str) -> None:
    n, proven, slow = tally["n"], tally["equivalent"], tally["timed out"]
    print(f"\nSpot, {what}: {proven}/{n} proven equivalent, {len(slow)} timed out after "
          f"{TIMEOUT_S} s with L(A) ⊆ L(φ) proven: {slow}")
    assert proven >= MIN_PROVEN * n, f"only {proven}/{n} proven equivalent; timed out: {slow}"


def test_literature_formulas_are_equivalent_per_spot():
    _report(_run([e.formula for e in LITERATURE]), "literature formulas")


@pytest.mark.parametrize("part", range(4))
def test_random_formulas_are_equivalent_per_spot(part):
    formulas = random_formulas()
    _report(_run(formulas[part::4]), f"randltl part {part}")


def test_the_checker_catches_a_wrong_automaton(monkeypatch):
    # Mutant: answer every formula with the automaton of another; Spot must object.
    wrong = {"F a": "G a", "G a": "F a", "GF a": "FG a"}
    real = translate
    monkeypatch.setattr(sys.modules[__name__], "translate",
                        lambda f, **kw: real(wrong.get(f, f), **kw))
    for f, g in wrong.items():
        res = check(f)
        assert res["parsed"] and not (res["included"] and res.get("equivalent")), (f, res)
        assert res["word"], res


def test_spot_parses_every_hoa_file_the_cli_writes(tmp_path, capsys):
    from ltlcert.cli import main

    for entry in LITERATURE[:12]:
        for extra in ([], ["--keep-epsilon"]):
            assert main(["translate", entry.formula, "--format", "hoa", *extra]) == 0
            path = tmp_path / "a.hoa"
            path.write_text(capsys.readouterr().out)
            assert spot.automaton(str(path)).num_states() >= 1


def test_a_slow_equivalence_is_counted_not_passed():
    # Spot needs minutes to complement the five-pair strong-fairness LDBA (34 states, m = 5):
    # the child is stopped after TIMEOUT_S CPU seconds with only the inclusion proven, and
    # _run counts it as timed out instead of equivalent.
    five = " & ".join(f"(GF a{i} -> GF b{i})" for i in range(1, 6))
    tally = _run([five])            # asserts parsed and L(A) ⊆ L(φ) on the way
    assert tally["timed out"] == [five] and tally["equivalent"] == 0
