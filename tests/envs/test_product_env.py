"""ProductEnv: hand-made traces for every branch of R_p, V with m = 2, traps, ε-jumps,
batched vs a scalar reference, and the reset streams."""

import math

import numpy as np
import pytest

from ltlcert.envs.product_env import Q_INIT_STRATEGIES, ProductEnv, hash_uniforms
from ltlcert.envs.task import Task
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import EnvError

R_G, R_N, R_D = 50.0, -0.1, -10.0


def make_env(hand, name, n=1, **kw):
    ws, ann = hand(name)
    task = Task(name, ann.ldba, ann, ws, R_G, R_N, R_D)
    kw.setdefault("q_init", "fixed")
    return ProductEnv(task, n, **kw)


def put(env, xy, theta=0.0):
    env.state = np.array([[xy[0], xy[1], theta]], dtype=float)


STOP = np.zeros((1, 2))


def test_example1_trace_every_branch(hand):
    env = make_env(hand, "ex1")
    put(env, (0.0, -2.5))
    obs, r, term, trunc, info = env.step(STOP)          # ∅ at q0: r_n·d(s, a)
    assert r[0] == pytest.approx(R_N * 2.0) and not term[0] and not trunc[0]
    assert info["q"][0] == 0 and not info["marked"][0] and not info["accepting"][0]
    put(env, (-3.0, -3.0))
    _, r, *_, info = env.step(STOP)                       # a at q0: marked edge → r_g
    assert r[0] == R_G and info["q"][0] == 1 and info["label"][0] == 1
    _, r, *_ = env.step(STOP)                             # a at q1: r_n·d(s, b)
    assert r[0] == pytest.approx(R_N * math.hypot(5, 5))
    put(env, (2.5, 2.5))
    _, r, *_, info = env.step(STOP)                       # b at q1: marked → r_g
    assert r[0] == R_G and info["q"][0] == 2 and not info["accepting"][0]
    obs, r, *_, info = env.step(STOP)                     # accepting self-loop of the sink
    assert r[0] == R_G and info["accepting"][0]
    np.testing.assert_array_equal(obs[0, 4:7], [0, 0, 1])
    np.testing.assert_allclose(obs[0, :4], [2.5, 2.5, 1, 0])


def test_label_of_current_state_is_read(hand):
    # Driving into a from outside: the step that enters a still reads ∅ (q' = δ(q, L(s))).
    env = make_env(hand, "ex1")
    put(env, (-1.95, -3.0), theta=np.pi)
    _, r, *_, info = env.step(np.array([[1.0, 0.0]]))
    assert env.state[0, 0] < -2 and info["label"][0] == 0 and info["q"][0] == 0
    assert r[0] == pytest.approx(R_N * 0.05)
    _, r, *_ = env.step(np.array([[1.0, 0.0]]))
    assert r[0] == R_G and env.q[0] == 1


def test_distance_from_next_state(hand):
    env = make_env(hand, "ex1", distance_from="s_next")
    put(env, (0.0, -2.5))
    _, r, *_ = env.step(np.array([[1.0, 0.0]]))           # moves 0.1 away from a
    assert r[0] == pytest.approx(R_N * 2.1)


def test_v_updates_with_two_acceptance_sets(hand):
    env = make_env(hand, "gfab")
    assert env.m == 2 and env.v[0] == 3
    np.testing.assert_array_equal(env.observe()[0, -2:], [1, 1])
    put(env, (0.0, 0.0))
    _, r, *_ = env.step(STOP)                              # ∅: distance to a or b
    assert r[0] == pytest.approx(R_N * math.hypot(2, 2))
    put(env, (-3.0, -3.0))
    obs, r, *_, info = env.step(STOP)                      # a ∈ F_1, V[1] = 1 → r_g
    assert r[0] == R_G and info["accepting"][0] and info["v"][0] == 0b10
    np.testing.assert_array_equal(obs[0, -2:], [0, 1])
    _, r, *_, info = env.step(STOP)                        # a again: V[1] = 0 → not marked
    assert not info["marked"][0] and info["v"][0] == 0b10 and info["accepting"][0]
    assert r[0] == pytest.approx(R_N * math.hypot(5, 5))   # E = {b} under V = (0, 1)
    put(env, (2.5, 2.5))
    obs, r, *_, info = env.step(STOP)                      # b: marked, V all 0 → reset
    assert r[0] == R_G and info["v"][0] == 0b11
    np.testing.assert_array_equal(obs[0, -2:], [1, 1])


