"""Massi et al. (2022) experiment 3 (§4, Table 3, Fig. 9): MB and MF experts under a meta-controller.

The world is the 38-state arena whose transition counts a real Turtlebot measured
(``combining_MB_MF_replay/realisticWorld``). The task is continuing: 4,000 actions; arriving in
the goal gives reward 1 and the next action, whatever it is, teleports the agent to a departure
state drawn uniformly from {0, 32}. The goal is state 18 for actions 1-1600 and state 34 from
action 1601 on (``keyStates.txt``, ``Goals.txt``).

Eight agents (§4.2), 50 runs each: MF only without replay (``mf``), with replay unlimited or
budget 200 (``mf-replay``, ``mf-replay-200``); MB only, unlimited or budget 200 (``mb``,
``mb-200``); both experts under the Entropy-and-Cost criterion with MB unlimited, MB budget 200,
or MB budget 100 plus MF replay budget 100 (``mbmf``, ``mbmf-mb200``, ``mbmf-mb100-mf100``).

Tables: ``steps`` (agent, run, iteration, reward, expert, cost, backups, seconds) and
``summary`` (agent, run, cumulative_reward, cumulative_cost, cumulative_backups,
cumulative_seconds). The cost is the number of backups plus one per decision by default
(deterministic, X13); ``--cost time`` uses wall-clock seconds, as the paper does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from neurorl import robot
from neurorl.agents.experts import (
    Expert,
    MBExpert,
    MBExpertConfig,
    MFExpert,
    MFExpertConfig,
    warm_up,
)
from neurorl.agents.meta_controller import EntropyAndCost, FixedExpert, MetaController
from neurorl.analysis.massi2022_hybrid import hybrid_claims, plot_hybrid
from neurorl.data import data_path
from neurorl.runner.registry import Experiment, register
from neurorl.runner.units import Unit

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class AgentSpec:
    """One condition of Fig. 9 (§4.2)."""

    criterion: Literal["mf_only", "mb_only", "entropy_and_cost"]
    """Which experts exist and how they are arbitrated."""
    mf_replay: bool = False
    """Whether the MF expert replays (MemR)."""
    mf_budget: int | None = None
    """MF replay budget (None: the criterion of Eq. 9 alone)."""
    mb_budget: int | None = None
    """MB inference budget in backups (None: the criterion of Eq. 7 alone)."""


AGENTS: dict[str, AgentSpec] = {
    "mf": AgentSpec("mf_only"),
    "mf-replay": AgentSpec("mf_only", mf_replay=True),
    "mf-replay-200": AgentSpec("mf_only", mf_replay=True, mf_budget=200),
    "mb": AgentSpec("mb_only"),
    "mb-200": AgentSpec("mb_only", mb_budget=200),
    "mbmf": AgentSpec("entropy_and_cost"),
    "mbmf-mb200": AgentSpec("entropy_and_cost", mb_budget=200),
    "mbmf-mb100-mf100": AgentSpec("entropy_and_cost", mf_replay=True, mf_budget=100, mb_budget=100),
}
"""The eight agents of §4.2 / Fig. 9, by results name."""


@dataclass(frozen=True, slots=True)
class HybridConfig:
    """Experiment 3 of Massi et al. (2022); defaults are Table 3 and §4.2 (``paper`` preset)."""

    n_runs: int = 50
    """Runs per agent (paper: 50)."""
    n_iterations: int = 4000
    """Actions per run (paper: 4,000; the goal moves at action 1601, from ``Goals.txt``)."""
    agents: tuple[str, ...] = tuple(AGENTS)
    """Agents to run (names of :data:`AGENTS`)."""
    cost: Literal["backups", "time"] = "backups"
    """Planning cost: backups + 1 per decision (deterministic, X13) or wall-clock seconds."""
    mf_alpha: float = 0.6
    """MF learning rate (Table 3: 0.6)."""
    mf_gamma: float = 0.9
    """MF discount (Table 3: 0.9)."""
    mf_beta: float = 50.0
    """MF softmax inverse temperature (Table 3: 50)."""
    mf_epsilon: float = 0.1
    """MF replay convergence threshold of Eq. 9 (Table 3: 0.1)."""
    replay_constant: float = 100.0
    """RB of Eqs. 9-11 (Table 3: 100)."""
    replay_window: int = 100
    """R_tw, transitions the MF expert can replay (Table 3: 100)."""
    mf_sampling: Literal["shuffled", "with_replacement"] = "shuffled"
    """MF replay sampling: shuffled passes (paper) or draws with replacement (reference, X29)."""
    mb_gamma: float = 0.95
    """MB discount (Table 3: 0.95)."""
    mb_beta: float = 50.0
    """MB softmax inverse temperature (Table 3: 50)."""
    mb_epsilon: float = 0.01
    """MB convergence threshold of Eq. 7 (Table 3: 0.01)."""
    transition_window: int = 30
    """T_tw, outcomes per pair in the MB transition model (Table 3: 30)."""
    window_rule: Literal["exact", "reference"] = "exact"
    """Exact last-T_tw window (paper) or the reference code's per-successor windows (X30)."""
    reward_credit: Literal["delivering_pairs", "every_pair"] = "delivering_pairs"
    """MB reward model: credit a goal's reward to the pairs that delivered it (spec §4.2, the
    reference code) or to every pair with T^(s, a, goal) > 0 (this library before issue 17)."""
    old_goal: Literal["relearn", "absorbing"] = "relearn"
    """After the goal moves, the old goal's outgoing transitions are learned again (reference
    code) or it stays absorbing with value 0 (this library before issue 17)."""
    q_init: float = 1.0
    """Initial Q-values of both experts (reference code: 1)."""
    mc_beta: float = 50.0
    """Meta-controller softmax inverse temperature (Table 3: 50)."""
    kappa: float = 1.0
    """Cost weight of Eq. 13 (reference code: 1.0; not in the paper)."""
    expertise_formula: Literal["reference", "literal_eq13"] = "reference"
    """Eq. 13 in the reference code's normalised form (default) or as printed (X27)."""
    mc_selection: Literal["softmax", "argmax"] = "softmax"
    """Winner drawn from softmax(beta EX) (paper) or arg-max (reference code, X26)."""
    filter_weight: float = 0.67
    """Weight of the new sample in the low-pass filters (paper: 0.67; reference: 0.6, X28)."""
    cost_accounting: Literal["actual", "reference"] = "actual"
    """Cost charged per step: this step's planning (paper) or the winner's stored filtered
    cost, read before planning (reference code, X32)."""
    first_start: int | None = None
    """First state of a run: None draws from the departures (paper); the reference uses 0 (X31)."""

    def __post_init__(self) -> None:
        unknown = [a for a in self.agents if a not in AGENTS]
        if unknown:
            raise ValueError(f"HybridConfig.agents: unknown {unknown}; valid: {list(AGENTS)}")
        if self.n_runs < 1 or self.n_iterations < 1:
            raise ValueError("HybridConfig: n_runs and n_iterations must be >= 1")
        if self.cost not in ("backups", "time"):
            raise ValueError(f"HybridConfig.cost: {self.cost!r} is not 'backups' or 'time'")
        if not 0.0 <= self.filter_weight <= 1.0:
            raise ValueError(
                f"HybridConfig.filter_weight must lie in [0, 1], got {self.filter_weight}"
            )
        # The expert configs validate the remaining fields.
        mf_config(self, AGENTS["mbmf-mb100-mf100"])
        mb_config(self, AGENTS["mb"])


