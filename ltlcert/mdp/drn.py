"""Storm's explicit DRN format: read and write :class:`FiniteMDP` models.

Layout (as Storm writes it)::

    @type: MDP                       (DTMC is read as an MDP with one choice per state)
    @parameters                      (must be empty: parametric models are not supported)
    @reward_models
    r1 r2
    @nr_states
    3
    @nr_choices
    4
    @model
    state 0 [1, 0] init goal         state rewards per reward model, then labels
    	action 0 [0.5, 2]            action label (a name or an integer), action rewards
    		1 : 0.5                  successor : probability
    		2 : 0.5

Storm adds a state's reward to each of its choices' action rewards; ltlcert keeps the sum
as the per-choice reward. The label ``init`` marks the initial states (it is not kept as a
label): Storm's initial states are by definition the states labelled ``init``, so a model
with its own label ``init`` cannot be written (``DRNError``; rename the label). A file in
which no state is labelled ``init`` is refused (``DRNError``) rather than read with state 0
as a guessed initial state: Storm builds such a model with no initial state at all (asking
for its initial states fails: "The label init is invalid for the labeling of the model"),
which a FiniteMDP cannot represent. Names are written space-separated, so label and reward
model names with whitespace or quotes (or a label starting with ``[``, ``{`` or ``!``, which
would read back as rewards, observations or exit rates) cannot be written (``DRNError``).
Non-integer action names are numbered in order of first appearance. DRN lists the labels of
each state, so a label that holds in no state is not written (as in Storm).

Reward model names: Storm writes each name followed by one space, so the unnamed reward
structure of a PRISM model (``rewards ... endrewards``) is an empty name: ``"named  "``
declares ``named`` and ``""``, and a line of one space declares ``""`` alone. A names line
that ends with a space is read that way (as Storm reads it back); any other line is split on
whitespace. ltlcert keeps the empty name as the reward model ``""`` and writes it back in
Storm's layout. Indices (states, successors, integer action labels, ``@nr_states``) must be
below 2**63; larger ones are refused with the line (``DRNError``), never left to overflow, and
so is a number token longer than 100 characters, or one that is not finite (a probability
or reward of ``inf``, or a fraction too large for a float). A state's labels are read as
Storm reads them: a word, or a ``"quoted label"`` that may contain spaces (one label).
The file is at most :data:`ltlcert.inputs.MAX_TEXT_BYTES` bytes (checked before reading).
"""

from __future__ import annotations

import os
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ltlcert.errors import DRNError, ModelError
from ltlcert.inputs import MAX_TEXT_BYTES, read_text
from ltlcert.outputs import atomic_write_text
from ltlcert.mdp.model import ROW_SUM_TOLERANCE, FiniteMDP

__all__ = ["read_drn", "write_drn", "drn_text", "check_drn_target"]

_SUPPORTED = {"MDP", "DTMC"}
_INT = re.compile(r"[0-9]+")        # str.isdigit also accepts "²", which int() refuses
#: A number as Storm reads it: ASCII decimal (exponent optional) or an integer fraction.
_NUMBER = re.compile(r"[+-]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
                     r"|[0-9]+/[0-9]+)|[+-]?(?:inf|nan)", re.IGNORECASE)
_HEADER_VALUE = re.compile(r" \S.*")     # "@type: MDP": Storm takes the value after ": "
_INT_LIMIT = 2 ** 63                # indices are stored as int64
#: Longest integer token read (2**63 has 19 digits): longer ones are refused before int(),
#: whose cost grows with the digits (and which refuses more than 4,300 of them).
_MAX_DIGITS = 30
#: Longest number token read (a float has at most 17 significant digits; a fraction of two
#: such integers is longer, but not 400 digits long).
_MAX_NUMBER = 100
#: A label: "quoted" (Storm's reader allows spaces inside) or a run of non-space characters.
_LABEL_TOKEN = re.compile(r'"([^"]+)"|([^\s"]+)')


def read_drn(source: str | os.PathLike) -> FiniteMDP:
    """Read a DRN model from a path or from DRN text (a string containing a newline).

    Raises
    ------
    DRNError
        Naming the file and line of the problem (unknown section, unsupported model type,
        malformed number, successor out of range, a choice whose probabilities do not sum
        to one, counts that disagree with the header...).
    """
    if isinstance(source, str) and "\n" in source:
        text, name = source, None
    else:
        name = str(Path(source))
        # Storm writes ASCII; anything else is not DRN. The size is capped before reading.
        text = read_text(source, MAX_TEXT_BYTES, lambda m: DRNError(m, source=name))
    return _Parser(name).parse(text)


