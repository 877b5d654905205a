"""Mutation fuzzing of ltlcert's readers: the harness of ``tests/fuzz`` and
``benchmarks/fuzz_<surface>.py``.

A *surface* is one kind of input a user hands to ltlcert: a DRN model, a HOA automaton, a
TOML config, a committed policy (``policy.npz``), an archive's records, a ``summary.json``.
:func:`make_case` turns a seed into a mutated input of a surface (from a valid one: bytes
flipped, spans cut or repeated, numbers grown to thousands of digits, JSON values replaced by
values of other types) and :func:`run_case` runs ltlcert on it, in this process, and
classifies what happened:

* ``refused`` — exit 2 and one error line on stderr (a formula's caret display may follow,
  indented), no traceback: the promise of the README;
* ``valid`` — a result: exit 0 (or 1 from ``mdp discounted``: values printed, "not
  converged"), or an object returned by the API;
* ``traceback`` — any other exception, or an exit 2 whose stderr is not one line;
* ``hang`` — still running after ``seconds`` (a SIGALRM interrupts it);
* ``silent`` — a valid result for an input that an independent oracle calls malformed (the
  issue's "silently wrong" column): a DRN file that Storm refuses or reads as another model
  (other states, choices, transitions, labels or initial states), a policy whose arrays numpy
  cannot load or that are not floating point of the original shapes, an archive file edited
  without its manifest regenerated, a ``summary.json`` whose rates or counts ``compare``
  reads are not rates in [0, 1] and counts with successes ≤ trials.

The same seed gives the same input on every machine, so a failure is replayed with its seed.
The archive surface replaces the re-simulation of the committed policies by an echo of the
records (it fuzzes what ``demo`` reads and checks, not the car): a valid record is then a
valid result, and an ``ltlcert reproduce --report-only`` of the same archive runs for real.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import signal
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["SURFACES", "Outcome", "Tally", "make_case", "run_case", "mutate_text",
           "mutate_bytes", "mutate_json"]

ROOT = Path(__file__).resolve().parents[1]
#: The small committed report whose archive and policy the archive and npz surfaces mutate.
_REPORT = ROOT / "experiments" / "results" / "rewards" / "potential_wd16"


@dataclass
class Outcome:
    kind: str            # refused | valid | traceback | hang | silent
    detail: str = ""


@dataclass
class Tally:
    """Counts of one surface's run, and the seeds of the bad outcomes (to replay them)."""

    surface: str
    inputs: int = 0
    refused: int = 0
    valid: int = 0
    tracebacks: list[tuple[int, str]] = field(default_factory=list)
    hangs: list[tuple[int, str]] = field(default_factory=list)
    silent: list[tuple[int, str]] = field(default_factory=list)

    def add(self, seed: int, outcome: Outcome) -> None:
        self.inputs += 1
        if outcome.kind == "refused":
            self.refused += 1
        elif outcome.kind == "valid":
            self.valid += 1
        else:
            {"hang": self.hangs, "silent": self.silent}.get(
                outcome.kind, self.tracebacks).append((seed, outcome.detail))

    @property
    def bad(self) -> list[tuple[int, str]]:
        return self.tracebacks + self.hangs + self.silent

    def line(self) -> str:
        return (f"{self.surface}: {self.inputs} inputs, {self.refused} clean refusals, "
                f"{self.valid} valid results, {len(self.tracebacks)} tracebacks, "
                f"{len(self.hangs)} hangs, {len(self.silent)} silent accepts")


# -- mutations ----------------------------------------------------------------------------------
_TOKENS = ["0", "1", "-1", "9" * 5000, "1e308", "1e400", "0." + "0" * 400 + "1", "nan", "inf",
           "²", "\x00", '"', "'", "[", "]", "{", "}", "(", ")", ":", ",", "/", "\n", " ",
           "@", "--BODY--", "--END--", "State:", "action", "state", "init", "=", "[[[[",
           "ü", "\ud800", "2147483648", "18446744073709551616"]
_VALUES = [None, True, False, 0, -1, 1.5, -3, float("nan"), float("inf"), 10 ** 9,
           10 ** 400, "x", "", "a run", "../../outside/RUN", "/etc/passwd", [], {}, [1, 2],
           {"a": None}, [[[[[[[[]]]]]]]], "9" * 5000]


