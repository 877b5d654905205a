"""experiments/scripts/compare_records.py: two archives' evaluation records, state by state."""

import json


def _record(success, first_accept):
    n = len(success)
    return {"success": success, "first_accept": first_accept, "trapped": [0] * n,
            "final_q": [1] * n}


def _job(archive, name, eval_rec, tight_rec):
    path = archive / "jobs/evaluate" / name / "result.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"eval": eval_rec, "tight": tight_rec}))


def test_rates_and_differing_states_of_the_jobs_in_both(tmp_path, capsys, script):
    old, new = tmp_path / "old", tmp_path / "new"
    _job(old, "example3_case1/uniform/s0", _record([1, 0, 1], [5, -1, 7]),
         _record([1, 1], [3, 4]))
    # the same successes, one first accepting step later: a differing state all the same
    _job(new, "example3_case1/uniform/s0", _record([1, 0, 1], [5, -1, 8]),
         _record([0, 1], [-1, 4]))
    _job(new, "example3_case2/fixed/s0", _record([1], [2]), _record([1], [2]))  # new only
    assert script("compare_records").main([str(old), str(new)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[2] == "| example3_case1/uniform/s0 | 66.7% / 100.0% | 66.7% / 50.0% | 1 / 1 |"
    assert len(out) == 3


def test_no_common_job_is_an_error(tmp_path, script):
    old, new = tmp_path / "old", tmp_path / "new"
    _job(old, "example1/fixed/s0", _record([1], [1]), _record([1], [1]))
    _job(new, "example1/fixed/s1", _record([1], [1]), _record([1], [1]))
    assert script("compare_records").main([str(old), str(new)]) == 1