class _Parser:
    def __init__(self, source: str | None) -> None:
        self.source = source
        self.header: dict[str, str | None] = {}
        self.reward_names: list[str] = []
        self.action_names: dict[str, int] = {}

    def error(self, message: str, line: int | None) -> DRNError:
        return DRNError(message, line=line, source=self.source)

    def number(self, token: str, line: int) -> float:
        """A finite float (probabilities and rewards); refused before conversion if longer
        than :data:`_MAX_NUMBER` characters."""
        if len(token) > _MAX_NUMBER:
            raise self.error(f"number {token[:27]}... has {len(token)} characters; at most "
                             f"{_MAX_NUMBER} are read", line)
        if not _NUMBER.fullmatch(token):    # float() also takes "1_0" and Unicode digits
            raise self.error(f"expected a number, got {token!r}", line)
        try:
            value = float(Fraction(token)) if "/" in token else float(token)
        except (ValueError, ZeroDivisionError, OverflowError):
            raise self.error(f"expected a number, got {token!r}", line) from None
        if not np.isfinite(value):
            raise self.error(f"the number {token!r} is not finite", line)
        return value

    def rewards(self, text: str, line: int) -> list[float]:
        values = [self.number(t.strip(), line) for t in text.split(",")]
        if len(values) != len(self.reward_names):
            raise self.error(f"{len(values)} reward values for {len(self.reward_names)} reward "
                             f"models ({', '.join(self.reward_names) or 'none declared'})", line)
        return values

    def parse(self, text: str) -> FiniteMDP:
        lines = text.splitlines()
        body = self.parse_header(lines)
        return self.parse_model(lines, body)

    def parse_header(self, lines: list[str]) -> int:
        section = None
        for i, raw in enumerate(lines, start=1):
            line = raw.strip()
            if section == "reward_models" and not line.startswith(("@", "//")) and raw:
                self.reward_names += self.reward_line(raw, i)
                section = "reward_names_read"
                continue
            if not line or line.startswith("//"):
                continue
            if raw != line:           # Storm reads header lines as they are: ' 2' is no number
                raise self.error(f"whitespace around {line[:40]!r} in the header (Storm refuses "
                                 f"it)", i)
            if line.startswith("@"):
                key, colon, value = line[1:].partition(":")
                if colon and not _HEADER_VALUE.fullmatch(value):
                    raise self.error(f"expected '@{key}: <value>' with one space after the "
                                     f"colon (Storm reads the value from there), got {line!r}", i)
                key = key.strip()
                if key in self.header:
                    raise self.error(f"@{key} given twice", i)
                if key == "model":
                    self.check_header(i)
                    return i
                if key not in {"type", "value_type", "parameters", "placeholders",
                               "reward_models", "nr_states", "nr_choices"}:
                    raise self.error(f"unknown section @{key}", i)
                self.header[key] = value.strip() or None
                section = key
                continue
            if section == "parameters":
                raise self.error(f"parametric models are not supported (parameters: {line})", i)
            elif section in {"nr_states", "nr_choices"} and self.header[section] is None:
                self.header[section] = line
            elif section == "placeholders":
                raise self.error("placeholders are not supported", i)
            else:
                raise self.error(f"unexpected line {line!r} in the header", i)
        raise self.error("missing @model section", len(lines) or None)

    def reward_line(self, raw: str, line: int) -> list[str]:
        """The names of ``@reward_models`` (module docstring: Storm's trailing spaces)."""
        raw = raw.rstrip("\r\n")
        names = raw[:-1].split(" ") if raw.endswith(" ") else raw.split()
        if len(set(names)) != len(names):
            raise self.error(f"reward model names repeat: {names!r}", line)
        return names

    def check_header(self, line: int) -> None:
        kind = self.header.get("type")
        if kind not in _SUPPORTED:
            raise self.error(f"unsupported model type {kind!r}; ltlcert reads MDP and DTMC", line)
        for key in ("nr_states", "nr_choices"):
            value = self.header.get(key)
            if value is not None and not _INT.fullmatch(value):
                raise self.error(f"@{key} must be a nonnegative integer, got {value!r}", line)
            if value is not None:
                self.header[key] = str(self.index(value, f"@{key}", line))
        if self.header.get("nr_states") is None:
            raise self.error("missing @nr_states", line)

    def parse_model(self, lines: list[str], start: int) -> FiniteMDP:
        n_rewards = len(self.reward_names)
        state_reward: list[list[float]] = []
        labels: dict[str, list[int]] = {}
        initial: list[int] = []
        choice_start: list[int] = []       # first choice of each state
        choice_reward: list[list[float]] = []
        choice_line: list[int] = []
        actions: list[int] = []
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []
        for i in range(start, len(lines)):
            lineno = i + 1
            line = lines[i].strip()
            if line.startswith("//") or not lines[i]:
                continue
            if not line:     # Storm skips empty lines but reads this as a transition
                raise self.error("a line of only whitespace inside @model (Storm refuses it)",
                                 lineno)
            head, _, rest = line.partition(" ")
            if head == "state":
                state, reward, names = self.state_line(rest, lineno, len(choice_start))
                choice_start.append(len(choice_line))
                state_reward.append(reward or [0.0] * n_rewards)
                for name in dict.fromkeys(names):    # a label listed twice holds once
                    if name == "init":
                        initial.append(state)
                    else:
                        labels.setdefault(name, []).append(state)
            elif head == "action":
                if not choice_start:
                    raise self.error("an action before the first state", lineno)
                action, reward = self.action_line(rest, lineno)
                actions.append(action)
                choice_reward.append(reward or [0.0] * n_rewards)
                choice_line.append(lineno)
            elif ":" in line:
                if not choice_line:
                    raise self.error("a transition before the first action", lineno)
                target, _, prob = line.partition(":")
                # Storm reads the successor up to the space before ':' and drops one character
                # after it: '2: 0.5' is refused there, and '0 :1.5e-1' would read as .5e-1
                if not (_INT.fullmatch(target[:-1]) and target[-1:] == " "
                        and prob[:1].isspace()):
                    raise self.error(f"expected 'successor : probability' (one space each side "
                                     f"of ':', as Storm reads it), got {line!r}", lineno)
                cols.append(self.index(target.strip(), "successor", lineno,
                                       int(self.header["nr_states"])))
                rows.append(len(choice_line) - 1)
                vals.append(self.number(prob.strip(), lineno))
            else:
                raise self.error(f"expected 'state', 'action' or 'successor : probability', "
                                 f"got {line!r}", lineno)
        return self.build(state_reward, labels, initial, choice_start, choice_reward,
                          choice_line, actions, rows, cols, vals, len(lines))

    def index(self, token: str, what: str, lineno: int, limit: int = _INT_LIMIT) -> int:
        """A nonnegative integer below ``limit`` (DRNError with the line otherwise)."""
        if len(token) > _MAX_DIGITS:     # leading zeros count too: int() refuses 4,300 digits
            raise self.error(f"{what} {token[:27]}... out of range 0..{limit - 1} "
                             f"({len(token)} digits)", lineno)
        value = int(token)
        if value >= limit:
            raise self.error(f"{what} {token if len(token) <= 30 else token[:27] + '...'} out of "
                             f"range 0..{limit - 1}", lineno)
        return value

    def state_line(self, rest: str, lineno: int, expected: int):
        tokens = rest.split(maxsplit=1)
        if not tokens or not _INT.fullmatch(tokens[0]) or rest[:1].isspace():
            raise self.error("expected 'state <index> [rewards] labels'", lineno)
        state = self.index(tokens[0], "state", lineno)
        if state != expected:
            raise self.error(f"states must be listed in order: expected state {expected}, got "
                             f"{state}", lineno)
        tail = tokens[1].strip() if len(tokens) > 1 else ""
        if tail.startswith("!") or tail.startswith("{"):
            raise self.error("exit rates and observations (CTMC, MA, POMDP) are not supported",
                             lineno)
        reward, tail = self.bracket(tail, "state", lineno)
        return state, reward, self.labels(tail, lineno)

    def labels(self, tail: str, lineno: int) -> list[str]:
        """The labels of a state line: as Storm reads them, a "quoted label" may contain
        spaces (one label ``x y``, never two); an unmatched quote is refused."""
        out, pos = [], 0
        for m in _LABEL_TOKEN.finditer(tail):
            if tail[pos:m.start()].strip():
                break
            out.append(m.group(1) if m.group(1) is not None else m.group(2))
            pos = m.end()
        if tail[pos:].strip():
            raise self.error(f"malformed labels {tail[pos:][:40]!r}: a label is a word or a "
                             f'"quoted" name', lineno)
        return out

    def bracket(self, tail: str, where: str, lineno: int):
        """Leading ``[r1, r2, ...]`` reward values of a state or action line, and the rest."""
        if not tail.startswith("["):
            return None, tail
        inner, sep, tail = tail[1:].partition("]")
        if not sep:
            raise self.error(f"unclosed '[' in the {where} rewards", lineno)
        return self.rewards(inner, lineno), tail.strip()

    def action_line(self, rest: str, lineno: int):
        name, _, tail = rest.strip().partition(" ")
        if not name:
            raise self.error("expected 'action <label> [rewards]'", lineno)
        if _INT.fullmatch(name):
            action = self.index(name, "action label", lineno)
        else:
            action = self.action_names.setdefault(name, len(self.action_names))
        reward, tail = self.bracket(tail.strip(), "action", lineno)
        if tail:
            raise self.error(f"unexpected {tail!r} after the action", lineno)
        return action, reward

    def build(self, state_reward, labels, initial, choice_start, choice_reward, choice_line,
              actions, rows, cols, vals, n_lines) -> FiniteMDP:
        n = len(choice_start)
        declared = int(self.header["nr_states"])
        if n != declared:
            raise self.error(f"@nr_states says {declared} but {n} states are listed", n_lines)
        n_c = len(choice_line)
        groups = np.array(choice_start + [n_c], dtype=np.int64)
        empty = np.flatnonzero(np.diff(groups) == 0)
        if empty.size:
            raise self.error(f"state {int(empty[0])} has no action", n_lines)
        if self.header.get("nr_choices") is not None and int(self.header["nr_choices"]) != n_c:
            raise self.error(f"@nr_choices says {self.header['nr_choices']} but {n_c} actions "
                             "are listed", n_lines)
        cols_a = np.array(cols, dtype=np.int64)
        rows_a = np.array(rows, dtype=np.int64)
        bad = np.flatnonzero((cols_a < 0) | (cols_a >= n))
        if bad.size:
            c = int(rows_a[bad[0]])
            raise self.error(f"successor {int(cols_a[bad[0]])} out of range 0..{n - 1} "
                             f"(in the action starting here)", choice_line[c])
        vals_a = np.array(vals, dtype=np.float64)
        if (vals_a < 0).any() or not np.isfinite(vals_a).all():
            c = int(rows_a[np.flatnonzero((vals_a < 0) | ~np.isfinite(vals_a))[0]])
            raise self.error("a probability is negative or not finite", choice_line[c])
        sums = np.bincount(rows_a, weights=vals_a, minlength=n_c)
        bad = np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOLERANCE)
        if bad.size:
            c = int(bad[0])
            raise self.error(f"the probabilities of this action sum to {float(sums[c])!r}, not 1",
                             choice_line[c])
        trans = sp.csr_matrix((vals_a, (rows_a, cols_a)), shape=(n_c, n))
        state_of = np.repeat(np.arange(n), np.diff(groups))
        srew = np.array(state_reward, dtype=np.float64).reshape(n, len(self.reward_names))
        crew = np.array(choice_reward, dtype=np.float64).reshape(n_c, len(self.reward_names))
        rewards = {name: crew[:, k] + srew[state_of, k] for k, name in enumerate(self.reward_names)}
        lab = {}
        for name, states in labels.items():
            mask = np.zeros(n, dtype=bool)
            mask[states] = True
            lab[name] = mask
        if not initial:   # Storm would have no initial state; state 0 would be a guess
            raise self.error("no state is labelled 'init' (the initial states)", n_lines)
        try:
            return FiniteMDP(trans, groups, lab, rewards, np.array(initial, np.int64),
                             np.array(actions, dtype=np.int64))
        except ModelError as err:
            raise self.error(str(err), None) from err


