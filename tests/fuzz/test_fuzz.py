"""Fuzzing as a standing test (issue 29): mutated DRN, HOA, TOML, policy.npz, archive records
and summary.json files, each either refused (exit 2, one stderr line, no traceback) or
giving a valid result, within the time bound. The mutations are those of
:mod:`ltlcert.fuzz` (``benchmarks/fuzz_<surface>.py`` runs them for minutes); hypothesis
draws the seeds, derandomized so that CI runs the same inputs every time (about 60 s on two
busy cores; ``LTLCERT_FUZZ_EXAMPLES=k`` multiplies the counts for a longer local run)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ltlcert.fuzz import make_case, run_case

SCALE = int(os.environ.get("LTLCERT_FUZZ_EXAMPLES", "1"))
#: Examples per surface, sized by their cost (an archive case runs a report, ~5 s).
EXAMPLES = {"drn": 20, "hoa": 60, "toml": 8, "npz": 10, "archive": 3, "summary": 30}
#: A case still running after this long is a hang (the translation backstop is 8 s).
BOUND_S = 60


@pytest.mark.parametrize("surface", list(EXAMPLES))
def test_mutated_inputs_are_refused_cleanly_or_valid(surface):
    @settings(max_examples=EXAMPLES[surface] * SCALE, deadline=None, derandomize=True,
              database=None, suppress_health_check=list(HealthCheck))
    @given(seed=st.integers(0, 2 ** 32 - 1))
    def check(seed):
        with tempfile.TemporaryDirectory(prefix=f"fuzz-{surface}-") as tmp:
            outcome = run_case(make_case(surface, seed, Path(tmp)), BOUND_S)
        assert outcome.kind in ("refused", "valid"), (
            f"{surface} seed {seed}: {outcome.kind}: {outcome.detail}\n(replay: python "
            f"benchmarks/fuzz_{surface}.py --seed {seed})")

    check()
