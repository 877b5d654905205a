"""The committed certificates of the guided trainings (issue 26, item 5: "its certificates").

Each guided results folder with a ``certify/`` directory (``experiments/results/guided/*/``)
holds a float64 zonotope certificate of every member of every policy in its archive, as the
reproduction does (``experiments/scripts/certify_committed.py``); the deployed controller is
float64 (``ltlcert.rl.policy.deployed_policy``), so that is the arithmetic certified. A
certificate's own simulation of the 30 evaluation states (``ltlcert.verify``) fails exactly
where ``ltlcert.rl.evaluate`` in float64 fails (another code path), and every start it
certifies is a success; its ``table.md`` and ``table.json`` are what the script writes.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GUIDED = ROOT / "experiments" / "results" / "guided"
FOLDERS = sorted(p.parent.parent for p in GUIDED.glob("*/certify/table.md"))


def _script():
    path = ROOT / "experiments" / "scripts" / "certify_committed.py"
    spec = importlib.util.spec_from_file_location("certify_committed", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _runs() -> list[tuple[Path, str]]:
    return [(folder, run.name) for folder in FOLDERS
            for run in sorted(p for p in (folder / "archive" / "runs").iterdir() if p.is_dir())]


def test_the_guided_trainings_have_certificates():
    assert (GUIDED / "qbc") in FOLDERS


@pytest.mark.parametrize("folder, run", _runs(),
                         ids=lambda x: x.name if isinstance(x, Path) else str(x))
def test_every_guided_policy_is_certified_by_the_deployed_arithmetic(folder, run):
    """All members of a run are evaluated in one batch: the float64 actor acts member by
    member (``ltlcert.rl.evaluate._float64_actor``), so each row is what a one-member
    evaluation gives, at a third of the closed-loop steps."""
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs import initial_states
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(folder / "archive" / "runs" / run)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    states = initial_states(task.workspace, 30, cfg.evaluation.seed)
    res = evaluate(agent, task, states=states, horizon=cfg.evaluation.horizon,
                   arithmetic="float64")
    assert res.success.shape == (agent.n_members, 30)
    for member in range(agent.n_members):
        path = folder / "certify" / run / f"member{member}" / "zonotopes-float64" / "certify.json"
        assert path.exists(), f"no committed certificate {path.relative_to(ROOT)}"
        cert = json.loads(path.read_text())
        assert cert["arithmetic"] == "float64" and cert["member"] == member
        assert Path(cert["run"]) == (folder / "archive" / "runs" / run).relative_to(ROOT)
        success = res.success[member].astype(bool).tolist()
        starts = cert["starts"]["eval30"]
        assert sorted(starts["failing_indices"]) == [i for i, ok in enumerate(success)
                                                     if not ok], (run, member)
        assert all(success[i] for i in starts["certified_indices"]), (run, member)


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda f: f.name)
def test_guided_certify_table_is_regenerated_from_the_committed_certificates(folder,
                                                                              tmp_path):
    script = _script()
    script.write_table(script.collect(folder / "archive", folder / "certify"), tmp_path)
    for name in ("table.md", "table.json"):
        assert (tmp_path / name).read_bytes() == (folder / "certify" / name).read_bytes(), name