# -- episodes end on a completed acceptance round (Algorithm 2, docs/deviations.md) ----------
def test_end_on_acceptance_m1_example1(hand):
    env = make_env(hand, "ex1", end_on_acceptance=True, max_steps=50)
    put(env, (-3.0, -3.0))
    _, r, term, trunc, info = env.step(STOP)               # a at q0: marked, not accepting
    assert r[0] == R_G and info["q"][0] == 1 and not term[0] and not info["round"][0]
    put(env, (2.5, 2.5))
    _, r, term, trunc, info = env.step(STOP)               # b at q1 → q2: still not accepting
    assert r[0] == R_G and info["q"][0] == 2 and not term[0] and not info["accepting"][0]
    obs, r, term, trunc, info = env.step(STOP)             # accepting self-loop: round done
    assert r[0] == R_G and term[0] and not trunc[0] and info["round"][0] and info["reset"][0]
    np.testing.assert_array_equal(info["final_obs"][0, 4:8], [0, 0, 1, 1])  # q2, V reset
    assert env.t[0] == 0 and env.q[0] == 0 and env.v[0] == 1   # auto-reset to q_0
    np.testing.assert_allclose(obs, env.observe())


def test_end_on_acceptance_m1_starting_in_the_sink(hand):
    # q_init = uniform can start in the accepting sink: the episode lasts exactly one step.
    env = make_env(hand, "ex1", n=3, end_on_acceptance=True, max_steps=50)
    env.reset(states=np.array([[0, 0, 0], [4, 4, 0], [-4, 4, 0]]), q=[2, 2, 0])
    _, r, term, trunc, info = env.step(np.zeros((3, 2)))
    assert r[:2].tolist() == [R_G, R_G] and term.tolist() == [True, True, False]
    assert info["episode_step"][:2].tolist() == [1, 1] and env.t.tolist() == [0, 0, 1]


def test_end_on_acceptance_m2_needs_both_sets(hand):
    env = make_env(hand, "gfab", end_on_acceptance=True, max_steps=50)
    put(env, (-3.0, -3.0))
    _, r, term, _, info = env.step(STOP)                   # F_1 visited: V = (0, 1), go on
    assert r[0] == R_G and not term[0] and not info["round"][0] and info["v"][0] == 0b10
    _, r, term, _, info = env.step(STOP)                   # a again: nothing new
    assert not term[0] and not info["round"][0] and info["accepting"][0]
    put(env, (2.5, 2.5))
    _, r, term, trunc, info = env.step(STOP)               # F_2 too: round done → terminated
    assert r[0] == R_G and term[0] and not trunc[0] and info["round"][0]
    assert info["reset"][0] and env.t[0] == 0 and env.v[0] == 0b11


def test_end_on_acceptance_m2_one_edge_in_both_sets(hand):
    # A letter in F_1 ∩ F_2 (a∧b; realisable when the regions overlap) ends the round at once.
    _, ann = hand("gfab")
    ws = Workspace((-5, 5, -5, 5), {"a": (-3.5, -2, -3.5, -2), "b": (-3, 3.5, -3, 3.5)})
    ann = type(ann)(ann.ldba, ann.ldba.acc.copy(), np.zeros(1, bool),
                    ws.realizable_letters(("a", "b")))        # re-annotated over this Σ_W
    task = Task("gfab", ann.ldba, ann, ws, R_G, R_N, R_D)
    env = ProductEnv(task, 1, q_init="fixed", end_on_acceptance=True)
    put(env, (-2.5, -2.5))
    _, r, term, _, info = env.step(STOP)
    assert info["label"][0] == 3 and term[0] and info["round"][0] and r[0] == R_G