def mf_config(cfg: HybridConfig, spec: AgentSpec) -> MFExpertConfig:
    """The MF expert of an agent."""
    return MFExpertConfig(
        alpha=cfg.mf_alpha,
        gamma=cfg.mf_gamma,
        beta=cfg.mf_beta,
        q_init=cfg.q_init,
        replay=spec.mf_replay,
        replay_budget=spec.mf_budget,
        buffer_size=cfg.replay_window,
        replay_constant=cfg.replay_constant,
        epsilon=cfg.mf_epsilon,
        sampling=cfg.mf_sampling,
    )


def mb_config(cfg: HybridConfig, spec: AgentSpec) -> MBExpertConfig:
    """The MB expert of an agent."""
    return MBExpertConfig(
        gamma=cfg.mb_gamma,
        beta=cfg.mb_beta,
        epsilon=cfg.mb_epsilon,
        window=cfg.transition_window,
        window_rule=cfg.window_rule,
        q_init=cfg.q_init,
        budget=spec.mb_budget,
        reward_credit=cfg.reward_credit,
        old_goal=cfg.old_goal,
    )


# ------------------------------------------------------------------------------------------
# The world


@dataclass(frozen=True)
class ContinuingWorld:
    """A continuing navigation task whose goal teleports the agent back to a departure state."""

    transition: FloatArray
    """True dynamics ``T(s, a, s')``, ``(S, A, S)``."""
    departures: tuple[int, ...]
    """States a run restarts from after each reward (uniform draw)."""
    goals: tuple[tuple[int, int, float], ...]
    """``(first_iteration, goal_state, reward)`` phases; the first starts at iteration 1."""

    def __post_init__(self) -> None:
        t = self.transition
        if t.ndim != 3 or t.shape[0] != t.shape[2]:
            raise ValueError(f"transition must have shape (S, A, S), got {t.shape}")
        sums = t.sum(axis=2)
        if not np.allclose(sums, 1.0):
            s, a = np.argwhere(~np.isclose(sums, 1.0))[0]
            raise ValueError(f"transition row (state {s}, action {a}) sums to {sums[s, a]}")
        if not self.goals or self.goals[0][0] != 1:
            raise ValueError("the first goal phase must start at iteration 1")
        n = t.shape[0]
        for state in (*self.departures, *(g for _, g, _ in self.goals)):
            if not 0 <= state < n:
                raise ValueError(f"state {state} is outside 0..{n - 1}")

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.transition.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions."""
        return int(self.transition.shape[1])

    def goal_at(self, iteration: int) -> tuple[int, float]:
        """The goal state and its reward during ``iteration`` (1-based action count)."""
        current = self.goals[0]
        for phase in self.goals:
            if iteration >= phase[0]:
                current = phase
        return current[1], current[2]


def load_realistic_world(directory: str = "combining_MB_MF_replay") -> ContinuingWorld:
    """The 38-state arena, departures and goal schedule, read with :mod:`neurorl.robot`.

    ``realisticWorld`` holds integer transition counts; the duplicated entry (32, 4 -> 14) is
    summed, as the reference sampler effectively does. The departures and the first goal come
    from ``keyStates.txt``, the goal move (state 34 from action 1601) from ``Goals.txt``.
    """
    counts = robot.load_realistic_world(data_path(directory, "realisticWorld")).counts
    n_states = counts.shape[0]
    keys = robot.load_key_states(data_path(directory, "keyStates.txt"), n_states=n_states)
    changes = robot.load_goal_changes(data_path(directory, "Goals.txt"), n_states=n_states)
    missing = np.argwhere(counts.sum(axis=2) == 0)
    if len(missing):
        s, a = missing[0]
        raise ValueError(f"{directory}/realisticWorld: state {s}, action {a} has no successor")
    moves = [(c.iteration, c.state, c.value) for c in changes]
    goals = ((1, keys.goal_state, keys.goal_value), *moves)
    return ContinuingWorld(robot.transition_from_counts(counts), keys.departures, goals)


# ------------------------------------------------------------------------------------------
# Agents and the continuing-task loop


def build_agent(
    cfg: HybridConfig,
    name: str,
    n_states: int,
    n_actions: int,
    seed: np.random.SeedSequence,
    fast: bool = True,
) -> MetaController:
    """The meta-controller (with one or two experts) of agent ``name``."""
    spec = AGENTS[name]
    if cfg.cost == "time" and fast:
        warm_up()  # keep the compilation out of the measured planning times
    mb_seed, mf_seed, mc_seed = seed.spawn(3)
    experts: list[Expert] = []
    if spec.criterion in ("mb_only", "entropy_and_cost"):
        mb_cfg = mb_config(cfg, spec)
        experts.append(MBExpert(n_states, n_actions, mb_cfg, np.random.default_rng(mb_seed), fast))
    if spec.criterion in ("mf_only", "entropy_and_cost"):
        mf_cfg = mf_config(cfg, spec)
        experts.append(MFExpert(n_states, n_actions, mf_cfg, np.random.default_rng(mf_seed), fast))
    arbitration = (
        EntropyAndCost(cfg.kappa, cfg.mc_selection, cfg.mc_beta, cfg.expertise_formula)
        if spec.criterion == "entropy_and_cost"
        else FixedExpert(0)
    )
    return MetaController(
        experts,
        arbitration,
        n_states,
        n_actions,
        np.random.default_rng(mc_seed),
        filter_weight=cfg.filter_weight,
        cost=cfg.cost,
        cost_accounting=cfg.cost_accounting,
    )


def simulate(
    world: ContinuingWorld,
    agent: MetaController,
    n_iterations: int,
    rng: np.random.Generator,
    first_start: int | None = None,
) -> dict[str, NDArray[Any]]:
    """Run the continuing task; per iteration (action) t = 1..n the arrays hold what happened.

    ``reward[t]`` is the reward of action t, ``expert[t]`` the index of the expert that chose it,
    ``cost[t]`` the cost charged for that decision, ``backups[t]`` the backups made before it.
    """
    cdf = np.cumsum(world.transition, axis=2)
    departures = world.departures
    state = (
        first_start if first_start is not None else departures[_uniform_index(rng, len(departures))]
    )
    reward_of = np.zeros(n_iterations)
    expert_of = np.zeros(n_iterations, dtype=np.int8)
    cost_of = np.zeros(n_iterations)
    backups_of = np.zeros(n_iterations, dtype=np.int64)
    seconds_of = np.zeros(n_iterations)
    action = agent.begin_episode(state, {})
    for t in range(1, n_iterations + 1):
        i = t - 1
        expert_of[i], cost_of[i] = agent.last_winner, agent.last_cost
        backups_of[i], seconds_of[i] = int(agent.last_backups.sum()), agent.last_seconds
        goal, goal_reward = world.goal_at(t)
        if state == goal:
            state, reward = departures[_uniform_index(rng, len(departures))], 0.0
        else:
            row = cdf[state, action]
            state = min(
                int(np.searchsorted(row, rng.random() * row[-1], side="right")), len(row) - 1
            )
            reward = goal_reward if state == goal else 0.0
        reward_of[i] = reward
        if t < n_iterations:
            action = agent.step(reward, state, {})
        else:
            agent.end_episode(reward, state, terminated=False)
    return {
        "reward": reward_of,
        "expert": expert_of,
        "cost": cost_of,
        "backups": backups_of,
        "seconds": seconds_of,
    }


def _uniform_index(rng: np.random.Generator, n: int) -> int:
    return min(int(rng.random() * n), n - 1)


# ------------------------------------------------------------------------------------------
# Registration


def units(cfg: HybridConfig) -> list[Unit]:
    """One unit per (agent, run)."""
    return [Unit.of(agent=a, run=r) for a in cfg.agents for r in range(cfg.n_runs)]


def run_unit(
    cfg: HybridConfig, unit: Unit, seed_seq: np.random.SeedSequence
) -> dict[str, pd.DataFrame]:
    """Simulate one run of one agent."""
    name, run = str(unit["agent"]), int(unit["run"])
    world = load_realistic_world()
    env_seed, agent_seed = seed_seq.spawn(2)
    agent = build_agent(cfg, name, world.n_states, world.n_actions, agent_seed)
    out = simulate(world, agent, cfg.n_iterations, np.random.default_rng(env_seed), cfg.first_start)
    names = np.array([e.name for e in agent.experts])
    steps = pd.DataFrame(
        {
            "agent": name,
            "run": run,
            "iteration": np.arange(1, cfg.n_iterations + 1),
            "reward": out["reward"],
            "expert": names[out["expert"]],
            "cost": out["cost"],
            "backups": out["backups"],
            "seconds": out["seconds"],
        }
    )
    summary = pd.DataFrame(
        {
            "agent": [name],
            "run": [run],
            "cumulative_reward": [out["reward"].sum()],
            "cumulative_cost": [out["cost"].sum()],
            "cumulative_backups": [int(out["backups"].sum())],
            "cumulative_seconds": [out["seconds"].sum()],
        }
    )
    return {"steps": steps, "summary": summary}


REFERENCE = HybridConfig(
    cost="time",
    mf_sampling="with_replacement",
    window_rule="reference",
    mc_selection="argmax",
    filter_weight=0.6,
    cost_accounting="reference",
    first_start=0,
)
"""The reference code's behaviour (items X26, X28-X32, X13)."""

EXPERIMENT = register(
    Experiment(
        name="massi2022-hybrid",
        description=(
            "Massi et al. 2022 §4 / Fig. 9: MB and MF experts with replay under the "
            "Entropy-and-Cost meta-controller, 38-state robot arena, goal moved at action 1601."
        ),
        config_type=HybridConfig,
        units=units,
        run_unit=run_unit,
        plot=plot_hybrid,
        presets={"paper": HybridConfig(), "reference": REFERENCE},
        quick=lambda c: dataclasses.replace(c, n_runs=3),
        cli_aliases={"runs": "n_runs", "cost": "cost", "iterations": "n_iterations"},
        claims=hybrid_claims,
        reproductions=("massi2022",),
        order=30,
    )
)
