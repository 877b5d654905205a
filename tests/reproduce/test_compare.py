"""``ltlcert compare``: seed-level verdicts between two reproductions, and its bad input."""

import json
from pathlib import Path

import pytest
from scipy import stats as sps

from ltlcert.cli import main
from ltlcert.errors import ConfigError
from ltlcert.reproduce.compare import compare_summaries, comparison_markdown, load_summary

COMMITTED = Path(__file__).resolve().parents[2] / "experiments/results/summary.json"


def _entry(rates, large=None):
    e = {"success_per_seed": list(rates)}
    if large:
        e.update(success_1000_successes=large[0], success_1000_trials=large[1])
    return e


def _summary(path, **configs):
    path.write_text(json.dumps({"schema": "ltlcert.summary/1", **configs}))
    return path


def test_verdicts_follow_the_welch_interval():
    base = {"c": {"uniform": _entry([0.1, 0.2, 0.15], (150, 3000)),
                  "fixed": _entry([0.9, 0.95, 1.0])},
            "d": {"uniform": _entry([0.5, 0.7, 0.6]), "fixed": _entry([0.5])}}
    cand = {"c": {"uniform": _entry([0.9, 0.95, 1.0], (2850, 3000)),
                  "fixed": _entry([0.1, 0.2, 0.15])},
            "d": {"uniform": _entry([0.4, 0.8, 0.6]), "fixed": _entry([0.9])},
            "e": {"uniform": _entry([1.0, 1.0])}}
    found, alone = compare_summaries(base, cand)
    rows = {(r["config"], r["method"]): r for r in found}
    up, down = rows["c", "uniform"], rows["c", "fixed"]
    assert up["verdict"] == "higher" and up["welch_ci"][0] > 0
    assert down["verdict"] == "lower" and down["welch_ci"][1] < 0
    assert up["difference"] == pytest.approx(0.8)
    # the independent reference: scipy's Welch test gives the same interval
    t = sps.ttest_ind([0.9, 0.95, 1.0], [0.1, 0.2, 0.15], equal_var=False)
    lo, hi = t.confidence_interval(0.95)
    assert up["welch_ci"] == pytest.approx([lo, hi])
    assert up["mann_whitney_p_two_sided"] == pytest.approx(0.1)     # 2 / C(6, 3)
    assert up["large_set"]["difference"] == pytest.approx(2700 / 3000)
    assert rows["d", "uniform"]["verdict"] == "no seed-level difference"
    assert rows["d", "fixed"]["verdict"] == "too few seeds"       # one seed a side
    assert ("e", "uniform") not in rows and alone == ["e/uniform"]   # candidate only
    md = comparison_markdown(list(rows.values()), ["R_p", "potential"], alone)
    assert md.endswith("Not compared (evaluated by one side only): e/uniform.")
    assert "| c | ours | 15.0 ± 5.0 (3) | 95.0 ± 5.0 (3) | +80.0 |" in md
    assert "| d | standard | 50.0 (1) | 90.0 (1) |" in md


def test_disjoint_summaries_are_an_error():
    with pytest.raises(ConfigError, match="share no config"):
        compare_summaries({"a": {}}, {"b": {}})


def test_committed_summary_against_itself_finds_no_difference():
    s = load_summary(COMMITTED)
    rows, alone = compare_summaries(s, s)
    assert not alone and rows and all(r["difference"] == 0 for r in rows)
    assert {r["verdict"] for r in rows} <= {"no seed-level difference", "too few seeds"}


def test_cli_writes_both_files_and_names_bad_input(tmp_path, capsys):
    a = _summary(tmp_path / "a.json", c={"uniform": _entry([0.1, 0.2, 0.3])})
    b = _summary(tmp_path / "b.json", c={"uniform": _entry([0.7, 0.8, 0.9])})
    assert main(["compare", str(a), str(b), "--labels", "old", "new",
                 "--out", str(tmp_path / "out")]) == 0
    data = json.loads((tmp_path / "out/comparison.json").read_text())
    assert data["schema"] == "ltlcert.comparison/1" and data["rows"][0]["verdict"] == "higher"
    assert "# new against old" in (tmp_path / "out/comparison.md").read_text()
    assert "| c | ours |" in capsys.readouterr().out
    (tmp_path / "junk.json").write_text("{")
    (tmp_path / "other.json").write_text('{"schema": "ltlcert.audit/1"}')
    for bad, message in ((tmp_path / "missing.json", "cannot read"),
                         (tmp_path / "junk.json", "not valid JSON"),
                         (tmp_path / "other.json", "not a summary.json")):
        assert main(["compare", str(a), str(bad)]) == 2
        err = capsys.readouterr().err
        assert message in err and str(bad) in err and "Traceback" not in err


# -- issue 29, item 11: malformed summaries are one line naming the field, never a traceback
@pytest.mark.parametrize("entry, message", [
    ({"success_per_seed": ["x"]}, "example1.uniform.success_per_seed: must be a list of rates"),
    ({"success_per_seed": [None]}, "success_per_seed: must be a list of rates"),
    ({"success_per_seed": [1.5]}, "success_per_seed: must be a list of rates"),
    ({"success_per_seed": [-3]}, "success_per_seed: must be a list of rates"),
    ({"success_per_seed": "0.5"}, "success_per_seed: must be a list of rates"),
    ({"success_per_seed": [0.5], "success_1000_successes": 9, "success_1000_trials": 5},
     "successes ≤ trials"),
    ({"success_per_seed": [0.5], "success_1000_successes": "9", "success_1000_trials": 50},
     "success_1000_successes: must be a nonnegative integer"),
    ([0.5], "example1.uniform: must be an object, got list"),
])
def test_malformed_summary_entries_are_refused(tmp_path, capsys, entry, message):
    good = _summary(tmp_path / "a.json", example1={"uniform": _entry([0.1, 0.2])})
    bad = _summary(tmp_path / "b.json", example1={"uniform": entry})
    assert main(["compare", str(good), str(bad)]) == 2     # a traceback before the fix
    err = capsys.readouterr().err
    assert message in err and "b.json" in err and len(err.splitlines()) == 1, err


def test_nan_rates_and_list_entries_are_refused(tmp_path, capsys):
    good = _summary(tmp_path / "a.json", example1={"uniform": _entry([0.1, 0.2])})
    nan = tmp_path / "nan.json"
    nan.write_text('{"schema": "ltlcert.summary/1", "example1": {"uniform": '
                   '{"success_per_seed": [NaN, 0.5]}}}')
    listed = _summary(tmp_path / "l.json", example1=[{"uniform": _entry([0.1])}])
    for bad, message in ((nan, "success_per_seed: must be a list of rates"), (listed, "'example1' must be an "
                                                                    "object of methods")):
        assert main(["compare", str(good), str(bad)]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.splitlines()) == 1, err
