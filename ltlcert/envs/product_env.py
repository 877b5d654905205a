"""The batched product environment M × A_φ with the shaped reward R_p (docs/design.md §7).

N environments step at once in numpy; no Python loop runs over them. The product state is
(s, q, V): the car state s = (x, y, θ), the automaton state q and the bit vector V (an int
mask, full = 2**m − 1 at episode start). One step with action a:

1. s' = car_step(s, a) (RK4 by default);
2. the automaton reads the label of the **current** state: σ = L(s), q' = δ(q, σ)
   (the paper's product, q' = δ(q, L(s)));
3. the reward of the edge e = (q, σ, q') (Eq. (R_p), trap reading of docs/design.md §7):
   ``r_d`` if q' is a trap; else ``r_g`` if b(e) = 1 under V *before* the update; else
   ``r_n · d(x, E)`` with E the set of positions whose label takes a marked edge out of q under
   V (``annotated.e_cubes(q, V)``) and x the position of s (``distance_from="s"``, default) or
   of s' (``"s_next"``). E includes what marked ε-edges of q lead to (ε-closure), so it is
   empty only at a trap, where d = 0;
4. V' = next_v[V, q, σ] (clear the bits of the acceptance sets e belongs to; reset to full
   when all are cleared);
5. ``terminated`` when q' is a trap (no bootstrap), ``truncated`` at ``max_steps`` (bootstrap).
   With ``end_on_acceptance=True`` an episode also terminates (no bootstrap) on the step that
   completes an acceptance round, i.e. whose V update clears the last set bits of V (before
   the reset to full): the paper's Algorithm 2 runs an episode "while V[i] = 1 for some i"
   (docs/deviations.md). The step's reward is unchanged (r_g: that edge is marked).
   The default False keeps the infinite-run semantics (evaluation, cross-validation).
   ``on_regress`` (training only, default "ignore"): a *regression* edge — unmarked, not
   accepting, not into a trap, and to a state whose sweep (Algorithm 1's distance to F_i,
   −1 = never as +∞) is larger for every set i still pending in V — pays r_d ("penalize")
   and also terminates ("trap"), as the paper does for entering c after b in example 3.
   Finished environments reset at once (auto-reset); ``info["final_obs"]`` holds their true
   next observation.

With ``task.reward_kind == "potential"`` step 3 is the potential reward of
``ltlcert.automata.reward_kinds`` instead (issue 14, proofs/theorem.md §5): r_g (1 − γ_B) on a
progress edge (an F_i edge with V[i] = 1), discounted by γ_B = 1 − √(1 − γ), 0 and γ
elsewhere, plus Γ Φ(s', q', V') − Φ(s, q, V) with Φ = 0 after a terminating step; completing
a round that ends the episode pays r_g; r_d and ``on_regress`` are not used. Φ measures d
from the state it is the potential of (``distance_from`` does not apply). The transition's
discount Γ is ``info["discount"]`` (the critic's bootstrap must use it).

Observation: (x, y, cos θ, sin θ, one-hot q (n), V bits (m)), float32.

Randomness. Each environment i draws its episode starts from its own stream, a counter-based
hash of (seed, i, episode number of env i); so env i sees the same start states whatever N is
and whatever the other environments do, and a run is reproducible from its seed. Reset
positions are uniform in the free workspace (outside every region), headings uniform in
[-π, π), q_init from the strategy (``fixed``: q_0; ``uniform``: uniform over non-trap states).

ε-edges (docs/design.md §8): ``epsilon_options()`` lists every (env, ε-successor) with the
observation after the jump, for the critic to compare; ``apply_epsilon`` moves q only (no time
passes, no reward, V unchanged).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ltlcert.automata.reward_kinds import level_table, potential, potential_step
from ltlcert.envs.car import car_step
from ltlcert.envs.task import Task
from ltlcert.envs.workspace import box_distance
from ltlcert.errors import ConfigError, EnvError

__all__ = ["ProductEnv", "Q_INIT_STRATEGIES", "register_q_init", "hash_uniforms",
           "check_episode_rule"]

# -- q_init strategies ------------------------------------------------------------------------
QInit = Callable[[Task, np.ndarray], np.ndarray]
Q_INIT_STRATEGIES: dict[str, QInit] = {}


def register_q_init(name: str) -> Callable[[QInit], QInit]:
    """Register ``fn(task, u) -> q``: u (M,) uniforms in [0, 1), q (M,) int64 start states."""
    def deco(fn: QInit) -> QInit:
        Q_INIT_STRATEGIES[name] = fn
        return fn
    return deco


@register_q_init("fixed")
def _q_fixed(task: Task, u: np.ndarray) -> np.ndarray:
    """The paper's "standard method": every episode starts in q_0."""
    return np.full(len(u), task.ldba.initial, dtype=np.int64)