def mutate_text(text: str, rng: np.random.Generator) -> str:
    """``text`` with 1–3 random edits: a span cut, repeated or replaced by a token, a number
    grown, a character changed."""
    for _ in range(int(rng.integers(1, 4))):
        n = len(text)
        i = int(rng.integers(0, n + 1))
        j = min(n, i + int(rng.integers(0, 40)))
        op = int(rng.integers(0, 6))
        if op == 0:
            text = text[:i] + text[j:]
        elif op == 1:
            text = text[:j] + text[i:j] * int(rng.integers(2, 50)) + text[j:]
        elif op == 2:
            text = text[:i] + _TOKENS[int(rng.integers(len(_TOKENS)))] + text[i:]
        elif op == 3:
            digits = [k for k, c in enumerate(text) if c.isdigit()]
            if digits:
                k = digits[int(rng.integers(len(digits)))]
                text = text[:k] + "9" * int(rng.choice([20, 400, 5000])) + text[k:]
        elif op == 4 and n:
            text = text[:i] + chr(int(rng.integers(0, 0x3000))) + text[i + 1:]
        else:
            text = text[:i]
    return text


def mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    """``data`` with bits flipped, a span cut or repeated, or truncated."""
    buf = bytearray(data)
    for _ in range(int(rng.integers(1, 4))):
        op = int(rng.integers(0, 4))
        i = int(rng.integers(0, len(buf) + 1))
        if op == 0 and buf:
            k = min(i, len(buf) - 1)
            buf[k] ^= 1 << int(rng.integers(8))
        elif op == 1:
            del buf[i:i + int(rng.integers(1, 200))]
        elif op == 2:
            buf[i:i] = buf[i:i + int(rng.integers(1, 200))] * 3
        else:
            del buf[i:]
    return bytes(buf)


def mutate_json(value: Any, rng: np.random.Generator) -> Any:
    """``value`` with one node (chosen along a random path) replaced, deleted or wrapped."""
    if isinstance(value, dict) and value and rng.random() < 0.8:
        key = list(value)[int(rng.integers(len(value)))]
        out = dict(value)
        if rng.random() < 0.15:
            del out[key]
        else:
            out[key] = mutate_json(value[key], rng)
        return out
    if isinstance(value, list) and value and rng.random() < 0.8:
        k = int(rng.integers(len(value)))
        return value[:k] + [mutate_json(value[k], rng)] + value[k + 1:]
    if rng.random() < 0.2:
        return [value]
    return _VALUES[int(rng.integers(len(_VALUES)))]


def _dump(value: Any) -> str:
    return json.dumps(value)        # NaN and Infinity as Python writes them


# -- surfaces -----------------------------------------------------------------------------------
@dataclass
class Case:
    """One mutated input: what to run (CLI arguments or a callable) in a work directory."""

    argv: list[str] | None = None
    call: Callable[[], Any] | None = None
    setup: Callable[[], None] | None = None
    #: The oracle, asked after a valid result: why the input is malformed, or None.
    oracle: Callable[[], str | None] | None = None


def _drn_seeds() -> list[str]:
    from ltlcert.mdp.drn import drn_text
    from ltlcert.mdp.generate import random_mdp

    texts = [drn_text(random_mdp(6, choices=2, seed=s)) for s in range(3)]
    return texts + [p.read_text() for p in sorted((ROOT / "proofs/counterexamples").glob(
        "*.drn"))]


def _hoa_seeds() -> list[str]:
    from ltlcert.automata.hoa import to_hoa
    from ltlcert.automata.translate import translate

    return [to_hoa(translate(f), keep_epsilon=k) for f in ("F(a & F b)", "GF a & GF b",
                                                           "FG a | GF b", "a U (b R c)")
            for k in (False, True)]


_NUMBER = re.compile(r"(?<=[\[ ,])-?\d+(?:\.\d+)?(?:e-?\d+)?(?=[,\]])")   # rewards
_NUMBERS = ["0", "1", "2", "-1", "0.5", "1e308", "1e-300", "1/3", "7", "1e20"]


def mutate_numbers(text: str, rng: np.random.Generator) -> str:
    """``text`` with 1–3 of its rewards (numbers in ``[...]``) replaced by others: inputs
    that still parse, and test what the solvers do with them."""
    found = list(_NUMBER.finditer(text))
    for m in sorted((found[int(k)] for k in rng.integers(0, len(found), 3)) if found else [],
                    key=lambda m: -m.start()):
        text = text[:m.start()] + _NUMBERS[int(rng.integers(len(_NUMBERS)))] + text[m.end():]
    return text


