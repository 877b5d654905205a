"""HOA v1 (Hanoi Omega-Automata, https://adl.github.io/hoaf/) output and input for LDBAs.

Output (:func:`to_hoa`) is valid HOA with transition-based generalized Büchi acceptance and
explicit labels, one edge per (state, target, marks) with a minimised guard. HOA has no
ε-edges, so by default each ε-edge q → p is composed with the letter edge that must follow
it: q gets the edges p -σ-> p' (with p's marks) as its own edges q -σ-> p'. The language is
unchanged (ε-edges go from Q_N to Q_D, Q_D has none, and a word is infinite, so every ε is
followed by exactly one letter). With ``keep_epsilon=True`` the proposition ``epsilon`` is
added last; ε-edges are labelled ``epsilon`` and letter edges ``!epsilon``.

Two lowercase headers (which HOA lets other tools ignore) record what the composition hides,
so that :func:`from_hoa` rebuilds exactly the written LDBA and write → read → write is the
identity: ``ltlcert-deterministic-part:`` lists Q_D, ``ltlcert-composed-epsilon:`` lists the
composed ε-edges as pairs ``q p``.

Input (:func:`from_hoa`) accepts any HOA v1 (non-alternating) generalized Büchi automaton:
limit-deterministic ones keep their deterministic part, others are semi-determinised by the
breakpoint construction. Supported: explicit or implicit labels, state labels, aliases, Büchi / generalized Büchi (``t`` and
``f`` too), state- or transition-based marks, several start states, incomplete automata, the
``epsilon`` proposition (and, as Owl's LDBA output does, unlabelled edges among labelled ones)
as ε. The name ``epsilon`` is therefore reserved. See :func:`from_hoa` for the construction.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ltlcert.automata.guards import cubes_of, guard_to_hoa, guard_to_string
from ltlcert.automata.ldba import LDBA, check_acc_sets, check_ldba
from ltlcert.errors import AutomatonError, HOAError

__all__ = ["to_hoa", "from_hoa", "read_hoa", "EPSILON_AP", "MAX_HOA_APS", "MAX_HOA_STATES", "MAX_HOA_TABLE",
           "MAX_HOA_BYTES"]

EPSILON_AP = "epsilon"
#: Dense letter tables have 2**k columns: refuse more propositions than this.
MAX_HOA_APS = 16
#: Bound on the states the LDBA construction of :func:`from_hoa` may create, and on the
#: ``States:`` count and every state number of a file (larger ones are refused before any
#: per-state table is allocated).
MAX_HOA_STATES = 100_000
#: Bound on states × letters of the dense tables (``next[q, σ]``: 8 bytes each, 256 MiB).
MAX_HOA_TABLE = 1 << 25
#: Longest HOA text read (the tokenizer is a Python loop, about a second per few MB).
MAX_HOA_BYTES = 16 << 20
#: HOA's own bound on integers.
_HOA_INT_LIMIT = 2 ** 31 - 1
#: Longest integer token converted (int() of thousands of digits is slow, and refused
#: past 4,300); shorter ones past _HOA_INT_LIMIT get the range check's message.
_MAX_DIGITS = 30
_DIGITS = frozenset("0123456789")

_PART_HEADER = "ltlcert-deterministic-part"
_COMPOSED_HEADER = "ltlcert-composed-epsilon"


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------

def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _letter_groups(aut: LDBA, q: int) -> dict[tuple[int, int], np.ndarray]:
    """Letter edges of q as {(target, marks): letters (2**k,) bool}."""
    # Unique (target, marks) rows, not one packed int: target << m would overflow int64.
    pairs = np.stack([aut.next[q].astype(np.int64), aut.acc_bits()[q]], axis=1)
    uniq, inverse = np.unique(pairs, axis=0, return_inverse=True)
    masks = np.zeros((len(uniq), pairs.shape[0]), dtype=bool)
    masks[inverse.ravel(), np.arange(pairs.shape[0])] = True      # one pass, not one per group
    return {(int(t), int(mk)): masks[i] for i, (t, mk) in enumerate(uniq.tolist())}


def _state_edges(aut: LDBA, q: int, keep_epsilon: bool) -> list[tuple[int, int, np.ndarray]]:
    """The HOA edges of q as (target, marks, letters over the written APs), sorted."""
    groups = _letter_groups(aut, q)
    if not keep_epsilon:
        for p in aut.eps[q]:
            for key, letters in _letter_groups(aut, p).items():
                groups[key] = groups[key] | letters if key in groups else letters
        return [(t, m, groups[(t, m)]) for t, m in sorted(groups)]
    empty = np.zeros(aut.n_letters, dtype=bool)
    edges = {key: np.concatenate([letters, empty]) for key, letters in groups.items()}
    full = np.concatenate([empty, ~empty])
    for p in aut.eps[q]:
        edges[(p, 0)] = edges[(p, 0)] | full if (p, 0) in edges else full
    return [(t, m, edges[(t, m)]) for t, m in sorted(edges)]


def _properties(edges: list[list[tuple[int, int, np.ndarray]]]) -> list[str]:
    """Properties that hold of the written edge lists (HOA's definitions)."""
    det = [not (sum(e[2].astype(np.int64) for e in es) > 1).any() if es else True
           for es in edges]
    complete = all(es and np.logical_or.reduce([e[2] for e in es]).all() for es in edges)
    # Semi-deterministic: deterministic on everything reachable from an accepting edge.
    seen = {t for es in edges for t, m, _ in es if m}
    stack = list(seen)
    while stack:
        for t, _, _ in edges[stack.pop()]:
            if t not in seen:
                seen.add(t)
                stack.append(t)
    props = ["trans-labels", "explicit-labels", "trans-acc"]
    if complete and edges:
        props.append("complete")
    if all(det):
        props.append("deterministic")
    if all(det[q] for q in seen):
        props.append("semi-deterministic")
    return props


def to_hoa(aut: LDBA, *, keep_epsilon: bool = False, name: str | None = None) -> str:
    """HOA v1 text of ``aut`` (see the module docstring for the treatment of ε).

    Parameters
    ----------
    aut : LDBA
    keep_epsilon : bool
        Keep ε-edges, labelled with the extra last proposition ``epsilon``.
    name : str, optional
        Written as the ``name:`` header (for example the formula).

    Returns
    -------
    str
        The automaton, ending with ``--END--`` and a newline.
    """
    if EPSILON_AP in aut.aps:
        raise AutomatonError(f"the proposition name {EPSILON_AP!r} is reserved for ε-edges in "
                             f"HOA files; rename that proposition")
    n, m = aut.n_states, aut.n_acc
    aps = list(aut.aps) + ([EPSILON_AP] if keep_epsilon else [])
    edges = [_state_edges(aut, q, keep_epsilon) for q in range(n)]
    lines = ["HOA: v1"]
    if name is not None:
        lines.append(f"name: {_quote(name)}")
    lines += ['tool: "ltlcert"', f"States: {n}", f"Start: {aut.initial}",
              " ".join([f"AP: {len(aps)}"] + [_quote(p) for p in aps]),
              "acc-name: Buchi" if m == 1 else f"acc-name: generalized-Buchi {m}",
              f"Acceptance: {m} " + "&".join(f"Inf({i})" for i in range(m)),
              "properties: " + " ".join(_properties(edges)),
              " ".join([f"{_PART_HEADER}:"] + [str(q) for q in
                                               np.flatnonzero(aut.in_deterministic_part)])]
    if not keep_epsilon and aut.has_epsilon:
        pairs = [f"{q} {p}" for q, succ in enumerate(aut.eps) for p in succ]
        lines.append(" ".join([f"{_COMPOSED_HEADER}:"] + pairs))
    lines.append("--BODY--")
    for q in range(n):
        lines.append(f"State: {q}" + (f" {_quote(aut.name(q))}" if aut.state_names else ""))
        for target, marks, letters in edges[q]:
            acc = " {" + " ".join(str(i) for i in range(m) if marks >> i & 1) + "}" if marks else ""
            lines.append(f"[{guard_to_hoa(cubes_of(letters))}] {target}{acc}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# Input: tokens
# --------------------------------------------------------------------------------------------

@dataclass
class _Tok:
    kind: str  # HEADER STRING INT BOOL IDENT ANAME PUNCT BODY END ABORT EOF
    text: str
    line: int


def _tokenize(text: str, source: str | None) -> list[_Tok]:
    toks: list[_Tok] = []
    i, n, line = 0, len(text), 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c in " \t\r":
            i += 1
        elif text.startswith("/*", i):
            depth, start_line, i = 1, line, i + 2
            while depth and i < n:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    line += text[i] == "\n"
                    i += 1
            if depth:
                raise HOAError("unterminated comment /* ...", start_line, source)
        elif c == '"':
            j, start_line, chars = i + 1, line, []
            while j < n and text[j] != '"':
                if text[j] == "\\" and j + 1 < n:
                    j += 1
                line += text[j] == "\n"
                chars.append(text[j])
                j += 1
            if j >= n:
                raise HOAError('unterminated string: add the closing "', start_line, source)
            toks.append(_Tok("STRING", "".join(chars), start_line))
            i = j + 1
        elif text.startswith("--", i):
            for word, kind in (("--BODY--", "BODY"), ("--END--", "END"), ("--ABORT--", "ABORT")):
                if text.startswith(word, i):
                    toks.append(_Tok(kind, word, line))
                    i += len(word)
                    break
            else:
                raise HOAError(f"unexpected {text[i:i + 10]!r}", line, source)
        elif c in _DIGITS:      # not str.isdigit: it accepts "²", which int() refuses
            j = i
            while j < n and text[j] in _DIGITS:
                j += 1
            if j - i > 1 and c == "0":
                raise HOAError(f"integer {text[i:j]!r} has a leading zero", line, source)
            if j - i > _MAX_DIGITS:     # before int(), whose cost grows with the digits
                raise HOAError(f"integer {text[i:i + 12]}... has {j - i} digits (HOA integers "
                               f"are < 2**31)", line, source)
            toks.append(_Tok("INT", text[i:j], line))
            i = j
        elif c.isalpha() or c in "_@":
            j = i + 1
            while j < n and (text[j].isalnum() or text[j] in "_-."):
                j += 1
            word = text[i:j]
            if c == "@":
                if len(word) == 1:
                    raise HOAError("an alias name needs characters after @", line, source)
                toks.append(_Tok("ANAME", word, line))
            elif j < n and text[j] == ":":
                toks.append(_Tok("HEADER", word, line))
                j += 1
            else:
                toks.append(_Tok("BOOL" if word in ("t", "f") else "IDENT", word, line))
            i = j
        elif c in "[]{}()!&|":
            toks.append(_Tok("PUNCT", c, line))
            i += 1
        else:
            raise HOAError(f"unexpected character {c!r}", line, source)
    toks.append(_Tok("EOF", "", line))
    return toks


# --------------------------------------------------------------------------------------------
# Input: parsed structure
# --------------------------------------------------------------------------------------------

@dataclass
class _Edge:
    target: int
    label: list[_Tok] | None
    marks: tuple[int, ...]
    line: int


@dataclass
class _State:
    line: int
    name: str | None = None
    label: list[_Tok] | None = None
    marks: tuple[int, ...] = ()
    edges: list[_Edge] = field(default_factory=list)


@dataclass
class _Parsed:
    source: str | None
    headers: dict[str, tuple[int, list[_Tok]]] = field(default_factory=dict)
    starts: list[tuple[int, int]] = field(default_factory=list)  # (state, line)
    aliases: list[tuple[str, list[_Tok], int]] = field(default_factory=list)
    states: dict[int, _State] = field(default_factory=dict)


class _Cursor:
    def __init__(self, toks: list[_Tok], source: str | None):
        self.toks, self.i, self.source = toks, 0, source

    def peek(self) -> _Tok:
        tok = self.toks[self.i]
        if tok.kind == "ABORT":
            raise HOAError("the automaton was aborted (--ABORT--)", tok.line, self.source)
        return tok

    def at(self, punct: str) -> bool:
        tok = self.peek()
        return tok.kind == "PUNCT" and tok.text == punct

    def next(self) -> _Tok:
        tok = self.peek()
        self.i += 1
        return tok

    def error(self, message: str, tok: _Tok | None = None) -> HOAError:
        return HOAError(message, (tok or self.peek()).line, self.source)

    def expect(self, kind: str, what: str) -> _Tok:
        tok = self.peek()
        if tok.kind != kind:
            shown = tok.text or "the end of the file"
            raise self.error(f"expected {what}, found {shown!r}", tok)
        return self.next()

    def integer(self, what: str, limit: int = _HOA_INT_LIMIT,
                why: str = "HOA integers are < 2**31") -> int:
        """The next INT token, at most ``limit``; an error names that token's line."""
        tok = self.expect("INT", what)
        value = int(tok.text)
        if value > limit:
            raise self.error(f"{what} {value} is too large ({why})", tok)
        return value

    def state_number(self, what: str) -> int:
        return self.integer(what, MAX_HOA_STATES - 1,
                            f"at most {MAX_HOA_STATES} states are supported")

    def label(self) -> list[_Tok]:
        """Tokens of a ``[label-expr]`` (the opening bracket is next)."""
        self.next()
        toks = []
        while not self.at("]"):
            if self.peek().kind in ("EOF", "BODY", "END", "HEADER"):
                raise self.error("unclosed label: add ']'")
            toks.append(self.next())
        self.next()
        if not toks:
            raise self.error("empty label []")
        return toks

    def acc_sig(self) -> tuple[int, ...]:
        marks = []
        if self.at("{"):
            self.next()
            while not self.at("}"):
                marks.append(self.integer("an acceptance set number"))
            self.next()
        return tuple(marks)


_REPEATABLE = {"Start", "Alias", "properties"}
_HEADER_ITEMS = ("STRING", "INT", "BOOL", "IDENT", "PUNCT", "ANAME")  # what a header takes
_KNOWN_UPPER = {"HOA", "States", "Start", "AP", "Alias", "Acceptance"}


def _parse_structure(text: str, source: str | None) -> _Parsed:
    cur = _Cursor(_tokenize(text, source), source)
    out = _Parsed(source)
    first = cur.peek()
    if first.kind != "HEADER" or first.text != "HOA":
        raise cur.error("a HOA file starts with 'HOA: v1'", first)
    cur.next()
    version = cur.expect("IDENT", "a format version such as v1")
    if not version.text.startswith("v1"):
        raise cur.error(f"unsupported HOA version {version.text!r} (ltlcert reads v1)", version)
    while cur.peek().kind == "HEADER":
        head = cur.next()
        if head.text in out.headers and head.text not in _REPEATABLE:
            raise cur.error(f"header {head.text}: given twice", head)
        if head.text[0].isupper() and head.text not in _KNOWN_UPPER:
            raise cur.error(f"unsupported header {head.text}: (headers starting with an "
                            f"uppercase letter change the meaning of the automaton)", head)
        if head.text == "Start":
            out.starts.append((cur.state_number("a start state"), head.line))
            if cur.at("&"):
                raise cur.error("alternating automata (Start: with &) are not supported")
            continue
        if head.text == "States":
            _parse_states(cur, out, head)
            continue
        if head.text == "Alias":
            alias = cur.expect("ANAME", "an alias name @...")
            toks = []
            while cur.peek().kind not in ("HEADER", "BODY", "EOF", "END"):
                toks.append(cur.next())
            out.aliases.append((alias.text, toks, alias.line))
            continue
        items = []
        while cur.peek().kind in _HEADER_ITEMS:
            items.append(cur.next())
        out.headers[head.text] = (head.line, items)
    cur.expect("BODY", "--BODY--")
    _parse_body(cur, out)
    cur.expect("END", "--END--")
    if cur.peek().kind != "EOF":
        raise cur.error("text after --END--: give one automaton per file")
    return out


def _parse_states(cur: _Cursor, out: _Parsed, head: _Tok) -> None:
    """``States: n``, bounded here so that no n-sized table is ever built for a huge n."""
    count = cur.integer("the number of states", MAX_HOA_STATES,
                        f"at most {MAX_HOA_STATES} states are supported")
    if cur.peek().kind in _HEADER_ITEMS:
        raise cur.error("States: takes one integer", head)
    out.headers["States"] = (head.line, [_Tok("INT", str(count), head.line)])


def _parse_body(cur: _Cursor, out: _Parsed) -> None:
    while cur.peek().kind == "HEADER":
        head = cur.next()
        if head.text != "State":
            raise cur.error(f"expected 'State:' in the body, found {head.text}:", head)
        state = _State(line=head.line)
        if cur.at("["):
            state.label = cur.label()
        number = cur.state_number("a state number")
        if number in out.states:
            raise cur.error(f"state {number} is defined twice", head)
        if cur.peek().kind == "STRING":
            state.name = cur.next().text
        state.marks = cur.acc_sig()
        while cur.peek().kind == "INT" or cur.at("["):
            tok = cur.peek()
            label = cur.label() if cur.at("[") else None
            target = cur.state_number("a target state")
            if cur.at("&"):
                raise cur.error("alternating automata (universal edges with &) are not "
                                "supported")
            state.edges.append(_Edge(target, label, cur.acc_sig(), tok.line))
        out.states[number] = state


# --------------------------------------------------------------------------------------------
# Input: label expressions (shunting-yard, evaluated on letter tables)
# --------------------------------------------------------------------------------------------

def _eval_label(toks: list[_Tok], k: int, aliases: dict[str, np.ndarray],
                source: str | None) -> np.ndarray:
    """Letters (2**k,) bool of a label expression; ``!`` > ``&`` > ``|``."""
    letters = np.arange(1 << k)
    prec = {"|": 1, "&": 2}
    out: list[np.ndarray] = []
    ops: list[str] = []

    def reduce() -> None:
        op = ops.pop()
        if op == "!":
            out[-1] = ~out[-1]
        else:
            r = out.pop()
            out[-1] = (out[-1] & r) if op == "&" else (out[-1] | r)

    expect_operand = True
    for tok in [*toks, _Tok("EOF", "", toks[-1].line)]:
        bad = HOAError(f"unexpected {tok.text or 'end'!r} in a label", tok.line, source)
        if expect_operand:
            if tok.kind == "BOOL":
                out.append(np.full(1 << k, tok.text == "t"))
            elif tok.kind == "INT":
                if int(tok.text) >= k:
                    raise HOAError(f"proposition {tok.text} is out of range: AP: declares {k}",
                                   tok.line, source)
                out.append((letters >> int(tok.text) & 1).astype(bool))
            elif tok.kind == "ANAME":
                if tok.text not in aliases:
                    raise HOAError(f"alias {tok.text} is not defined (define it before use)",
                                   tok.line, source)
                out.append(aliases[tok.text])
            elif tok.text in ("!", "("):
                ops.append(tok.text)
                continue
            else:
                raise bad
            expect_operand = False
        elif tok.text in prec:
            while ops and ops[-1] != "(" and (ops[-1] == "!" or prec[ops[-1]] >= prec[tok.text]):
                reduce()
            ops.append(tok.text)
            expect_operand = True
        elif tok.text == ")":
            while ops and ops[-1] != "(":
                reduce()
            if not ops:
                raise bad
            ops.pop()
        elif tok.kind == "EOF":
            while ops and ops[-1] != "(":
                reduce()
            if ops:
                raise HOAError("unclosed '(' in a label", tok.line, source)
        else:
            raise bad
    return out[0]


# --------------------------------------------------------------------------------------------
# Input: semantic reading
# --------------------------------------------------------------------------------------------

@dataclass
class _Automaton:
    """A generalized Büchi automaton with ε, over letters of ``aps`` (no ``epsilon``)."""

    aps: tuple[str, ...]
    n: int
    starts: list[int]
    m: int
    names: list[str | None]
    # per state: {(target, marks): letters (2**k,) bool}; ε targets; line of each state
    edges: list[dict[tuple[int, int], np.ndarray]]
    eps: list[list[int]]
    lines: list[int]


def _balanced(text: str) -> bool:
    depth = 0
    for c in text:
        depth += {"(": 1, ")": -1}.get(c, 0)
        if depth < 0:
            return False
    return depth == 0


def _acceptance(parsed: _Parsed) -> tuple[int, dict[int, int] | None, int, int]:
    """(m, map declared set → our set or None for 'all accepting', line, number of declared
    sets) of Acceptance:."""
    if "Acceptance" not in parsed.headers:
        raise HOAError("the Acceptance: header is missing", None, parsed.source)
    line, items = parsed.headers["Acceptance"]
    src = parsed.source
    if not items or items[0].kind != "INT":
        raise HOAError("Acceptance: must start with the number of sets", line, src)
    declared = int(items[0].text)
    body = [t.text for t in items[1:]]
    unsupported = HOAError(
        f"unsupported acceptance {' '.join(body)!r}: ltlcert reads generalized Büchi "
        f"(Inf(0)&...&Inf(m-1)), Büchi, t and f", line, src)
    text = "".join(body)
    if text.strip("()") in ("t", "f") and _balanced(text):
        return 1, (None if text.strip("()") == "t" else {}), line, declared
    atoms = re.sub(r"Inf\((\d+)\)", "#", text)
    used = [int(x) for x in re.findall(r"Inf\((\d+)\)", text)]
    # Only Inf(i) atoms joined by & (and grouped by parentheses) may remain.
    bare = atoms.replace("(", "").replace(")", "")
    if not re.fullmatch(r"#(&#)*", bare) or not _balanced(atoms) \
            or any(x >= declared for x in used):
        raise unsupported
    order = sorted(set(used))
    check_acc_sets(len(order), "Acceptance:", lambda msg: HOAError(msg, line, src))
    return len(order), {s: j for j, s in enumerate(order)}, line, declared


def _read(parsed: _Parsed) -> _Automaton:
    src = parsed.source
    ap_names: list[str] = []
    if "AP" in parsed.headers:
        line, items = parsed.headers["AP"]
        if not items or items[0].kind != "INT":
            raise HOAError("AP: must start with the number of propositions", line, src)
        ap_names = [t.text for t in items[1:]]
        if int(items[0].text) != len(ap_names) or any(t.kind != "STRING" for t in items[1:]):
            raise HOAError(f"AP: declares {items[0].text} propositions but lists "
                           f"{len(ap_names)} names", line, src)
        if len(set(ap_names)) != len(ap_names):
            raise HOAError("AP: names must be different", line, src)
        if len(ap_names) > MAX_HOA_APS + (EPSILON_AP in ap_names):
            raise HOAError(f"{len(ap_names)} propositions: at most {MAX_HOA_APS} are supported",
                           line, src)
    K = len(ap_names)
    aliases: dict[str, np.ndarray] = {}
    for name, toks, line in parsed.aliases:
        if name in aliases:
            raise HOAError(f"alias {name} is defined twice", line, src)
        if not toks:
            raise HOAError(f"alias {name} has no definition", line, src)
        aliases[name] = _eval_label(toks, K, aliases, src)
    m, remap, acc_line, n_sets = _acceptance(parsed)
    n = max([*parsed.states, *(s for s, _ in parsed.starts), -1]) + 1
    if "States" in parsed.headers:  # one INT, bounded by _parse_states
        declared = int(parsed.headers["States"][1][0].text)
        for q, state in parsed.states.items():
            if q >= declared:  # blame the State: line, not the header
                raise HOAError(f"state {q} is out of range: States: declares {declared}",
                               state.line, src)
        n = declared
    for s, line in parsed.starts:
        if s >= n:
            raise HOAError(f"start state {s} is out of range", line, src)
    e = ap_names.index(EPSILON_AP) if EPSILON_AP in ap_names else None
    aps = tuple(p for p in ap_names if p != EPSILON_AP)
    k = len(aps)
    if n << k > MAX_HOA_TABLE:     # each bound alone allows 100,000 × 2**16 entries
        raise HOAError(f"{n} states × 2**{k} letters exceed the {MAX_HOA_TABLE:,} entries "
                       f"of a dense transition table", parsed.headers.get("AP", (None,))[0],
                       src)
    # Letter σ over our aps ↔ letter over the declared APs with the ε bit cleared / set.
    sigma = np.arange(1 << k)
    if e is None:
        lift0, lift1 = sigma, None
    else:
        low = sigma & ((1 << e) - 1)
        lift0 = low | ((sigma >> e) << (e + 1))
        lift1 = lift0 | (1 << e)
    auto = _Automaton(aps, n, [s for s, _ in parsed.starts], m, [None] * n,
                      [dict() for _ in range(n)], [[] for _ in range(n)],
                      [acc_line] * n)
    for q, state in sorted(parsed.states.items()):
        auto.names[q], auto.lines[q] = state.name, state.line
        _check_sets(state, n_sets, src)
        _read_state(auto, q, state, K, aliases, remap, lift0, lift1, src)
    return auto


def _check_sets(state: _State, n_sets: int, src) -> None:
    """Acceptance sets must be below Acceptance:'s count (HOA); dropping one would change
    the language silently."""
    for marks, line in [(state.marks, state.line), *((e.marks, e.line) for e in state.edges)]:
        bad = [s for s in marks if s >= n_sets]
        if bad:
            raise HOAError(f"acceptance set {bad[0]} is out of range: Acceptance: declares "
                           f"{n_sets}", line, src)


def _read_state(auto: _Automaton, q: int, state: _State, K: int, aliases, remap, lift0, lift1,
                src) -> None:
    labelled = [edge.label is not None for edge in state.edges]
    state_label = None if state.label is None else _eval_label(state.label, K, aliases, src)
    if state_label is not None and any(labelled):
        raise HOAError(f"state {q} has a state label and labelled edges", state.line, src)
    implicit = state_label is None and not any(labelled) and state.edges
    if implicit and len(state.edges) != 1 << K:
        raise HOAError(f"state {q} has {len(state.edges)} unlabelled edges; implicit labels "
                       f"need exactly 2**{K} = {1 << K}", state.line, src)
    for index, edge in enumerate(state.edges):
        if edge.target >= auto.n:
            raise HOAError(f"edge target {edge.target} is out of range", edge.line, src)
        if remap is None:
            marks = 1  # acceptance t: every edge accepting
        else:  # state marks belong to every outgoing edge; unused sets are dropped
            marks = sum({1 << remap[s] for s in (*state.marks, *edge.marks) if s in remap})
        if edge.label is not None:
            table = _eval_label(edge.label, K, aliases, src)
        elif state_label is not None:
            table = state_label
        elif implicit:
            table = np.arange(1 << K) == index
        else:
            # Unlabelled edges among labelled ones: Owl's ε-edges.
            _add_eps(auto, q, edge, marks, src)
            continue
        letters = table[lift0]
        if lift1 is not None and table[lift1].any():
            if not table[lift1].all():
                raise HOAError(f"the label of an ε-edge of state {q} depends on other "
                               f"propositions than epsilon", edge.line, src)
            _add_eps(auto, q, edge, marks, src)
        if letters.any():
            key = (edge.target, marks)
            group = auto.edges[q]
            group[key] = group[key] | letters if key in group else letters


def _add_eps(auto: _Automaton, q: int, edge: _Edge, marks: int, src) -> None:
    if marks and edge.marks:
        raise HOAError(f"ε-edge {q} → {edge.target} carries acceptance marks", edge.line, src)
    if edge.target not in auto.eps[q]:
        auto.eps[q].append(edge.target)


def read_hoa(path) -> LDBA:
    """:func:`from_hoa` of a file of at most :data:`MAX_HOA_BYTES` bytes of UTF-8 (checked
    before reading); HOAError naming the file otherwise."""
    from ltlcert.inputs import read_text

    name = str(path)
    return from_hoa(read_text(path, MAX_HOA_BYTES, lambda m: HOAError(m, source=name)), name)


def from_hoa(text: str, source: str | None = None) -> LDBA:
    """Read a HOA v1 automaton into an equivalent LDBA (Definition 2 of the paper).

    Files written by :func:`to_hoa` come back exactly (the ``ltlcert-*`` headers). Any other
    limit-deterministic automaton is converted: the deterministic part Q_D is the largest set
    of states closed under successors on which the automaton is deterministic and has no ε;
    when every accepting edge and ε-edge leads into it, the rest is made deterministic by the
    subset construction; a letter edge n -L-> d from a subset into Q_D (marks M) becomes an
    ε-edge to a fresh Q_D state that reads L into d with marks M (and every other letter into
    a rejecting sink); start states in Q_D are reached by ε from a fresh initial state.
    Missing edges go to rejecting sinks. State-based marks are moved to outgoing edges.
    Otherwise (an automaton that is not semi-deterministic) an ε-free input is
    semi-determinised by the breakpoint construction (see ``_Breakpoint``; one acceptance set),
    and an input with ε-edges is refused.

    Raises
    ------
    HOAError
        With the 1-based line of the problem for any malformed or unsupported input.
    """
    if len(text) > MAX_HOA_BYTES:
        raise HOAError(f"the text has {len(text)} characters; at most {MAX_HOA_BYTES} are "
                       f"read", None, source)
    parsed = _parse_structure(text, source)
    auto = _read(parsed)
    if _PART_HEADER in parsed.headers:
        aut = _exact_ldba(auto, parsed)
    else:
        aut = _general_ldba(auto, source)
    try:
        check_ldba(aut)
    except AutomatonError as err:  # pragma: no cover - the constructions guarantee this
        raise HOAError(f"the automaton read is not an LDBA: {err}", None, source) from err
    return aut


def _ints(items: list[_Tok], line: int, header: str, src) -> list[int]:
    if any(t.kind != "INT" for t in items):
        raise HOAError(f"{header}: takes state numbers only", line, src)
    return [int(t.text) for t in items]


def _table_row(auto: _Automaton, q: int, keep, src) -> tuple[np.ndarray, np.ndarray]:
    """next/marks rows of q from its edges whose target satisfies ``keep``; must be total."""
    L = 1 << len(auto.aps)
    nxt = np.full(L, -1, dtype=np.int64)
    marks = np.zeros(L, dtype=np.int64)
    for (target, mk), letters in auto.edges[q].items():
        if not keep(target):
            continue
        if (nxt[letters] >= 0).any():
            raise HOAError(f"state {q} has two edges on one letter in its part",
                           auto.lines[q], src)
        nxt[letters], marks[letters] = target, mk
    if (nxt < 0).any():
        raise HOAError(f"state {q} has no edge on letter {int(np.argmax(nxt < 0))} in its part",
                       auto.lines[q], src)
    return nxt, marks


def _exact_ldba(auto: _Automaton, parsed: _Parsed) -> LDBA:
    """Rebuild an LDBA written by :func:`to_hoa` (partition and composed ε from headers)."""
    src = parsed.source
    line, items = parsed.headers[_PART_HEADER]
    det = np.zeros(auto.n, dtype=bool)
    for q in _ints(items, line, _PART_HEADER, src):
        if q >= auto.n:
            raise HOAError(f"{_PART_HEADER}: state {q} is out of range", line, src)
        det[q] = True
    eps = [list(e) for e in auto.eps]
    composed: list[list[int]] = [[] for _ in range(auto.n)]
    if _COMPOSED_HEADER in parsed.headers:
        cline, citems = parsed.headers[_COMPOSED_HEADER]
        pairs = _ints(citems, cline, _COMPOSED_HEADER, src)
        if len(pairs) % 2 or any(x >= auto.n for x in pairs):
            raise HOAError(f"{_COMPOSED_HEADER}: takes pairs of states in range", cline, src)
        for q, p in zip(pairs[::2], pairs[1::2]):
            composed[q].append(p)
            eps[q].append(p)
    if len(auto.starts) != 1:
        raise HOAError(f"an ltlcert LDBA has one start state, found {len(auto.starts)}",
                       line, src)
    L, m = 1 << len(auto.aps), auto.m
    nxt = np.zeros((auto.n, L), dtype=np.int64)
    bits = np.zeros((auto.n, L), dtype=np.int64)
    for q in range(auto.n):
        if det[q] and any(not det[t] for t, _ in auto.edges[q]):
            raise HOAError(f"state {q} of {_PART_HEADER}: has an edge out of that part",
                           auto.lines[q], src)
        same = (lambda t, d=det[q]: det[t] == d)
        nxt[q], bits[q] = _table_row(auto, q, same, src)
    for q in range(auto.n):
        into_d = {(t, mk): letters for (t, mk), letters in auto.edges[q].items()
                  if det[t] and not det[q]}
        expected: dict[tuple[int, int], np.ndarray] = {}
        for p in composed[q]:
            for s in range(L):
                key = (int(nxt[p, s]), int(bits[p, s]))
                expected.setdefault(key, np.zeros(L, dtype=bool))[s] = True
        if set(into_d) != set(expected) or any(
                not np.array_equal(into_d[key], expected[key]) for key in into_d):
            raise HOAError(f"the edges of state {q} into the deterministic part do not match "
                           f"its ε-edges in {_COMPOSED_HEADER}:", auto.lines[q], src)
    acc = (bits[None, :, :] >> np.arange(m)[:, None, None] & 1).astype(bool)
    names = None if all(x is None for x in auto.names) else tuple(
        x if x is not None else str(q) for q, x in enumerate(auto.names))
    aut = LDBA(auto.aps, auto.starts[0], nxt, acc, tuple(tuple(e) for e in eps), det, names)
    try:
        check_ldba(aut)
    except AutomatonError as err:
        raise HOAError(f"not a valid LDBA despite {_PART_HEADER}: {err}", line, src) from err
    return aut


def _deterministic_part(auto: _Automaton) -> np.ndarray:
    """The largest successor-closed set of deterministic states without ε (bool (n,))."""
    n = auto.n
    ok = np.ones(n, dtype=bool)
    preds: list[set[int]] = [set() for _ in range(n)]
    for q in range(n):
        cover = np.zeros(1 << len(auto.aps), dtype=np.int64)
        for (t, _), letters in auto.edges[q].items():
            cover += letters
            preds[t].add(q)
        if auto.eps[q] or (cover > 1).any():
            ok[q] = False
    stack = list(np.flatnonzero(~ok))
    while stack:
        for p in preds[stack.pop()]:
            if ok[p]:
                ok[p] = False
                stack.append(p)
    return ok


def _semi_deterministic_violation(auto: _Automaton, det: np.ndarray) -> tuple[str, int] | None:
    """Why the automaton is not limit-deterministic with Q_D ⊇ ``det`` (message, line)."""
    for q in range(auto.n):
        for t in auto.eps[q]:
            if not det[t]:
                return (f"not limit-deterministic: the ε-edge {q} → {t} leads to a state that "
                        f"is not in a deterministic part", auto.lines[q])
        for (t, mk) in auto.edges[q]:
            if mk and not det[t]:
                return (f"not limit-deterministic: state {t}, reached by an accepting edge of "
                        f"state {q}, has a nondeterministic future", auto.lines[q])
    return None


def _general_ldba(auto: _Automaton, src) -> LDBA:
    det = _deterministic_part(auto)
    problem = _semi_deterministic_violation(auto, det)
    if problem is None:
        return _SubsetCopies(auto, det, src).build()
    if any(auto.eps):
        message, line = problem
        raise HOAError(message + " (automata with ε must be limit-deterministic already)",
                       line, src)
    return _Breakpoint(auto, src).build()


class _Builder:
    """Explores the states of a new LDBA, each named by a hashable descriptor tuple.

    Subclasses define ``start()``, ``expand(desc) -> (next row, marks row, ε-targets)``,
    ``describe(desc)`` and ``n_acc``; descriptors whose first item is "N" form Q_N.
    """

    n_acc: int

    def __init__(self, auto: _Automaton, src):
        self.auto, self.src = auto, src
        self.L = 1 << len(auto.aps)
        self.index: dict[tuple, int] = {}
        self.order: list[tuple] = []

    def get(self, desc: tuple) -> int:
        if desc not in self.index:
            if len(self.order) >= MAX_HOA_STATES:
                raise HOAError(f"reading this automaton needs more than {MAX_HOA_STATES} "
                               f"states", None, self.src)
            self.index[desc] = len(self.order)
            self.order.append(desc)
        return self.index[desc]

    def name(self, q: int) -> str:
        x = self.auto.names[q]
        return x if x is not None else str(q)

    def names(self, states) -> str:
        return "{" + ",".join(self.name(q) for q in sorted(states)) + "}"

    def build(self) -> LDBA:
        initial = self.get(self.start())
        rows, marks, eps = [], [], []
        done = 0
        while done < len(self.order):
            nxt, mk, ep = self.expand(self.order[done])
            rows.append(nxt)
            marks.append(mk)
            eps.append(tuple(ep))
            done += 1
        n, m = len(self.order), self.n_acc
        bits = np.array(marks, dtype=np.int64).reshape(n, self.L)
        acc = (bits[None] >> np.arange(m)[:, None, None] & 1).astype(bool)
        part = np.array([d[0] != "N" for d in self.order])
        names = tuple(self.describe(d) for d in self.order)
        return LDBA(self.auto.aps, initial, np.array(rows, dtype=np.int64).reshape(n, self.L),
                    acc, tuple(eps), part, names)

    def successors(self, q: int) -> list[list[tuple[int, int]]]:
        """For each letter, the (target, marks) pairs of q's edges."""
        out: list[list[tuple[int, int]]] = [[] for _ in range(self.L)]
        for key, letters in self.auto.edges[q].items():
            for s in np.flatnonzero(letters):
                out[s].append(key)
        return out


class _SubsetCopies(_Builder):
    """Subset construction on Q_N and copies of letter edges into Q_D (see from_hoa)."""

    def __init__(self, auto: _Automaton, det: np.ndarray, src):
        super().__init__(auto, src)
        self.det, self.n_acc = det, auto.m

    def start(self) -> tuple:
        auto, det = self.auto, self.det
        start_n = frozenset(s for s in auto.starts if not det[s])
        self.start_d = sorted({s for s in auto.starts if det[s]})
        if not start_n and len(self.start_d) == 1:
            return ("D", self.start_d[0])
        return ("N", start_n, bool(self.start_d))

    def describe(self, desc: tuple) -> str:
        if desc[0] == "D":
            return self.name(desc[1])
        if desc[0] == "sink":
            return "sink"
        if desc[0] == "copy":
            _, target, table, _ = desc
            letters = np.frombuffer(table, dtype=bool)
            return f"[{guard_to_string(cubes_of(letters), self.auto.aps)}]→{self.name(target)}"
        _, subset, tagged = desc
        if len(subset) == 1 and not tagged:
            return self.name(next(iter(subset)))
        return ("init" if tagged else "") + self.names(subset)

    def expand(self, desc: tuple) -> tuple[list[int], list[int], list[int]]:
        L, auto = self.L, self.auto
        if desc[0] == "sink":
            return [self.index[desc]] * L, [0] * L, []
        if desc[0] in ("D", "copy"):
            nxt, mk = [-1] * L, [0] * L
            if desc[0] == "D":
                items = auto.edges[desc[1]].items()
            else:
                _, target, table, marks = desc
                items = [((target, marks), np.frombuffer(table, dtype=bool))]
            for (t, m), letters in items:
                succ = self.get(("D", t))
                for s in np.flatnonzero(letters):
                    nxt[s], mk[s] = succ, m
            if -1 in nxt:
                sink = self.get(("sink",))
                nxt = [sink if x < 0 else x for x in nxt]
            return nxt, mk, []
        _, subset, tagged = desc
        succ_sets = [set() for _ in range(L)]
        eps: list[int] = []
        for q in sorted(subset):
            for (t, m), letters in sorted(auto.edges[q].items()):
                if self.det[t]:
                    eps.append(self.get(("copy", t, letters.tobytes(), m)))
                else:
                    for s in np.flatnonzero(letters):
                        succ_sets[s].add(t)
            eps.extend(self.get(("D", t)) for t in auto.eps[q])
        if tagged:
            eps.extend(self.get(("D", t)) for t in self.start_d)
        nxt = [self.get(("N", frozenset(succ_sets[s]), False)) for s in range(L)]
        return nxt, [0] * L, sorted(set(eps))


class _Breakpoint(_Builder):
    """Semi-determinisation of an arbitrary generalized Büchi automaton without ε.

    Courcoubetis and Yannakakis's breakpoint construction (FOCS 1988; as in Seminator,
    Blahoudek et al., LPAR 2017): Q_N is the subset construction; from a subset P there is an
    ε-edge to ⟨C, {q}, ∅, 0⟩ for each q ∈ P in an accepting SCC C (one whose internal edges
    meet every F_i). ⟨C, R, B, i⟩ reads σ as R' = δ(R, σ) ∩ C and B' = (δ(B, σ) ∪
    δ_{F_i}(R, σ)) ∩ C; when B' = R' level i is complete: i advances (mod m), B' becomes ∅,
    and completing level m−1 is the one accepting edge (the result has m = 1).
    """

    n_acc = 1

    def __init__(self, auto: _Automaton, src):
        super().__init__(auto, src)
        self.succ = [self.successors(q) for q in range(auto.n)]
        self.comp, self.accepting = self._accepting_sccs()

    def _accepting_sccs(self) -> tuple[np.ndarray, set[int]]:
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        auto = self.auto
        pairs = [(q, t) for q in range(auto.n) for t, _ in auto.edges[q]]
        rows, cols = (np.array(x, dtype=np.int64) for x in zip(*pairs)) if pairs else \
            (np.zeros(0, np.int64), np.zeros(0, np.int64))
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(auto.n, auto.n))
        _, comp = connected_components(graph, directed=True, connection="strong")
        seen = np.zeros(comp.max() + 1 if auto.n else 0, dtype=np.int64)
        inside = np.zeros_like(seen, dtype=bool)
        for q in range(auto.n):
            for t, mk in auto.edges[q]:
                if comp[q] == comp[t]:
                    seen[comp[q]] |= mk
                    inside[comp[q]] = True
        full = (1 << auto.m) - 1
        return comp, {int(c) for c in np.flatnonzero(inside & (seen == full))}

    def start(self) -> tuple:
        return ("N", frozenset(self.auto.starts))

    def expand(self, desc: tuple) -> tuple[list[int], list[int], list[int]]:
        L = self.L
        if desc[0] == "sink":
            return [self.index[desc]] * L, [0] * L, []
        if desc[0] == "N":
            subset = desc[1]
            nxt = [self.get(("N", frozenset(t for q in subset for t, _ in self.succ[q][s])))
                   for s in range(L)]
            eps = sorted({self.get(("B", int(self.comp[q]), frozenset([q]), frozenset(), 0))
                          for q in sorted(subset) if self.comp[q] in self.accepting})
            return nxt, [0] * L, eps
        _, c, R, B, i = desc
        nxt, marks = [], []
        for s in range(L):
            r2 = frozenset(t for q in R for t, _ in self.succ[q][s] if self.comp[t] == c)
            if not r2:
                nxt.append(self.get(("sink",)))
                marks.append(0)
                continue
            b2 = {t for q in B for t, _ in self.succ[q][s] if self.comp[t] == c}
            b2 |= {t for q in R for t, mk in self.succ[q][s] if self.comp[t] == c and mk >> i & 1}
            level, mark = i, 0
            if b2 == r2:
                level, mark, b2 = (i + 1) % self.auto.m, int(i == self.auto.m - 1), set()
            nxt.append(self.get(("B", c, r2, frozenset(b2), level)))
            marks.append(mark)
        return nxt, marks, []

    def describe(self, desc: tuple) -> str:
        if desc[0] == "sink":
            return "sink"
        if desc[0] == "N":
            return self.names(desc[1])
        _, _, R, B, i = desc
        return f"⟨{self.names(R)}, {self.names(B)}, {i}⟩"