def test_without_end_on_acceptance_nothing_ends(hand):
    # The default (and False) keep the infinite-run semantics: rounds end nothing.
    for kw in ({}, {"end_on_acceptance": False}):
        env = make_env(hand, "gfab", max_steps=50, **kw)
        for xy in [(-3.0, -3.0), (2.5, 2.5), (-3.0, -3.0), (2.5, 2.5)]:
            put(env, xy)
            _, r, term, trunc, info = env.step(STOP)
            assert r[0] == R_G and not term[0] and not trunc[0] and not info["reset"][0]
        assert env.t[0] == 4 and info["round"][0]


@pytest.mark.parametrize("q_init", ["fixed", "uniform"])
def test_termination_on_trap_example3_case2(hand, q_init):
    # Case 2: b lies inside c, so being in b means reading c: !c U d is violated → trap.
    env = make_env(hand, "until2", q_init=q_init, max_steps=1)
    put(env, (-3.5, 1.5))
    env.q = np.array([0])
    obs, r, term, trunc, info = env.step(STOP)
    assert r[0] == R_D and term[0] and not trunc[0]        # trap wins over the step limit
    assert info["q"][0] == 2 and info["trap"][0] and info["reset"][0]
    np.testing.assert_array_equal(info["final_obs"][0, 4:7], [0, 0, 1])
    assert env.q[0] in (0, 1) and env.t[0] == 0            # reset to a non-trap state
    assert env.task.workspace.free_mask(env.state[:, :2]).all()
    assert not np.array_equal(obs, info["final_obs"])


@pytest.mark.parametrize("mode", ["ignore", "penalize", "trap"])
def test_regression_example3_case1(hand, mode):
    """b then c: the b-branch is lost and the automaton is back in q0 (no trap). The paper
    pays r_d there ("penalize"), and ends the episode like a trap ("trap")."""
    env = make_env(hand, "phi3", on_regress=mode)
    assert env.task.annotated.sweep.tolist() == [[2, 1, 1, 0]]
    put(env, (-3.5, 1.5))                                  # b at q0: marked → r_g
    _, r, term, _, info = env.step(STOP)
    assert r[0] == R_G and info["q"][0] == 2 and not info["regress"][0] and not term[0]
    put(env, (0.0, 0.0))                                   # c at q2: back to q0
    _, r, term, _, info = env.step(STOP)
    assert info["q"][0] == 0 and info["regress"][0] and not info["trap"][0]
    d_to_d = math.hypot(3.0, 1.5)                          # E(q2) = d
    assert r[0] == {"ignore": pytest.approx(R_N * d_to_d), "penalize": R_D, "trap": R_D}[mode]
    assert term[0] == (mode == "trap")
    if mode != "trap":
        put(env, (-3.5, -2.5))                             # a at q0: progress, no regression
        _, r, term, _, info = env.step(STOP)
        assert r[0] == R_G and info["q"][0] == 1 and not info["regress"][0]


def test_regression_edges_of_the_paper_configs():
    """Only example 3 loses progress (c after b); examples 1 and 2 are chains."""
    from ltlcert.config import build_task, load_config

    found = {}
    for name in ("example1", "example2", "example3_case1"):
        env = ProductEnv(build_task(load_config(f"experiments/{name}.toml")), 1)
        letters = np.asarray(env.task.annotated.letters)
        found[name] = {(int(q), int(env._next[q, s])) for _, q, s in np.argwhere(env._regress)
                       if letters[s]}
        assert not (env._regress & env._marked).any()
    assert found["example1"] == found["example2"] == set()
    assert len(found["example3_case1"]) == 1
    with pytest.raises(EnvError, match="on_regress must be one of"):
        ProductEnv(env.task, 1, on_regress="stop")