def drn_text(mdp: FiniteMDP) -> str:
    """The DRN text of ``mdp`` (action rewards only; initial states labelled ``init``).

    Raises DRNError if ``mdp`` has a label ``init`` that holds somewhere, or a label or
    reward model name that would not read back (module doc).
    """
    return _drn_text(mdp, None)


# A name that reads back as itself: no whitespace or quotes (names are space-separated and
# quotes are stripped on reading); a label must not start like a state's rewards "[",
# observations "{" or exit rate "!".
_LABEL = re.compile(r'[^\s"\[{!][^\s"]*')
_REWARD = re.compile(r'[^\s"]*')      # "" is Storm's unnamed reward structure


def _check_labels(mdp: FiniteMDP, source: str | None) -> None:
    init = mdp.labels.get("init")
    if init is not None and init.any():
        # It would be read back as the initial states (by ltlcert and by Storm alike).
        raise DRNError("cannot write the label 'init': DRN and Storm use it to mark the "
                       "initial states; rename the label", source=source)
    _check_names(mdp, source)


def _check_names(mdp: FiniteMDP, source: str | None) -> None:
    for kind, names, pattern in (("label", [k for k, v in mdp.labels.items() if v.any()],
                                  _LABEL), ("reward model", mdp.rewards, _REWARD)):
        for name in names:
            if not pattern.fullmatch(name):
                raise DRNError(f"cannot write the {kind} {name!r}: DRN separates names by "
                               "spaces, so it would not read back; rename it", source=source)


