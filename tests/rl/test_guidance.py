"""Guidance by the exact solution of the grid abstraction (ltlcert.rl.guidance, ltlcert.rl.levers):
the potential against the exact values, shaping invariance on finite MDPs, the env's shaping
term, the episode rule, the recurrence criterion and the training levers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlcert.config import load_config
from ltlcert.errors import ConfigError
from ltlcert.rl import guidance as guidance_mod
from ltlcert.rl.guidance import build_guidance, guidance_key

SMALL = {"guidance.grid": [8, 8, 6], "guidance.hold": 3, "guidance.shaping": 1.0}


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLCERT_CACHE", str(tmp_path / "cache"))
    guidance_mod._MEMORY.clear()


def _cfg(name="example1", **extra):
    return load_config(f"experiments/{name}.toml", {**SMALL, **extra})


def _objective(cfg, gamma):
    """The trained objective on the unpruned product, solved independently by value iteration."""
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.episodes import trained_objective
    from ltlcert.certify.paper import config_instance
    from ltlcert.mdp.solve import solve_discounted

    g = cfg.guidance
    inst, ab = config_instance(cfg, Grid(*g.grid, bounds=tuple(cfg.workspace.bounds)),
                               hold=g.hold, prune=False)
    obj = trained_objective(inst, _task(cfg), cfg.episode, gamma ** g.hold)
    vi = solve_discounted(obj.mdp, obj.reward, gamma ** g.hold, method="vi", tol=1e-9)
    return inst, ab, vi.values[:-1]


def _task(cfg):
    from ltlcert.config import build_task

    return build_task(cfg)


# -- the table ------------------------------------------------------------------------------
def test_potential_at_cell_centres_is_the_exact_value():
    cfg = _cfg()
    table = build_guidance(cfg, 0.99, cache=False)
    inst, ab, vi_values = _objective(cfg, 0.99)
    prod = inst.prod
    trap = np.asarray(_task(cfg).annotated.trap)[prod.state_q]
    phi = table.potential(ab.centres[prod.state_s], prod.state_q, prod.state_v)
    # policy iteration (the table) against value iteration (the witness), at every state
    np.testing.assert_allclose(phi, np.where(trap, 0.0, vi_values), atol=1e-6)
    assert np.ptp(phi) > 10        # not a constant: the values rank the states


def _reference_potential(table, x, y, th, q, v):
    """Scalar trilinear interpolation between cell centres (periodic θ, clamped x, y)."""
    g = table.grid
    vals = table.values[v, q]
    d = g.steps

    def axis(u, lo, step, n, periodic):
        f = (u - lo) / step - 0.5
        if periodic:
            i = math.floor(f)
            return [(i % n, 1 - (f - i)), ((i + 1) % n, f - i)]
        f = min(max(f, 0.0), n - 1.0)
        i = min(int(math.floor(f)), n - 2)
        return [(i, 1 - (f - i)), (i + 1, f - i)]

    total = 0.0
    for i, wi in axis(x, g.bounds[0], d[0], g.nx, False):
        for j, wj in axis(y, g.bounds[2], d[1], g.ny, False):
            for k, wk in axis(th, -math.pi, d[2], g.nt, True):
                total += wi * wj * wk * vals[i, j, k]
    return total


@settings(max_examples=60)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-3.14159, 3.14159),
                          st.integers(0, 2)), min_size=1, max_size=20))
def test_trilinear_against_scalar_reference(points):
    table = build_guidance(_cfg(), 0.99)
    s = np.array([p[:3] for p in points])
    q = np.array([p[3] for p in points])
    v = np.ones(len(points), dtype=np.int64)
    got = table.potential(s, q, v)
    want = [_reference_potential(table, *p[:3], p[3], 1) for p in points]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_cache_key_and_disk_cache():
    cfg = _cfg()
    first = build_guidance(cfg, 0.99)
    guidance_mod._MEMORY.clear()
    again = build_guidance(cfg, 0.99)               # from disk
    assert again is not first and again.key == first.key
    np.testing.assert_array_equal(again.values, first.values)
    np.testing.assert_array_equal(again.actions, first.actions)
    assert guidance_key(cfg, 0.99) != guidance_key(cfg, 0.98)
    assert guidance_key(cfg, 0.99) != guidance_key(_cfg(**{"guidance.grid": [8, 8, 4]}), 0.99)
    # the name, the training budget and the levers do not change the solved table
    assert guidance_key(cfg, 0.99) == guidance_key(
        _cfg(**{"training.steps": 7, "guidance.explore": 0.5}), 0.99)


def test_controller_reaches_the_goal_on_the_car():
    """The abstraction controller (nearest cell) drives the continuous car to success."""
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.envs.workspace import initial_states

    cfg = load_config("experiments/example1.toml", {"guidance.grid": [20, 20, 12],
                                                    "guidance.shaping": 1.0})
    task = _task(cfg)
    table = build_guidance(cfg, 0.99)
    env = ProductEnv(task, 10, q_init="fixed", max_steps=600, auto_reset=False)
    env.reset(states=initial_states(task.workspace, 10, 0), q=task.ldba.initial)
    done = np.zeros(10, bool)
    for _ in range(600):
        _, _, term, _, info = env.step(table.action(env.state, env.q, env.v))
        done |= info["round"]
        assert not info["trap"].any()
    assert done.mean() >= 0.9


# -- shaping invariance ----------------------------------------------------------------------
@settings(max_examples=40)
@given(st.integers(2, 30), st.integers(0, 10_000), st.floats(0.5, 0.99),
       st.booleans())
def test_shaping_keeps_the_optimal_policies(n, seed, gamma, per_choice):
    """Ng et al. (1999): with r' = r + Γ P Φ − Φ the optimal values are v* − Φ and a policy
    optimal for r' is optimal for r — also with a per-choice discount Γ (Theorem C's)."""
    from ltlcert.certify.episodes import shape_rewards
    from ltlcert.certify.exact import optimal_policy, policy_values
    from ltlcert.mdp.generate import random_mdp

    rng = np.random.default_rng(seed)
    mdp = random_mdp(n, choices=(1, 3), seed=rng)
    r = rng.normal(0, 5, mdp.n_choices)
    disc = rng.uniform(0.3, gamma, mdp.n_choices) if per_choice else gamma
    phi = rng.normal(0, 20, n)
    base = optimal_policy(mdp, r, disc)
    shaped = optimal_policy(mdp, shape_rewards(mdp, r, disc, phi), disc)
    np.testing.assert_allclose(shaped.values, base.values - phi, atol=1e-6)
    np.testing.assert_allclose(policy_values(mdp, shaped.policy, r, disc), base.values,
                               atol=1e-6)


def test_audit_with_guidance_changes_no_row():
    """``ltlcert audit --guidance``: the lure example 3 case 1 fails where R_p fails, with
    or without the guidance shaping."""
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.paper import audit_config

    cfg = load_config("experiments/example3_case1.toml", {**SMALL, "episode.on_regress": "ignore"})
    grid = Grid(10, 10, 6, tuple(cfg.workspace.bounds))
    rows = [[(r["fail_all"], r["fail_initial"]) for r in
             audit_config(cfg, [0.9, 0.99], [100.0], grid=grid, hold=3,
                          guidance=g)["sweep"]] for g in (False, True)]
    assert rows[0] == rows[1]


# -- the env ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["paper", "potential"])
def test_env_shaping_term(kind):
    """reward(guided) − reward(unguided) = Γ Ψ(x′)(1 − terminated) − Ψ(x), Ψ = 0 at traps."""
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.guidance import scaled_potential

    extra = {"reward.kind": kind} if kind == "potential" else {}
    cfg = _cfg("example3_case1", **extra, **({"episode.on_regress": "ignore"}
                                             if kind == "potential" else {}))
    task = _task(cfg)
    psi = scaled_potential(build_guidance(cfg, 0.99), 2.5)
    kw = dict(q_init="uniform", max_steps=50, seed=3, end_on_acceptance=True,
              on_regress=cfg.episode.on_regress, gamma=0.99)
    plain, guided = ProductEnv(task, 16, **kw), ProductEnv(task, 16, guidance=psi, **kw)
    rng = np.random.default_rng(0)
    trap = np.asarray(task.annotated.trap)
    for _ in range(120):
        s, q, v = guided.state, guided.q, guided.v
        a = rng.uniform(-1, 1, (16, 2))
        _, r0, t0, _, i0 = plain.step(a)
        _, r1, t1, _, i1 = guided.step(a)
        np.testing.assert_array_equal(t0, t1)
        gain = 0.99 if kind == "paper" else i1["discount"]
        ahead = np.where(t1 | trap[i1["q"]], 0.0, psi(i1["state"], i1["q"], i1["v"]))
        want = gain * ahead - np.where(trap[q], 0.0, psi(s, q, v))
        np.testing.assert_allclose(r1 - r0, want, atol=1e-9)


def test_gym_env_carries_the_guidance_shaping():
    from ltlcert.envs.gym import LtlcertCarEnv

    cfg = _cfg()
    plain = LtlcertCarEnv(config=load_config("experiments/example1.toml"))
    guided = LtlcertCarEnv(config=cfg)
    plain.reset(seed=4)
    guided.reset(seed=4)
    diffs = [guided.step(np.array([0.5, 0.1], np.float32))[1]
             - plain.step(np.array([0.5, 0.1], np.float32))[1] for _ in range(5)]
    assert all(abs(d) > 0 for d in diffs)


# -- episodes that match the guarantee -------------------------------------------------------
def test_end_on_acceptance_refused_for_recurrence():
    from ltlcert.rl.train import train

    cfg = load_config("experiments/example5_patrol.toml", {"episode.end_on_acceptance": True})
    with pytest.raises(ConfigError, match="co-safety"):
        train(cfg, "uniform", steps=5, out_dir=None)


def test_end_on_acceptance_accepted_for_co_safety(tmp_path):
    from ltlcert.rl.train import train

    cfg = load_config("experiments/example1.toml", {"ddpg.learning_starts": 2})
    assert train(cfg, "uniform", steps=5, out_dir=tmp_path / "run").steps == 5


def _rounds_reference(trace, m):
    full, v, n = (1 << m) - 1, (1 << m) - 1, 0
    for step in trace:
        for i, hit in enumerate(step):
            if hit:
                v &= ~(1 << i)
        if v == 0:
            n, v = n + 1, full
    return n


@settings(max_examples=80)
@given(st.integers(1, 3).flatmap(lambda m: st.tuples(st.just(m), st.lists(
    st.lists(st.booleans(), min_size=m, max_size=m), min_size=1, max_size=40))))
def test_completed_rounds_against_reference(case):
    from ltlcert.rl.evaluate import completed_rounds

    m, trace = case
    hits = np.array(trace, dtype=bool)
    assert completed_rounds(hits[None])[0] == _rounds_reference(trace, m)


def test_recurrence_success_needs_three_rounds():
    from ltlcert.rl.evaluate import RECURRENCE_ROUNDS, rounds_needed, success_criterion

    assert rounds_needed(_task(load_config("experiments/example5_patrol.toml"))) == 3
    assert rounds_needed(_task(load_config("experiments/example1.toml"))) is None
    H = 30
    hits = np.zeros((4, H, 2), bool)
    for k in range(4):                      # trace k completes k rounds (a, then b)
        for r in range(k):
            hits[k, 2 * r, 0] = hits[k, 2 * r + 1, 1] = True
    trap = np.zeros((4, H), bool)
    assert success_criterion(hits, trap, RECURRENCE_ROUNDS).tolist() == [False, False, False,
                                                                         True]
    trap[3, -1] = True
    assert not success_criterion(hits, trap, RECURRENCE_ROUNDS)[3]
    # the late-hit criterion would pass a trace that stopped after its rounds: rounds do not
    late = np.zeros((1, H, 2), bool)
    late[0, H - 1] = True
    assert success_criterion(late, np.zeros((1, H), bool)).all()
    assert not success_criterion(late, np.zeros((1, H), bool), RECURRENCE_ROUNDS).any()


# -- levers in training ------------------------------------------------------------------------
def test_explore_probability_decays_and_takes_controller_actions():
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.levers import Guided

    cfg = _cfg(**{"guidance.explore": 0.8, "guidance.explore_steps": 100})
    g = Guided.of(cfg, 0.99)
    assert g.explore_probability(0) == 0.8
    assert g.explore_probability(50) == pytest.approx(0.4)
    assert g.explore_probability(100) == g.explore_probability(10**6) == 0.0
    env = ProductEnv(_task(cfg), 500, seed=1)
    a = np.full((500, 2), 0.123)
    out = g.explore(a, env, 0, np.random.default_rng(0))
    took = (out != 0.123).any(axis=1)
    assert 0.7 < took.mean() < 0.9
    np.testing.assert_array_equal(out[took],
                                  g.table.action(env.state, env.q, env.v)[took])
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    assert g.explore(a, env, 100, rng) is a and rng.bit_generator.state == before


def test_demonstrations_and_mixed_minibatches():
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.buffer import ReplayBuffer
    from ltlcert.rl.levers import Guided, collect_demonstrations

    cfg = _cfg(**{"guidance.demo_steps": 300, "guidance.demo_share": 0.25})
    g = Guided.of(cfg, 0.99)
    env = ProductEnv(_task(cfg), 2, seed=0, guidance=g.potential)
    g.demos = collect_demonstrations(env, g.table, 300, seed=0)
    assert len(g.demos) == 300
    acts = g.demos.data[:, :, env.obs_dim:env.obs_dim + 2].reshape(-1, 2).numpy()
    controls = {tuple(c) for c in g.table.controls.tolist()}
    assert {tuple(a) for a in acts.tolist()} <= controls
    again = collect_demonstrations(env, g.table, 300, seed=0)        # deterministic
    assert torch.equal(again.data, g.demos.data)
    own = ReplayBuffer(2, 50, env.obs_dim, 2)
    own.data.fill_(-7.0)
    own.size = 50
    b = g.sample(own, 64, torch.Generator().manual_seed(0))
    from_demo = (b.obs != -7.0).any(dim=-1)
    assert from_demo.sum(dim=1).tolist() == [16, 16]


def test_warm_start_clones_the_controller():
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.ddpg import DDPG, DDPGConfig
    from ltlcert.rl.levers import Guided, collect_demonstrations

    cfg = _cfg(**{"guidance.demo_steps": 2000, "guidance.demo_share": 0.25,
                  "guidance.bc_steps": 400})
    g = Guided.of(cfg, 0.99)
    env = ProductEnv(_task(cfg), 2, seed=0)
    g.demos = collect_demonstrations(env, g.table, 2000, seed=0)
    agent = DDPG(env.obs_dim, 2, DDPGConfig(), n_members=2, seed=0)
    x = g.demos.data[:, :, :env.obs_dim]
    a = g.demos.data[:, :, env.obs_dim:env.obs_dim + 2].clamp(-0.9, 0.9)
    err = lambda: float(((agent.act(x) - a) ** 2).mean())  # noqa: E731
    before = err()
    g.warm_start(agent, 400, 64, seed=0)
    assert err() < 0.5 * before
    # the target actors start where the cloned actors are
    for t, o in zip(agent.actor_target.tensors(), agent.actor.tensors()):
        assert torch.allclose(t, o, atol=1e-2)


def test_guided_training_resumes_bit_for_bit(tmp_path):
    from ltlcert.rl.train import train

    cfg = _cfg(**{"guidance.explore": 0.5, "guidance.explore_steps": 300,
                  "guidance.demo_steps": 200, "guidance.demo_share": 0.25,
                  "guidance.bc_steps": 20, "ddpg.learning_starts": 50})
    whole = train(cfg, "uniform", steps=300, out_dir=tmp_path / "a", n_seeds=2)
    train(cfg, "uniform", steps=150, out_dir=tmp_path / "b", n_seeds=2)
    resumed = train(cfg, "uniform", steps=300, out_dir=tmp_path / "b", n_seeds=2)
    for x, y in zip(whole.agent.state_dict()["actors"], resumed.agent.state_dict()["actors"]):
        assert torch.equal(x, y)
    assert (tmp_path / "a" / "curves.csv").read_text() == \
        (tmp_path / "b" / "curves.csv").read_text()


def test_every_guidance_key_reaches_its_field():
    """Each [guidance] key lands in the field of its name (a positional constructor once
    shifted explore into bc_weight); and the dict round-trips."""
    from dataclasses import fields

    from ltlcert.config import GuidanceConfig, config_from_dict

    values = {"grid": [12, 10, 8], "hold": 2, "shaping": 0.3, "demo_steps": 17,
              "demo_share": 0.2, "bc_steps": 5, "bc_weight": 0.7, "explore": 0.4,
              "explore_steps": 123}
    assert set(values) == {f.name for f in fields(GuidanceConfig)}
    cfg = _cfg(**{f"guidance.{k}": v for k, v in values.items()})
    for k, v in values.items():
        assert getattr(cfg.guidance, k) == (tuple(v) if k == "grid" else v), k
    assert config_from_dict(cfg.to_dict()).guidance == cfg.guidance


def test_guidance_config_is_validated_and_absent_when_off():
    base = load_config("experiments/example1.toml")
    assert "guidance" not in base.to_dict()
    assert "guidance" in _cfg().to_dict()
    for bad, match in [({"guidance.shaping": -1}, "guidance.shaping"),
                       ({"guidance.grid": [8, 8]}, "guidance.grid"),
                       ({"guidance.demo_share": 0.3}, "go together"),
                       ({"guidance.bc_steps": 10}, "demo_steps"),
                       ({"guidance.explore": 1.5}, "guidance.explore"),
                       ({"guidance.speed": 1}, "unknown key")]:
        with pytest.raises(ConfigError, match=match):
            load_config("experiments/example1.toml", bad)


def test_filtered_cloning_gradient_against_autograd():
    from ltlcert.rl.ddpg import DDPG, Batch

    g = torch.Generator().manual_seed(0)
    S, B = 2, 12
    pi = torch.rand(S, B, 2, generator=g) * 2 - 1
    a = torch.rand(S, B, 2, generator=g) * 2 - 1
    demo = torch.zeros(S, B)
    demo[:, 8:] = 1.0
    q_demo, q_pi = torch.randn(S, B, generator=g), torch.randn(S, B, generator=g)
    batch = Batch(None, a, None, None, None, None, demo=demo)
    got = DDPG._filtered_cloning(batch, pi, q_demo, q_pi, 0.7)
    x = pi.clone().requires_grad_(True)
    keep = demo * (q_demo > q_pi)
    target = a.clamp(-0.9, 0.9)
    loss = 0.7 * ((keep.unsqueeze(-1) * (x - target) ** 2).sum(dim=(1, 2))
                  / demo.sum(dim=1)).sum()
    loss.backward()
    torch.testing.assert_close(got, x.grad)
    assert (got[:, :8] == 0).all()           # own transitions are never cloned


def test_cloning_weight_zero_is_plain_ddpg_and_positive_pulls_to_the_demos():
    from ltlcert.rl.ddpg import DDPG, Batch, DDPGConfig

    def batch():
        g = torch.Generator().manual_seed(1)
        obs = torch.randn(2, 32, 5, generator=g)
        demo = torch.zeros(2, 32)
        demo[:, 16:] = 1.0
        return Batch(obs, torch.full((2, 32, 2), 0.9), torch.ones(2, 32),
                     torch.randn(2, 32, 5, generator=g), torch.zeros(2, 32), torch.zeros(2, 32),
                     demo=demo)

    plain, zero, pulled = (DDPG(5, 2, DDPGConfig(hidden=(8, 8)), n_members=2, seed=0)
                           for _ in range(3))
    for _ in range(50):
        plain.update(batch()._replace(demo=None), metrics=False)
        zero.update(batch(), metrics=False, bc_weight=0.0)
        pulled.update(batch(), metrics=False, bc_weight=50.0)
    assert torch.equal(plain._actors.params, zero._actors.params)
    obs = batch().obs
    gap = lambda agent: float((agent.act(obs) - 0.9).abs().mean())  # noqa: E731
    assert gap(pulled) < gap(plain)


def test_committed_screening_claims():
    """The screening numbers that docs/guidance.md, the README and the screening's README
    state are those of the committed screening.json."""
    from pathlib import Path
    import json

    root = Path(__file__).resolve().parents[2]
    rows = {r["run"]: r for r in json.loads(
        (root / "experiments/results/guided/screen/screening.json").read_text())["runs"]}
    pct = lambda x: f"{100 * x:.1f}%"  # noqa: E731
    docs = (root / "docs/guidance.md").read_text()
    screen = (root / "experiments/results/guided/screen/README.md").read_text()
    for run in ("ex3c1-qbc", "ex3c1-shape", "ex3c1-explore", "ex3c1-demo"):
        assert pct(rows[run]["mean"]) in docs and pct(rows[run]["mean"]) in screen, run
    assert pct(rows["ex3c1-qbc"]["unguided_mean"]) == "20.0%"
    assert max(rows[r]["mean"] for r in rows if r.startswith("ex3c1")) == rows["ex3c1-qbc"]["mean"]
    explore, allthree = rows["patrol-explore"], rows["patrol-all"]
    assert [round(100 * x) for x in explore["success"]] == [67, 90, 0]
    assert pct(explore["mean"]) in docs and pct(explore["mean"]) in screen
    assert sorted(allthree["success"])[:2] == [0.0, 0.0] and round(100 * max(allthree["success"])) == 77
    assert pct(allthree["mean"]) in docs
    assert all(max(rows[r]["success"]) == 0 for r in rows
               if r.startswith("patrol") and r not in ("patrol-all", "patrol-explore"))
    readme = (root / "README.md").read_text()
    assert "| guided exploration (0.5 → 0 by step 200k) | 30, 43, 0% | **67, 90, 0%** |" in readme
    patrol = json.loads((root / "experiments/results/guided/patrol/summary.json").read_text())
    pat = patrol["example5_patrol"]["uniform"]
    claim = f"{100 * pat['success_mean']:.1f} ± {100 * pat['success_std']:.1f}%"
    seeds = ", ".join(f"{100 * x:.1f}" for x in pat["success_per_seed"])
    assert claim == "41.7 ± 39.1%" and claim in readme and claim in docs
    assert f"| patrol | ours | guided exploration | {seeds} | {claim} |" in readme
    full = json.loads((root / "experiments/results/guided/qbc/summary.json").read_text())
    ours = full["example3_case1"]["uniform"]
    claim = f"{100 * ours['success_mean']:.1f} ± {100 * ours['success_std']:.1f}%"
    assert claim == "64.4 ± 12.4%" and claim in readme and claim in docs


def test_committed_full_scale_rows_of_the_readme():
    """Each full-scale row of the README's guided table is what its report's summary.json
    says: the seeds in order and their mean ± std."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    readme = (root / "README.md").read_text()
    rows = {("qbc", "example1"): "| example 1 | ours | the same |",
            ("qbc", "example2"): "| example 2 | ours | the same |",
            ("qbc", "example3_case2"): "| example 3 case 2 | ours | the same |",
            ("qbc", "example3_case1"): "| example 3 case 1 | ours | shaping + demos + warm start "
                                       "+ Q-filter |",
            ("potential", "example3_case1"): "| example 3 case 1 | ours, potential reward | "
                                             "the same |",
            ("potential", "example1"): "| example 1 | ours, potential reward | shaping + "
                                       "demos + warm start + Q-filter |",
            ("potential", "example2"): "| example 2 | ours, potential reward | shaping + "
                                       "demos + warm start + Q-filter |",
            ("potential", "example3_case2"): "| example 3 case 2 | ours, potential reward | "
                                             "the same |",
            ("potential-patrol", "example5_patrol"): "| patrol | ours, potential reward | "
                                                     "guided exploration |"}
    rows[("qbc", "example1", "fixed")] = "| example 1 | standard | the same |"
    rows[("qbc", "example2", "fixed")] = "| example 2 | standard | the same |"
    rows[("qbc", "example3_case1", "fixed")] = "| example 3 case 1 | standard | the same |"
    rows[("qbc", "example3_case2", "fixed")] = "| example 3 case 2 | standard | the same |"
    for key, head in rows.items():
        folder, cfg, method = (*key, "uniform")[:3]
        summary = json.loads((root / "experiments/results/guided" / folder / "summary.json")
                             .read_text())
        s = summary[cfg][method]
        seeds = ", ".join(f"{100 * x:.1f}" for x in s["success_per_seed"])
        claim = f"{100 * s['success_mean']:.1f} ± {100 * s['success_std']:.1f}%"
        assert f"{head} {seeds} | {claim} |" in readme, key