def test_until_case1_reaches_d_and_truncates(hand):
    env = make_env(hand, "until1", max_steps=3)
    put(env, (3.5, 2.0))                                   # in d
    _, r, term, trunc, info = env.step(STOP)
    assert r[0] == R_G and info["q"][0] == 1 and not term[0] and not trunc[0]
    _, r, term, trunc, info = env.step(STOP)
    assert r[0] == R_G and info["accepting"][0]
    _, r, term, trunc, info = env.step(STOP)
    assert trunc[0] and not term[0] and info["episode_step"][0] == 3 and info["reset"][0]
    assert env.q[0] == 0 and env.v[0] == 1 and env.t[0] == 0


def test_epsilon_jumps(hand):
    env = make_env(hand, "fga", n=2)
    env.state = np.array([[2.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    env.q = np.array([0, 1])
    idx, tgt, alt = env.epsilon_options()
    assert idx.tolist() == [0] and tgt.tolist() == [1]
    np.testing.assert_array_equal(alt[0, 4:7], [0, 1, 0])
    np.testing.assert_array_equal(alt[0, :4], env.observe()[0, :4])
    with pytest.raises(EnvError, match="no ε-edge from q=1 to q=2"):
        env.apply_epsilon([1], [2])
    obs = env.apply_epsilon(idx, tgt)
    assert env.q.tolist() == [1, 1] and env.v.tolist() == [1, 1] and env.t.tolist() == [0, 0]
    np.testing.assert_array_equal(obs[0, 4:7], [0, 1, 0])
    assert len(env.epsilon_options()[0]) == 0
    _, r, term, *_ = env.step(np.zeros((2, 2)))
    assert r.tolist() == [R_G, R_D] and term.tolist() == [False, True]  # env 1: !a → trap


def test_distance_term_before_an_epsilon_jump_points_to_the_jumps_goal():
    # F G a: q0 (Q_N) progresses only by its ε-edge to the state that loops on a. Before
    # the jump, R_p must pull towards a (E(q0) = E(q1) = {a}), not pay r_n · 0 everywhere.
    from ltlcert.envs.task import make_task

    task = make_task("F G a", Workspace((-5, 5, -5, 5), {"a": (2, 3, 2, 3)}))
    env = ProductEnv(task, 2, q_init="fixed")
    assert env.q.tolist() == [task.ldba.initial] * 2 and task.ldba.eps[task.ldba.initial]
    env.state = np.array([[-2.0, 2.5, 0.0], [0.0, 2.5, 0.0]])   # 4 and 2 left of a
    _, r, *_ = env.step(np.zeros((2, 2)))
    np.testing.assert_allclose(r, [R_N * 4.0, R_N * 2.0])


def test_epsilon_options_empty_without_eps(hand):
    env = make_env(hand, "ex1", n=3)
    idx, tgt, alt = env.epsilon_options()
    assert idx.shape == (0,) and alt.shape == (0, env.obs_dim)


# -- batched vs a scalar reference -----------------------------------------------------------
def ref_car(s, a, dt=0.1):
    """Textbook RK4 on the paper's equations, one car, plain floats."""
    v, phi = max(-1, min(1, a[0])), max(-1, min(1, a[1]))
    g = math.atan(math.tan(phi) / 2)
    f = lambda x: (v * math.cos(g + x[2]) / math.cos(g), v * math.sin(g + x[2]) / math.cos(g),
                   v * math.tan(phi))
    k1 = f(s)
    k2 = f([s[i] + dt / 2 * k1[i] for i in range(3)])
    k3 = f([s[i] + dt / 2 * k2[i] for i in range(3)])
    k4 = f([s[i] + dt * k3[i] for i in range(3)])
    n = [s[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3)]
    th = (n[2] + math.pi) % (2 * math.pi) - math.pi
    return [min(5, max(-5, n[0])), min(5, max(-5, n[1])), th]


def ref_step(ann, ws, s, q, v, a):
    """One product step for one environment, straight from the definitions."""
    ldba = ann.ldba
    names = {p for p, box in ws.regions.items()
             if box.xmin <= s[0] <= box.xmax and box.ymin <= s[1] <= box.ymax}
    sigma = sum(1 << i for i, p in enumerate(ldba.aps) if p in names)
    q2 = int(ldba.next[q, sigma])
    m = ldba.n_acc
    marked = any(ann.b[i, q, sigma] and v >> i & 1 for i in range(m))
    e_cubes = ann.e_cubes(q, v)
    d = float(ws.guard_distance(np.array([s[:2]]), e_cubes, ldba.aps)[0]) if e_cubes else 0.0
    r = R_D if ann.trap[q2] else R_G if marked else R_N * d
    v2 = v
    for i in range(m):
        if ldba.acc[i, q, sigma]:
            v2 &= ~(1 << i)
    v2 = v2 or (1 << m) - 1
    acc = bool(ldba.acc[:, q, sigma].any())
    # A round is complete when e is in every F_i whose bit is still set (V would become 0).
    rnd = all(ldba.acc[i, q, sigma] for i in range(m) if v >> i & 1)
    return ref_car(s, a), q2, v2, r, bool(ann.trap[q2]), acc, rnd


def ref_obs(s, q, v, n, m):
    return [s[0], s[1], math.cos(s[2]), math.sin(s[2])] + [float(i == q) for i in range(n)] + \
        [float(v >> i & 1) for i in range(m)]


#: (state, q, V) from which a round completes at once: in b after a (ex1; the sink then
#: accepts); in b with only F_b pending (gfab); in d (until: the sink); in a in the G a part.
ROUND_STARTS = {"ex1": ([2.75, 2.75, 0.0], 1, 1), "gfab": ([2.75, 2.75, 0.0], 0, 2),
                "until1": ([3.75, 2.25, 0.0], 0, 1), "until2": ([3.75, 2.25, 0.0], 0, 1),
                "fga": ([2.5, 2.5, 0.0], 1, 1)}


@pytest.mark.parametrize("end", [False, True])
@pytest.mark.parametrize("name", ["ex1", "gfab", "until1", "until2", "fga"])
def test_batched_matches_scalar_reference(hand, name, end):
    n_env, steps, horizon = 6, 150, 40
    env = make_env(hand, name, n=n_env, q_init="uniform", max_steps=horizon, seed=3,
                   end_on_acceptance=end)
    ann, ws = env.task.annotated, env.task.workspace
    rng = np.random.default_rng(7)
    # Env 0 starts where an acceptance round completes within two steps, for every automaton
    # (random starts in the free workspace never complete one for gfab or fga), so that the
    # round bookkeeping is checked against the reference for each of them.
    env.state[0], env.q[0], env.v[0] = ROUND_STARTS[name]
    refs = [[list(env.state[i]), int(env.q[i]), int(env.v[i]), 0] for i in range(n_env)]
    rounds = 0
    for _ in range(steps):
        a = rng.uniform(-1.2, 1.2, (n_env, 2))
        if env._has_eps and rng.random() < 0.3:
            idx, tgt, _ = env.epsilon_options()
            keep = np.unique(idx, return_index=True)[1]
            env.apply_epsilon(idx[keep], tgt[keep])
            for i, t in zip(idx[keep], tgt[keep]):
                refs[i][1] = int(t)
        obs, r, term, trunc, info = env.step(a)
        for i in range(n_env):
            s, q, v, t = refs[i]
            s2, q2, v2, rr, trap, acc, rnd = ref_step(ann, ws, s, q, v, list(a[i]))
            t += 1
            ends = trap or (end and rnd)
            assert r[i] == pytest.approx(rr, abs=1e-9)
            assert term[i] == ends and trunc[i] == (t >= horizon and not ends)
            assert info["accepting"][i] == acc and info["q"][i] == q2 and info["v"][i] == v2
            assert info["round"][i] == rnd
            rounds += rnd
            np.testing.assert_allclose(info["final_obs"][i], ref_obs(s2, q2, v2, env.n_q, env.m),
                                       atol=1e-5)
            if ends or t >= horizon:                       # sync to the env's fresh start
                assert env.t[i] == 0 and env.v[i] == env.full_v and not ann.trap[env.q[i]]
                assert ws.free_mask(env.state[i:i + 1, :2])[0]
                s2, q2, v2, t = list(env.state[i]), int(env.q[i]), int(env.v[i]), 0
            refs[i] = [s2, q2, v2, t]
            np.testing.assert_allclose(obs[i], ref_obs(s2, q2, v2, env.n_q, env.m), atol=1e-5)
            np.testing.assert_allclose(env.state[i], s2, atol=1e-9)
    assert rounds > 0                                 # round = True was compared, too


def test_streams_independent_of_n_and_reproducible(hand):
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (120, 8, 2))
    def run(n, seed):
        env = make_env(hand, "until2", n=n, q_init="uniform", max_steps=25, seed=seed)
        out = [env.observe()[:3]]
        for a in acts[:, :n]:
            out.append(env.step(a)[0][:3])
        return np.array(out)
    small, big = run(3, 11), run(8, 11)
    env = make_env(hand, "ex1", n=4, q_init="uniform", seed=2)
    first = env.observe()
    assert not np.array_equal(env.reset(), first)            # reset() moves on
    np.testing.assert_array_equal(env.reset(seed=2), first)  # reset(seed) restarts
    np.testing.assert_array_equal(small, big)
    np.testing.assert_array_equal(small, run(3, 11))
    assert not np.array_equal(small, run(3, 12))


def test_reset_distribution(hand):
    env = make_env(hand, "until2", n=4000, q_init="uniform", seed=1)
    counts = np.bincount(env.q, minlength=3)
    assert counts[2] == 0 and abs(counts[0] - counts[1]) < 250   # uniform over {0, 1}
    assert env.task.workspace.free_mask(env.state[:, :2]).all()
    th = env.state[:, 2]
    assert th.min() >= -np.pi and th.max() < np.pi and abs(th.mean()) < 0.15
    # uniform in the free space: free area right of x = 0 is 50 − |d|, total 100 − |a|−|c|−|d|
    assert abs((env.state[:, 0] > 0).mean() - 47.75 / 90.75) < 0.03
    fixed = make_env(hand, "until2", n=50, q_init="fixed")
    assert (fixed.q == 0).all() and (fixed.v == 1).all()
    u = hash_uniforms(0, np.arange(1000), np.zeros(1000), 4)
    assert 0 <= u.min() and u.max() < 1 and abs(u.mean() - 0.5) < 0.02
    assert set(Q_INIT_STRATEGIES) >= {"fixed", "uniform"}


def test_reset_overrides_and_errors(hand):
    env = make_env(hand, "ex1", n=2)
    obs = env.reset(states=np.array([[0, -2.5, 0], [1, 1, 0.5]]), q=[0, 1])
    np.testing.assert_allclose(obs[:, :2], [[0, -2.5], [1, 1]])
    assert env.q.tolist() == [0, 1]
    with pytest.raises(EnvError, match="not finite"):
        env.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(EnvError, match="not finite"):
        env.step(np.array([[np.inf, 0.0], [0.0, 0.0]]))
    with pytest.raises(EnvError, match="states must be"):
        env.reset(states=np.zeros((3, 3)))
    with pytest.raises(EnvError, match="q must be automaton states"):
        env.reset(q=5)
    with pytest.raises(EnvError, match="states must be real numbers"):
        env.reset(states="origin")
    with pytest.raises(EnvError, match="q must be integers"):
        env.reset(q=0.5)
    with pytest.raises(EnvError, match="q must be an int or an"):
        env.reset(q=[[0, 1]])
    with pytest.raises(EnvError, match="unknown q_init strategy 'rand'"):
        make_env(hand, "ex1", q_init="rand")
    with pytest.raises(EnvError, match="distance_from"):
        make_env(hand, "ex1", distance_from="x")


BAD_ACTIONS = [
    (None, "action is None"),
    ("fast", "has dtype <U4"),
    (b"ab", "has dtype"),
    ([["a", "b"], ["c", "d"]], "has dtype <U1"),
    (np.zeros((2, 2), dtype=bool), "has dtype bool"),
    (np.zeros((2, 2), dtype=complex), "has dtype complex128"),
    (np.array([[object(), 0.0], [0.0, 0.0]]), "has dtype object"),
    ([[0.0, 0.0], [0.0]], "is not an array of numbers"),
    (np.zeros((2, 3)), r"shape \(2, 2\), got \(2, 3\)"),
    (np.zeros(4), r"shape \(2, 2\), got \(4,\)"),
    (np.zeros((1, 2)), r"shape \(2, 2\), got \(1, 2\)"),
    (0.5, r"shape \(2, 2\), got \(\)"),
]


@pytest.mark.parametrize("action,message", BAD_ACTIONS)
def test_every_bad_action_is_an_env_error(hand, action, message):
    env = make_env(hand, "ex1", n=2)
    state = env.state.copy()
    with pytest.raises(EnvError, match=message):
        env.step(action)
    np.testing.assert_array_equal(env.state, state)     # nothing moved
    env.step(np.zeros((2, 2), np.float32))               # still usable; ints work too
    env.step(np.zeros((2, 2), np.int64))


@pytest.mark.parametrize("kw, message", [
    ({"n_envs": "4"}, "n_envs must be an integer ≥ 1, got '4'"),
    ({"n_envs": 2.0}, "n_envs must be an integer"),
    ({"max_steps": None}, "max_steps must be an integer"),
    ({"max_steps": True}, "max_steps must be an integer")])
def test_bad_constructor_arguments_are_env_errors(hand, kw, message):
    ws, ann = hand("ex1")
    task = Task("ex1", ann.ldba, ann, ws, 50.0, -0.1, -10.0)
    with pytest.raises(EnvError, match=message):
        ProductEnv(task, **{"n_envs": 2, **kw})


def test_bad_epsilon_arguments_are_env_errors(hand):
    env = make_env(hand, "fga", n=2)
    with pytest.raises(EnvError, match="env_idx must be integers"):
        env.apply_epsilon(["0"], [1])
    with pytest.raises(EnvError, match="q_target must be integers"):
        env.apply_epsilon([0], [None])


def test_literal_r_d_reading_pays_most_steps():
    """docs/design.md §5: Eq. (R_p)'s condition "∃σ: b(q, σ, q') = 1" read literally pays r_d
    on every edge between two states that no marked edge joins, every unmarked self-loop
    included. On example 1 with random actions that is most steps; the trap reading (the
    code's) pays r_d on none, since no state is a trap over Σ_W."""
    from ltlcert.config import build_task, load_config
    from ltlcert.reproduce.jobs import resolve_config

    task = build_task(load_config(resolve_config("example1")))
    env = ProductEnv(task, 64, q_init="uniform", seed=3)
    marked = task.annotated.marked()                      # (2**m, n, 2**k)
    rng = np.random.default_rng(0)
    literal_rd = trap_rd = steps = 0
    for _ in range(200):
        q, v = env.q.copy(), env.v.copy()
        _, r, *_, info = env.step(rng.uniform(-1, 1, size=(64, 2)))
        q2 = info["q"]
        # some letter σ with a marked edge q → q2 under V
        joined = np.any(marked[v, q] & (task.ldba.next[q] == q2[:, None]), axis=1)
        literal_rd += int(np.sum(~joined))
        trap_rd += int(np.sum(r == task.r_d))
        steps += 64
    assert trap_rd == 0
    assert literal_rd > 0.5 * steps