def _drn_case(rng, work: Path) -> Case:
    seeds = _cached("drn", _drn_seeds)
    seed = seeds[int(rng.integers(len(seeds)))]
    text = mutate_numbers(seed, rng) if rng.random() < 0.5 else mutate_text(seed, rng)
    path = work / "m.drn"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    oracle = lambda: _storm_disagrees(path)       # noqa: E731
    if rng.random() < 0.25:
        return Case(["mdp", "pmax", str(path), "--ltl", "F a & G !b"], oracle=oracle)
    method = ["vi", "pi", "lp"][int(rng.integers(3))]
    reward = "r" if rng.random() < 0.9 else "cost"
    return Case(["mdp", "discounted", str(path), "--reward", reward, "--gamma",
                 str(rng.choice([0.5, 0.9, 0.999])), "--method", method, "--json"],
                oracle=oracle)


def _storm_disagrees(path: Path) -> str | None:
    """Storm's reading of a DRN file that ltlcert accepted, compared with ltlcert's: the
    numbers of states, choices and transitions, the initial states and every label's states
    (Storm's ``init`` label is ltlcert's initial states)."""
    import stormpy

    from ltlcert.mdp.drn import read_drn

    ours = read_drn(path)
    try:
        sm = stormpy.build_model_from_drn(str(path))
    except Exception as e:  # noqa: BLE001 — any refusal by Storm is the finding
        return f"Storm refuses a file ltlcert accepted: {type(e).__name__}: {str(e)[:200]}"
    got = (sm.nr_states, sm.nr_choices, sm.nr_transitions)
    want = (ours.n_states, ours.n_choices, ours.n_transitions)
    if got != want:
        return f"Storm reads (states, choices, transitions) {got}, ltlcert {want}"
    if sorted(sm.initial_states) != sorted(ours.initial.tolist()):
        return "Storm and ltlcert read other initial states"
    storm_labels = set(sm.labeling.get_labels()) - {"init"}
    if storm_labels != set(ours.labels):
        return f"labels: Storm {sorted(storm_labels)}, ltlcert {sorted(ours.labels)}"
    for name in storm_labels:
        if sorted(sm.labeling.get_states(name)) != np.flatnonzero(ours.labels[name]).tolist():
            return f"label {name!r}: Storm and ltlcert read other states"
    return None


def _hoa_case(rng, work: Path) -> Case:
    from ltlcert.automata.hoa import from_hoa

    seeds = _cached("hoa", _hoa_seeds)
    text = mutate_text(seeds[int(rng.integers(len(seeds)))], rng)
    return Case(call=lambda: from_hoa(text))


def _toml_case(rng, work: Path) -> Case:
    seeds = sorted((ROOT / "experiments").glob("*.toml"))
    text = mutate_text(seeds[int(rng.integers(len(seeds)))].read_text(), rng)
    path = work / "c.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    if rng.random() < 0.3:
        return Case(["train", str(path), "--steps", "3", "--out", str(work / "run"),
                     "--set", "ddpg.learning_starts=1", "--set", "ddpg.batch_size=2",
                     "--set", "hidden=[4,4]"])
    return Case(["abstract", str(path), "--grid", "4x4x3", "--out", str(work / "a.drn")])


def _npz_case(rng, work: Path) -> Case:
    src = next((_REPORT / "archive" / "runs").iterdir())
    run = work / src.name
    shutil.copytree(src, run)
    oracle = None
    if rng.random() < 0.7:
        p = run / "policy.npz"
        p.write_bytes(mutate_bytes(p.read_bytes(), rng))
        oracle = lambda: _npz_malformed(p, src / "policy.npz")     # noqa: E731
    else:
        p = run / "config.json"
        p.write_text(_dump(mutate_json(json.loads(p.read_text()), rng)))
    return Case(["evaluate", str(run), "--initial-states", "2", "--horizon", "3",
                 "--no-write", "--json"], oracle=oracle)


def _npz_malformed(path: Path, original: Path) -> str | None:
    """numpy's own reading of a mutated policy that ltlcert accepted: it must load, with the
    original's members, shapes and floating-point dtypes."""
    with np.load(original, allow_pickle=False) as f:
        want = {k: f[k].shape for k in f.files}
    try:
        with np.load(path, allow_pickle=False) as f:
            got = {k: (f[k].shape, f[k].dtype) for k in f.files}
    except Exception as e:  # noqa: BLE001 — numpy cannot read it: it is malformed
        return f"numpy cannot load a policy ltlcert accepted: {type(e).__name__}: {e}"[:300]
    if {k: s for k, (s, _) in got.items()} != want:
        return f"members or shapes {got} differ from the original's {want}"
    odd = [k for k, (_, dt) in got.items() if dt.kind != "f"]
    return f"non-float weights accepted: {odd}" if odd else None