@register_q_init("uniform")
def _q_uniform(task: Task, u: np.ndarray) -> np.ndarray:
    """The paper's method: q_init uniform over the non-trap states (traps end at once)."""
    good = np.flatnonzero(~np.asarray(task.annotated.trap, dtype=bool))
    if not len(good):
        raise EnvError("every automaton state is a trap over this workspace: the formula "
                       "cannot be satisfied, so q_init='uniform' has nothing to sample")
    return good[np.minimum((u * len(good)).astype(np.int64), len(good) - 1)]


# -- counter-based random numbers -------------------------------------------------------------
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_GOLD = np.uint64(0x9E3779B97F4A7C15)


REGRESS_MODES = ("ignore", "penalize", "trap")


def regression_edges(nxt: np.ndarray, marked: np.ndarray, acc: np.ndarray, trap: np.ndarray,
                     sweep: np.ndarray) -> np.ndarray:
    """[V, q, σ] bool: the edge (q, σ) loses progress under V — it is unmarked, not
    accepting, not into a trap, and sweep[i, q'] > sweep[i, q] for every bit i set in V
    (sweep −1, "never", counts as +∞)."""
    m, n_q = sweep.shape
    rank = np.where(sweep < 0, np.iinfo(np.int64).max, sweep).astype(np.int64)   # (m, q)
    farther = rank[:, nxt] > rank[:, :, None]                  # (m, q, σ)
    bits = (np.arange(1 << m)[:, None] >> np.arange(m)) & 1    # (V, m)
    pending = bits.astype(bool)[:, :, None, None]              # (V, m, 1, 1)
    every = np.where(pending, farther[None], True).all(axis=1)  # (V, q, σ)
    every &= bits.any(axis=1)[:, None, None]
    return every & ~marked & ~acc[None] & ~trap[nxt][None]


def check_episode_rule(task: Task) -> None:
    """Ending an episode on a completed acceptance round is sound only where that round
    satisfies the formula (an accepting sink: a co-safety task). For a recurrence task it
    trains a policy for one round, which the guarantee does not cover: ConfigError."""
    if not task.ldba.first_acceptance_satisfies:
        raise ConfigError(
            f"episode.end_on_acceptance = true needs a co-safety formula, whose first "
            f"completed acceptance round satisfies it; {task.formula} must keep accepting "
            f"(its acceptance sets are not an accepting sink), and the optimum of one-round "
            f"episodes need not satisfy it (proofs/theorem.md §6): set "
            f"episode.end_on_acceptance = false")


def _mix(x: np.ndarray) -> np.ndarray:
    """The SplitMix64 finaliser (a bijection of uint64 with good avalanche)."""
    x = x ^ (x >> np.uint64(30))
    x = x * _M1
    x = x ^ (x >> np.uint64(27))
    x = x * _M2
    return x ^ (x >> np.uint64(31))