def _drn_text(mdp: FiniteMDP, source: str | None) -> str:
    _check_labels(mdp, source)
    names = sorted(mdp.rewards)
    # Storm's layout (each name followed by a space) only where an unnamed model needs it.
    header = "".join(f"{n} " for n in names) if "" in names else " ".join(names)
    out = ["// Exported by ltlcert", "@type: MDP", "@parameters", "", "@reward_models",
           header, "@nr_states", str(mdp.n_states), "@nr_choices", str(mdp.n_choices),
           "@model"]
    t = mdp.transitions
    state_labels: list[list[str]] = [[] for _ in range(mdp.n_states)]
    for s in mdp.initial.tolist():
        state_labels[s].append("init")
    for name in sorted(mdp.labels):
        for s in np.flatnonzero(mdp.labels[name]).tolist():
            state_labels[s].append(name)
    rew = np.stack([mdp.rewards[k] for k in names], axis=1) if names else None
    local = np.arange(mdp.n_choices) - mdp.row_groups[mdp.choice_state]
    act = mdp.actions if mdp.actions is not None else local
    for s in range(mdp.n_states):
        out.append(" ".join([f"state {s}", *state_labels[s]]))
        for c in range(int(mdp.row_groups[s]), int(mdp.row_groups[s + 1])):
            r = f" [{', '.join(repr(float(x)) for x in rew[c])}]" if names else ""
            out.append(f"\taction {int(act[c])}{r}")
            lo, hi = t.indptr[c], t.indptr[c + 1]
            out.extend(f"\t\t{j} : {p!r}" for j, p in zip(t.indices[lo:hi].tolist(),
                                                           t.data[lo:hi].tolist()))
    return "\n".join(out) + "\n"


def write_drn(mdp: FiniteMDP, path: str | os.PathLike) -> None:
    """Write ``mdp`` as a DRN file, atomically: a uniquely named temporary file next to it,
    then ``os.replace`` (readers never see half a file; two writers never share a temp file).

    Raises DRNError naming ``path``, before creating anything, for a label or reward model
    name that would not read back, if ``path`` is a directory or its directory does not
    exist; and if it cannot be written."""
    path = Path(path)
    text = _drn_text(mdp, str(path))      # before creating any file
    check_drn_target(path)
    try:
        atomic_write_text(path, text)
    except OSError as err:
        raise DRNError(f"cannot write the file: {err.strerror}", source=str(path)) from err


def check_drn_target(path: str | os.PathLike) -> None:
    """Raise DRNError naming ``path`` unless a DRN file can be created there: it must not be
    a directory and its directory must exist (callers check before long work, too)."""
    path = Path(path)
    if path.is_dir():
        raise DRNError("is a directory; give the name of the .drn file to write",
                       source=str(path))
    if not path.parent.is_dir():
        raise DRNError(f"the directory {str(path.parent)!r} does not exist", source=str(path))