def _archive_case(rng, work: Path) -> Case:
    from ltlcert.reproduce.manifest import write_manifest

    archive = work / "archive"
    shutil.copytree(_REPORT / "archive", archive)
    # the records demo and the report read: evaluations, trainings, done-markers, configs
    files = sorted(p for p in archive.rglob("*.json")
                   if p.parts[-5:-4] in (("evaluate",), ("train",)) or p.name == "done.json"
                   or p.parent.parent.name == "runs")
    target = files[int(rng.integers(len(files)))]
    before = target.read_bytes()
    if rng.random() < 0.8:
        target.write_text(_dump(mutate_json(json.loads(target.read_text()), rng)))
    else:
        target.write_bytes(mutate_bytes(target.read_bytes(), rng))
    oracle = None
    if rng.random() < 0.85:          # as if committed so: the record checks must catch it
        write_manifest(archive)
    elif target.read_bytes() != before:     # tampered: the manifest must catch it
        oracle = lambda: f"{target.name} edited, manifest not regenerated, accepted"  # noqa
    if rng.random() < 0.5:
        return Case(["demo", "--archive", str(archive), "--out", str(work / "demo"),
                     "--jobs", "1"], setup=_echo_simulation, oracle=oracle)
    return Case(["reproduce", *_committed_plan(), "--no-figures", "--archive", str(archive),
                 "--out", str(work / "out"), "--work", str(work / "work")], oracle=oracle)


def _summary_case(rng, work: Path) -> Case:
    base = ROOT / "experiments" / "results" / "summary.json"
    src = [base, _REPORT / "summary.json"][int(rng.integers(2))]
    path = work / "summary.json"
    if rng.random() < 0.85:
        path.write_text(_dump(mutate_json(json.loads(src.read_text()), rng)))
    else:
        path.write_bytes(mutate_bytes(src.read_bytes(), rng))
    return Case(["compare", str(base), str(path), "--json"],
                oracle=lambda: _summary_malformed(path))


def _summary_malformed(path: Path) -> str | None:
    """What ``compare`` reads of each (config, method) entry — per-seed rates and the large
    set's counts — checked again here: rates finite in [0, 1], counts nonnegative integers,
    successes ≤ trials."""
    data = json.loads(path.read_text())
    for stem, methods in (data.items() if isinstance(data, dict) else ()):
        for method, entry in (methods.items() if isinstance(methods, dict) else ()):
            if not isinstance(entry, dict):
                continue
            rates = entry.get("success_per_seed", [])
            if not isinstance(rates, list) or not all(
                    type(r) in (int, float) and 0 <= r <= 1 for r in rates):
                return f"{stem}.{method}.success_per_seed {str(rates)[:80]} accepted"
            k, n = entry.get("success_1000_successes"), entry.get("success_1000_trials")
            if (k, n) == (None, None):
                continue
            if not (type(k) is int and type(n) is int and 0 <= k <= n):
                return f"{stem}.{method}: successes {k!r} of trials {n!r} accepted"
    return None


SURFACES: dict[str, Callable[[np.random.Generator, Path], Case]] = {
    "drn": _drn_case, "hoa": _hoa_case, "toml": _toml_case, "npz": _npz_case,
    "archive": _archive_case, "summary": _summary_case}

_CACHE: dict[str, Any] = {}


def _cached(key: str, build: Callable[[], Any]) -> Any:
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def _committed_plan() -> list[str]:
    import shlex

    argv = shlex.split(json.loads((_REPORT / "run.json").read_text())["command"])[2:]
    for flag in ("--work", "--out"):
        if flag in argv:
            i = argv.index(flag)
            argv = argv[:i] + argv[i + 2:]
    return argv


def _echo_simulation() -> Callable[[], None]:
    """Replace demo's re-simulation by the records themselves; returns the undo."""
    from ltlcert.reproduce import recheck

    real = recheck._simulate_run

    def echo(task):
        archive, run, members, starts = task
        out = []
        for member_index, seed, (n, state_seed), horizon in members:
            rec = _ECHO[(run, member_index)]
            out.append((rec, []))
        return out

    real_records = recheck.committed_records

    def records(archive, configs=None):
        found = real_records(archive, configs)
        _ECHO.clear()
        _ECHO.update({(r["run"], r["member"]): r["eval"] for _, _, r in found})
        return found

    recheck._simulate_run, recheck.committed_records = echo, records
    return lambda: (setattr(recheck, "_simulate_run", real),
                    setattr(recheck, "committed_records", real_records))


_ECHO: dict[tuple[str, int], Any] = {}


