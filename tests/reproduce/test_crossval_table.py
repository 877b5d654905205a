"""experiments/scripts/crossval_table.py: the README's cross-validation table, seed 0 rows,
read from an archive's crossval jobs."""

import json


def _member(seed, success, rho):
    return {"seed": seed, "ddpg_success": success, "critic_vs_exact_spearman": rho}


def _job(archive, group, initial, map_members, p_star=1.0):
    path = archive / "jobs/crossval" / group / "result.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"status": "ok", "result": {"sets": {
        "initial_states": {"abstraction_controller_success": 1.0, "abstraction_pmax_mean": 1.0,
                           "abstraction_p_star_mean": p_star, "members": initial},
        "map": {"abstraction_controller_success": 0.5, "members": map_members}}}}))


def test_seed_zero_rows_and_the_least_line_from_the_archive(tmp_path, capsys, script):
    archive = tmp_path / "archive"
    _job(archive, "example1/fixed/s0", [_member(0, 23 / 30, 0.9644)], [_member(0, 0.59, None)])
    _job(archive, "example1/fixed/s1-2", [_member(1, 0.5, 0.5), _member(2, 0.5, 0.5)],
         [_member(1, 0.5, 0.5), _member(2, 0.5, 0.5)], p_star=0.25)
    _job(archive, "example1/uniform/s3-5", [_member(3, 1.0, 0.9)], [_member(3, 1.0, 0.9)])
    assert script("crossval_table").main([str(archive)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[2] == "| example 1 standard | 76.7% / 59.0% | 100% / 50.0% | 0.96 / – |"
    assert len(out) == 4          # the uniform group has no seed 0: no row invented
    assert out[3] == ("3 crossval jobs (4 seeds), 30 states: least Pmax 1.000000, least P_π* "
                      "0.250000, least π* success on the car 100%")
