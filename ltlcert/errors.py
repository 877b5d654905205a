"""The exception hierarchy of ltlcert.

Every error a user can cause derives from :class:`LtlcertError`, so the CLI can print it
without a traceback and exit non-zero. Messages name what is wrong and where (a character
position, a line of a file, a config key) and, where possible, how to fix it.
"""

from __future__ import annotations

__all__ = [
    "LtlcertError",
    "LTLSyntaxError",
    "HOAError",
    "DRNError",
    "TranslationLimitError",
    "ConfigError",
    "ModelError",
    "AutomatonError",
    "EnvError",
    "TrainingError",
    "ArchiveMismatchError",
    "DirectoryLockedError",
    "SoundnessError",
]


class LtlcertError(Exception):
    """Base class of every error ltlcert raises on bad input."""


#: Characters of a formula shown on either side of a syntax error's position.
_CONTEXT = 60


class LTLSyntaxError(LtlcertError, ValueError):
    """An LTL formula does not parse.

    ``position`` is the 0-based character offset of the problem in ``text``; the message
    shows the input with a caret under that position.
    """

    def __init__(self, message: str, text: str, position: int):
        self.text = text
        self.position = position
        self.reason = message
        # A window of the text around the position: a formula of a megabyte stays one line.
        start = max(0, position - _CONTEXT)
        shown = text[start:position + _CONTEXT].replace("\n", " ").replace("\t", " ")
        if start:
            shown, start = "..." + shown, start - 3
        if position + _CONTEXT < len(text):
            shown += "..."
        super().__init__(f"{message} at position {position}\n  {shown}\n"
                         f"  {' ' * (position - start)}^")

    def __reduce__(self):
        # Rebuilt from its fields, not from the formatted message: an error raised in a
        # worker process of ``ltlcert reproduce`` must reach the parent intact.
        return type(self), (self.reason, self.text, self.position)


class _LineError(LtlcertError, ValueError):
    """An error in a line-oriented file: names the file (if known) and the 1-based line."""

    kind = "file"

    def __init__(self, message: str, line: int | None = None, source: str | None = None):
        self.line = line
        self.source = source
        self.reason = message
        where = source or f"<{self.kind}>"
        if line is not None:
            where += f", line {line}"
        super().__init__(f"{where}: {message}")

    def __reduce__(self):
        return type(self), (self.reason, self.line, self.source)


class HOAError(_LineError):
    """A HOA (Hanoi Omega-Automata) file is malformed or unsupported."""

    kind = "hoa"


class DRNError(_LineError):
    """A DRN (Storm explicit format) file is malformed or unsupported."""

    kind = "drn"


class TranslationLimitError(LtlcertError):
    """A translation would exceed one of its limits: ``max_states`` (states of an intermediate
    automaton), ``max_work`` (steps), ``max_seconds`` (wall clock), or the proposition and
    nesting bounds; the message names which."""


class ConfigError(LtlcertError, ValueError):
    """A configuration value is missing, unknown or out of range; the message names the key."""


class ModelError(LtlcertError, ValueError):
    """A finite model (MDP, policy, reward vector, solver argument) is invalid."""


class AutomatonError(LtlcertError, ValueError):
    """An automaton violates a structural requirement (for example Definition 2 of the paper)."""


class EnvError(LtlcertError, ValueError):
    """A simulation input (action, state, environment argument) is invalid, e.g. NaN actions."""


class TrainingError(LtlcertError, RuntimeError):
    """Training cannot go on: a policy produced NaN/inf actions, or a run directory holds a
    checkpoint of a different configuration."""


class ArchiveMismatchError(LtlcertError, RuntimeError):
    """A committed result does not reproduce: simulating a committed policy again gives
    another outcome than its committed record."""


class DirectoryLockedError(LtlcertError):
    """An output directory (a training run, a reproduction's work directory) is being
    written by another ltlcert process; ``pid`` is that process (None if it is unknown)."""

    def __init__(self, message: str, path: str | None = None, pid: int | None = None):
        self.path, self.pid = path, pid
        super().__init__(message)

    def __reduce__(self):
        return type(self), (str(self), self.path, self.pid)


class SoundnessError(LtlcertError, RuntimeError):
    """A certificate claims a start state from which the controller fails in simulation:
    a bug in the bounds of ``ltlcert.verify``, never a statistic (``ltlcert certify``)."""