def make_case(surface: str, seed: int, work: Path) -> Case:
    """The mutated input of ``surface`` for ``seed``, written under ``work``."""
    return SURFACES[surface](np.random.default_rng(seed), work)


class _Hang(BaseException):
    """Raised by SIGALRM: a BaseException, so that no ``except Exception`` swallows it."""


def _one_error_line(err: str) -> bool:
    lines = [line for line in err.splitlines()
             if line.strip() and not line.startswith("[reproduce]")
             and "Warning" not in line and not line.startswith("  warnings.warn")]
    errors = [line for line in lines if line.startswith("ltlcert ")]
    # a formula's error adds the formula and a caret, indented (README)
    return len(errors) == 1 and all(line == errors[0] or line.startswith("  ")
                                    for line in lines)


def run_case(case: Case, seconds: float = 60.0) -> Outcome:
    """Run ``case`` in this process (main thread: SIGALRM bounds it) and classify it."""
    from ltlcert.cli import main
    from ltlcert.errors import LtlcertError

    undo = case.setup() if case.setup else None
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        raise _Hang

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            if case.call is not None:
                try:
                    case.call()
                    return _ask_oracle(case)
                except LtlcertError as e:
                    return Outcome("refused" if "\n" not in str(e) else "traceback",
                                   f"{type(e).__name__}: {e}")
            # -q: status lines (logging) aside, a refusal is the one line on stderr
            code = main(["-q", *case.argv])
    except _Hang:
        return Outcome("hang", f"over {seconds:g} s: {case.argv or case.call}")
    except BaseException as e:  # noqa: BLE001 — the point is to count these
        if isinstance(e, KeyboardInterrupt):
            raise
        return Outcome("traceback", f"{type(e).__name__}: {str(e)[:300]}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        if undo:
            undo()
    if code == 2:
        text = err.getvalue()
        return Outcome("refused" if _one_error_line(text) else "traceback", text[-600:])
    # exit 1 is a documented answer in two places: a solve that did not converge, and a
    # report-only run whose plan has unfinished jobs (it names them; docs/reproduction.md)
    ok = code == 0 or (code == 1 and case.argv[:2] == ["mdp", "discounted"]
                       and "not converged" in err.getvalue()) or (
        code == 1 and case.argv[:1] == ["reproduce"]
        and "the report is partial" in err.getvalue())
    if not ok:
        return Outcome("traceback", f"exit {code}: {err.getvalue()[-600:]}")
    return _ask_oracle(case)


def _ask_oracle(case: Case) -> Outcome:
    why = case.oracle() if case.oracle else None
    return Outcome("silent", why) if why else Outcome("valid")


def fuzz(surface: str, seeds, seconds: float = 60.0, tally: Tally | None = None) -> Tally:
    """Run the cases of ``seeds`` (an iterable of ints) of ``surface``; returns the tally."""
    tally = tally or Tally(surface)
    for seed in seeds:
        with tempfile.TemporaryDirectory(prefix=f"ltlcert-fuzz-{surface}-") as tmp:
            tally.add(seed, run_case(make_case(surface, seed, Path(tmp)), seconds))
    return tally


def main(surface: str, argv: list[str] | None = None) -> int:
    """``benchmarks/fuzz_<surface>.py``: fuzz for ``--minutes`` (default 1) from
    ``--start``, or replay one ``--seed``; prints the tally and each bad seed. Exit 1 if
    there was a traceback, a hang or a silent accept."""
    import argparse
    import time

    p = argparse.ArgumentParser(description=f"fuzz the {surface} reader")
    p.add_argument("--minutes", type=float, default=1.0)
    p.add_argument("--start", type=int, default=0, help="first seed (0)")
    p.add_argument("--seed", type=int, default=None, help="replay this seed only")
    p.add_argument("--bound", type=float, default=60.0, help="seconds before a hang (60)")
    args = p.parse_args(argv)
    if args.seed is not None:
        with tempfile.TemporaryDirectory() as tmp:
            o = run_case(make_case(surface, args.seed, Path(tmp)), args.bound)
        print(f"{surface} seed {args.seed}: {o.kind} {o.detail}")
        return int(o.kind not in ("refused", "valid"))
    tally, seed, end = Tally(surface), args.start, time.monotonic() + 60 * args.minutes
    while time.monotonic() < end:
        fuzz(surface, [seed], args.bound, tally)
        seed += 1
    print(f"{tally.line()} (seeds {args.start}..{seed - 1}, {args.minutes:g} min)")
    for s, detail in tally.bad:
        print(f"  seed {s}: {detail.splitlines()[0] if detail else ''}")
    return int(bool(tally.bad))