def hash_uniforms(seed: int, env: np.ndarray, episode: np.ndarray, n: int) -> np.ndarray:
    """(M, n) uniforms in [0, 1) for the streams (seed, env[j], episode[j]), j < M."""
    with np.errstate(over="ignore"):
        key = _mix(np.uint64(seed & 0xFFFFFFFFFFFFFFFF) ^ _GOLD + np.zeros(1, np.uint64))
        key = _mix(key ^ (np.asarray(env, np.uint64) * _GOLD))
        key = _mix(key ^ (np.asarray(episode, np.uint64) + _GOLD) * _M1)
        ctr = np.arange(1, n + 1, dtype=np.uint64) * _GOLD
        bits = _mix(key[:, None] ^ ctr[None, :])
    return (bits >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def _numbers(x, what: str, kinds: str) -> np.ndarray:
    """``x`` as an array whose dtype kind is in ``kinds`` ("iu": integers, "iuf": real
    numbers); EnvError for None, strings, booleans, ragged sequences."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError):
        a = np.asarray(None)
    if a.dtype.kind not in kinds:
        kind = "integers" if kinds == "iu" else "real numbers"
        raise EnvError(f"{what} must be {kind}, got {x!r:.60}")
    return a


def _count(x, what: str) -> int:
    """A positive integer argument (not a bool, a float or a string)."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1:
        raise EnvError(f"{what} must be an integer ≥ 1, got {x!r}")
    return int(x)


class ProductEnv:
    """N copies of the product MDP M × A_φ, stepped together (see the module docstring).

    Parameters
    ----------
    task : Task
    n_envs : int
    q_init : str — a key of ``Q_INIT_STRATEGIES`` ("uniform": the paper's method; "fixed").
    max_steps : int — episode length (truncation).
    seed : int — seeds every environment's stream.
    distance_from : {"s", "s_next"} — which position d(·, E) is measured from.
    auto_reset : bool — reset finished environments inside ``step`` (default True).
    end_on_acceptance : bool — terminate on completing an acceptance round (Algorithm 2);
        default False (infinite-run semantics).
    on_regress : {"ignore", "penalize", "trap"} — what a regression edge does (see above).
    gamma : float — the discount γ of non-progress edges (``reward_kind = "potential"``:
        it enters the reward through Γ Φ(x′)) and of the guidance shaping; the trainer
        passes ``ddpg.gamma``.
    guidance : callable ``(state, q, v) -> (N,)``, optional — a potential Ψ added to either
        reward kind as Γ Ψ(x′) − Ψ(x), Ψ(x′) = 0 on a terminating step, Γ the transition's
        discount (``ltlcert.rl.guidance.shaping_potential``: the exact values of the grid
        abstraction); it changes no optimal policy (proofs/theorem.md §6).
    """

    def __init__(self, task: Task, n_envs: int, *, q_init: str = "uniform",
                 max_steps: int = 200, seed: int = 0, distance_from: str = "s",
                 auto_reset: bool = True, end_on_acceptance: bool = False,
                 on_regress: str = "ignore", gamma: float = 0.99,
                 guidance: Callable | None = None):
        n_envs, max_steps = _count(n_envs, "n_envs"), _count(max_steps, "max_steps")
        if q_init not in Q_INIT_STRATEGIES:
            raise EnvError(f"unknown q_init strategy {q_init!r}; "
                           f"choose one of {sorted(Q_INIT_STRATEGIES)}")
        if distance_from not in ("s", "s_next"):
            raise EnvError(f"distance_from must be 's' or 's_next', got {distance_from!r}")
        if on_regress not in REGRESS_MODES:
            raise EnvError(f"on_regress must be one of {REGRESS_MODES}, got {on_regress!r}")
        self.potential_kind = task.reward_kind == "potential"
        if self.potential_kind and on_regress != "ignore":
            raise EnvError(f"on_regress={on_regress!r} patches R_p; the potential reward needs "
                           "none (use on_regress='ignore')")
        if self.potential_kind and not 0.0 < float(gamma) < 1.0:
            raise EnvError(f"the potential reward needs gamma in (0, 1), got {gamma!r}")
        self.gamma = float(gamma)
        self.task, self.n_envs = task, int(n_envs)
        self.q_init, self.max_steps, self.seed = q_init, int(max_steps), int(seed)
        self.distance_from, self.auto_reset = distance_from, bool(auto_reset)
        self.end_on_acceptance = bool(end_on_acceptance)
        self.on_regress = on_regress
        self.guidance = guidance
        self._compile(task)
        self.obs_dim = 4 + self.n_q + self.m
        self.act_dim = 2
        self.reset(seed)

    # -- tables -----------------------------------------------------------------------------
    def _compile(self, task: Task) -> None:
        """Dense tables for the hot path, indexed [V, q, σ] / [q, σ]."""
        ldba, ann, ws = task.ldba, task.annotated, task.workspace
        self.n_q, self.m, aps = ldba.n_states, ldba.n_acc, ldba.aps
        self.full_v = (1 << self.m) - 1
        self._next = np.asarray(ldba.next, dtype=np.int64)
        self._acc_bits = np.asarray(ldba.acc_bits(), dtype=np.int64)  # [q, σ]: sets of e
        self._acc = self._acc_bits != 0
        self._marked = np.asarray(ann.marked(), dtype=bool)
        self._next_v = np.asarray(ann.next_v(), dtype=np.int64)
        self._trap = np.asarray(ann.trap, dtype=bool)
        self._regress = regression_edges(self._next, self._marked, self._acc, self._trap,
                                         np.asarray(ann.sweep))
        self._level, self._top = level_table(ann.sweep)
        idx = ws._ap_indices(aps)
        self._ap_lo, self._ap_hi = ws._lo[idx][None], ws._hi[idx][None]  # (1, k, 2)
        self._weights = np.int64(1) << np.arange(len(aps), dtype=np.int64)
        self._bounds = ws.bounds.as_tuple()
        self._compile_cubes(task)
        eps = ldba.eps
        width = max([len(e) for e in eps] + [0])
        self._eps = np.full((self.n_q, max(width, 1)), -1, dtype=np.int64)
        for q, succ in enumerate(eps):
            self._eps[q, :len(succ)] = succ
        self._has_eps = width > 0
        self._eye = np.eye(self.n_q, dtype=np.float32)
        self._vbits = ((np.arange(1 << self.m)[:, None] >> np.arange(self.m)) & 1
                       ).astype(np.float32)

    def _compile_cubes(self, task: Task) -> None:
        """Per (V, q): the boxes of E's cubes, padded, so d(x, E) is one vectorised min."""
        ws, aps = task.workspace, task.ldba.aps
        boxes = {}
        for v in range(1, self.full_v + 1):
            for q in range(self.n_q):
                bs = [ws.cube_box(c, aps) for c in task.annotated.e_cubes(q, v)]
                boxes[v, q] = [b for b in bs if b is not None]
        width = max([len(b) for b in boxes.values()] + [1])
        lo = np.zeros((self.full_v + 1, self.n_q, width, 2))
        hi = np.zeros_like(lo)
        valid = np.zeros((self.full_v + 1, self.n_q, width), dtype=bool)
        for (v, q), bs in boxes.items():
            for j, (x0, x1, y0, y1) in enumerate(bs):
                lo[v, q, j], hi[v, q, j], valid[v, q, j] = (x0, y0), (x1, y1), True
        self._e_lo, self._e_hi, self._e_valid = lo, hi, valid
        self._e_any = valid.any(axis=2)

    # -- pieces of a step -------------------------------------------------------------------
    def labels(self, xy: np.ndarray) -> np.ndarray:
        """L(s) for positions (N, 2): (N,) int64 letters over ``task.ldba.aps``."""
        p = xy[:, None, :]
        inside = ((p >= self._ap_lo) & (p <= self._ap_hi)).all(axis=2)
        return inside @ self._weights

    def distance_to_e(self, xy: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d(x, E(q, V)) for each row: (N,) (0 where E is empty)."""
        d = box_distance(xy[:, None, :], self._e_lo[v, q], self._e_hi[v, q])
        d = np.where(self._e_valid[v, q], d, np.inf).min(axis=1)
        d = np.where(self._e_any[v, q], d, 0.0)
        if self.task.geodesic is not None:     # around the traps (reward.distance)
            d = self.task.geodesic.distance(xy, q, v, d)
        return d

    def potential(self, state: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Φ(s, q, V) of the potential reward, (N,) (0 at traps; all 0 for R_p)."""
        if not self.potential_kind:
            return np.zeros(len(q))
        t = self.task
        phi = potential(self._level[v, q], self.distance_to_e(state[:, :2], q, v),
                        r_g=t.r_g, shaping=t.shaping, top=self._top,
                        diameter=t.workspace.diameter)
        return np.where(self._trap[q], 0.0, phi)

    @property
    def has_potential(self) -> bool:
        """Whether the reward carries a potential (the potential reward, or guidance): a
        critic then learns Q − Φ, and ε-jumps compare Q + Φ."""
        return self.potential_kind or self.guidance is not None

    def total_potential(self, state: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Φ of the reward kind plus the guidance potential, (N,) (0 at traps)."""
        phi = self.potential(state, q, v)
        if self.guidance is not None:
            phi = phi + np.where(self._trap[q], 0.0, self.guidance(state, q, v))
        return phi

    def _obs(self, state: np.ndarray, q: np.ndarray, v: np.ndarray, dtype=np.float32
             ) -> np.ndarray:
        # The one-hot q and V bits are exact in any precision; only x, y, cos, sin round.
        return np.concatenate([state[:, :2].astype(dtype),
                               np.cos(state[:, 2:3]).astype(dtype),
                               np.sin(state[:, 2:3]).astype(dtype),
                               self._eye[q].astype(dtype, copy=False),
                               self._vbits[v].astype(dtype, copy=False)], axis=1)

    def observe(self, dtype=np.float32) -> np.ndarray:
        """The current observations, (N, obs_dim): float32 as the agent sees them, or float64
        (built from the float64 state without any float32 rounding; the observation of a
        policy evaluated in float64, ``ltlcert evaluate --arithmetic float64``)."""
        return self._obs(self.state, self.q, self.v, dtype)

    # -- reset ------------------------------------------------------------------------------
    def _sample_starts(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Start (s_0, q_init) for the given envs from their (seed, env, episode) streams."""
        ws = self.task.workspace
        states = np.empty((len(envs), 3))
        q = np.empty(len(envs), dtype=np.int64)
        todo, rnd = np.arange(len(envs)), 0
        while len(todo):
            # Round r uses the stream of episode index offset by r·2**40 (a distinct stream).
            ep = self._episode[envs[todo]] + (rnd << 40)
            u = hash_uniforms(self.seed, envs[todo], ep, 2 + 2 * 32)
            xy, ok = ws.free_from_uniforms(u[:, 2:].reshape(-1, 32, 2))
            sel = todo[ok]
            states[sel, :2] = xy[ok]
            states[sel, 2] = -np.pi + 2 * np.pi * u[ok, 0]
            q[sel] = Q_INIT_STRATEGIES[self.q_init](self.task, u[ok, 1])
            todo, rnd = todo[~ok], rnd + 1
            if rnd > 64:
                raise EnvError("could not sample a start in the free workspace; "
                               "is it (nearly) empty?")
        return states, q

    def reset(self, seed: int | None = None, *, states: np.ndarray | None = None,
              q: "int | np.ndarray | None" = None) -> np.ndarray:
        """Start a new episode in every environment; returns obs (N, obs_dim).

        ``seed`` restarts every stream (episode counters back to 0); without it each
        environment moves on to its next episode's stream. ``states`` (N, 3) and ``q`` (int or
        (N,)) override the sampled start (used for evaluation from fixed states).
        """
        n = self.n_envs
        if seed is not None or not hasattr(self, "_episode"):
            self.seed = self.seed if seed is None else int(seed)
            self._episode = np.zeros(n, dtype=np.int64)
        else:
            self._episode = self._episode + 1
        self.state, self.q = self._sample_starts(np.arange(n))
        if states is not None:
            s = _numbers(states, "states", "iuf")
            if s.shape != (n, 3) or not np.isfinite(s).all():
                raise EnvError(f"states must be a finite ({n}, 3) array, got shape {s.shape}")
            self.state = s.astype(np.float64)
        if q is not None:
            qq = _numbers(q, "q", "iu")
            if qq.shape not in ((), (n,)):
                raise EnvError(f"q must be an int or an ({n},) array, got shape {qq.shape}")
            qq = np.broadcast_to(qq.astype(np.int64), (n,)).copy()
            if qq.min() < 0 or qq.max() >= self.n_q:
                raise EnvError(f"q must be automaton states 0..{self.n_q - 1}, got {qq}")
            self.q = qq
        self.v = np.full(n, self.full_v, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        return self.observe()

    # -- step -------------------------------------------------------------------------------
    def step(self, actions: np.ndarray):
        """Step every environment with actions (N, 2) ∈ [-1, 1]² (clipped; NaN/inf rejected).

        Returns (obs (N, obs_dim) float32, reward (N,) float64, terminated (N,) bool,
        truncated (N,) bool, info). ``obs`` is after auto-reset; ``info`` describes the
        transition just taken: ``final_obs`` (true next obs), ``accepting`` (an edge of some
        F_i was taken), ``q``, ``v``, ``state`` (next product state, before any reset),
        ``label`` (σ read), ``marked`` (b(e)), ``trap`` (q' is a trap), ``round`` (e
        completed an acceptance round: every still-set bit of V is cleared by e — reported
        whatever ``end_on_acceptance`` is), ``distance`` (d(x, E), also where it was not used),
        ``episode_step`` (steps taken so far in the episode, including this one) and
        ``reset`` (which envs were reset).
        """
        task, s, q, v = self.task, self.state, self.q, self.v
        s2 = car_step(s, actions, task.dt, task.integrator, self._bounds)
        sigma = self.labels(s[:, :2])
        q2 = self._next[q, sigma]
        marked = self._marked[v, q, sigma]
        trap = self._trap[q2]
        xy = s[:, :2] if self.distance_from == "s" else s2[:, :2]
        dist = self.distance_to_e(xy, q, v)
        regress = self._regress[v, q, sigma]
        penalty = trap | (regress & (self.on_regress != "ignore"))
        v2 = self._next_v[v, q, sigma]
        # V would become all zeros (next_v has already reset it to full): a round is done.
        round_done = (v & ~self._acc_bits[q, sigma]) == 0
        self.t = self.t + 1
        terminated = (trap | (round_done & self.end_on_acceptance)
                      | (regress & (self.on_regress == "trap")))
        truncated = (self.t >= self.max_steps) & ~terminated
        if self.potential_kind:
            reward, discount = potential_step(
                (self._acc_bits[q, sigma] & v) != 0, self.potential(s, q, v),
                self.potential(s2, q2, v2), terminated,
                round_done & self.end_on_acceptance & ~trap, r_g=task.r_g, gamma=self.gamma)
        else:
            reward = np.where(penalty, task.r_d, np.where(marked, task.r_g, task.r_n * dist))
        if self.guidance is not None:
            gain = self.gamma if not self.potential_kind else discount
            ahead = np.where(terminated | self._trap[q2], 0.0, self.guidance(s2, q2, v2))
            reward = reward + gain * ahead - np.where(self._trap[q], 0.0,
                                                      self.guidance(s, q, v))
        final_obs = self._obs(s2, q2, v2)
        info = {"final_obs": final_obs, "accepting": self._acc[q, sigma], "q": q2, "v": v2,
                "state": s2, "label": sigma, "marked": marked, "trap": trap,
                "round": round_done, "regress": regress, "distance": dist,
                "episode_step": self.t.copy()}
        if self.potential_kind:
            info["discount"] = discount
        self.state, self.q, self.v = s2, q2, v2
        done = terminated | truncated
        info["reset"] = done if self.auto_reset else np.zeros_like(done)
        if self.auto_reset and done.any():
            self._reset_envs(np.flatnonzero(done))
            obs = self.observe()
        else:
            obs = final_obs
        return obs, reward, terminated, truncated, info

    def _reset_envs(self, envs: np.ndarray) -> None:
        self._episode[envs] += 1
        st, qq = self._sample_starts(envs)
        self.state = self.state.copy()
        self.state[envs], self.q = st, self.q.copy()
        self.q[envs] = qq
        self.v = self.v.copy()
        self.v[envs] = self.full_v
        self.t[envs] = 0

    # -- ε-actions --------------------------------------------------------------------------
    def epsilon_options(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every available ε-jump: (env_idx (K,), q_target (K,), obs_alt (K, obs_dim)).

        ``obs_alt[j]`` is env_idx[j]'s observation with q replaced by q_target[j].
        """
        if not self._has_eps:
            z = np.zeros(0, dtype=np.int64)
            return z, z.copy(), np.zeros((0, self.obs_dim), dtype=np.float32)
        succ = self._eps[self.q]
        env_idx, col = np.nonzero(succ >= 0)
        q_target = succ[env_idx, col]
        return env_idx, q_target, self._obs(self.state[env_idx], q_target, self.v[env_idx])

    def epsilon_potentials(self, env_idx: np.ndarray, q_target: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
        """Φ of every env now (N,) and after the listed ε-jumps (K,). A critic trained on the
        potential reward learns Q − Φ(x) (Ng et al.), so ε-jumps compare Q + Φ."""
        alt = self.total_potential(self.state[env_idx], q_target, self.v[env_idx])
        return self.total_potential(self.state, self.q, self.v), alt

    def apply_epsilon(self, env_idx: np.ndarray, q_target: np.ndarray) -> np.ndarray:
        """Take ε-edges q → q_target in the given envs (distinct indices); returns obs."""
        env_idx = _numbers(env_idx, "env_idx", "iu").astype(np.int64).reshape(-1)
        q_target = _numbers(q_target, "q_target", "iu").astype(np.int64).reshape(-1)
        if env_idx.shape != q_target.shape or len(np.unique(env_idx)) != len(env_idx):
            raise EnvError("apply_epsilon needs distinct env indices, one target each")
        if len(env_idx):
            ok = (self._eps[self.q[env_idx]] == q_target[:, None]).any(axis=1)
            if not ok.all():
                j = int(np.flatnonzero(~ok)[0])
                e = int(env_idx[j])
                raise EnvError(f"env {e}: no ε-edge from q={int(self.q[e])} to "
                               f"q={int(q_target[j])}")
            self.q = self.q.copy()
            self.q[env_idx] = q_target
        return self.observe()
