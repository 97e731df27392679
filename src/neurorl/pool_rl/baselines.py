r"""Trivial and reference policies for the pool shot, scored exactly like the agents.

A learning result means little without the policies that learn nothing (issue 18). Every policy
here maps raw states ``(B, d_s)`` to raw actions ``(B, 2)`` (cue angle in degrees, force
:math:`F = m\,\Delta V`), so the rollout of :func:`neurorl.pool_rl.evaluation.rollout_policy` and
the shot simulator treat it as they treat a trained agent; everything is fitted on the
*training* split only.

* :func:`constant_policy` / :func:`fit_best_constant` -- the **best constant action**: the same
  :math:`(\theta, F)` at every step and in every state. :math:`F` is the mean training force
  before the hit (so the rolled-out strike speed is the humans' on average); :math:`\theta` is the
  candidate of a grid over the training hitting angles (5-95 % quantiles, plus the mean of the
  successful shots) with the highest simulator pot rate on a seeded subsample of the *training*
  windows (ties: the candidate nearest the successful shots' mean angle). On the study's single
  layout a constant is the optimal policy, so this baseline is the bar an agent must clear.
* :class:`UniformRandomPolicy` -- actions uniform in the training actions' range, from a seeded
  generator (the floor).
* :class:`LinearBehaviourCloning` -- ridge regression of the action on the normalised state over
  every training transition (the closed form, no randomness).
* :class:`MLPBehaviourCloning` -- an MLP of the agents' widths fitted by mean-squared error in
  normalised units (tanh output in [-1, 1], Adam, seeded initialisation and batches).
* :class:`CopyStatePolicy` -- :math:`\theta_t` = the cue angle of the state,
  :math:`\operatorname{atan2}(d_z, d_x)` (the MDP's convention), :math:`F` the training mean: the
  policy that exploits the MDP's action copying its state at the same sample.
* :class:`GeometricAimer` -- :math:`\theta_t` = the ghost-ball aim of the state's layout
  (:meth:`neurorl.pool.table.Layout.ghost_ball_angle`), :math:`F` the training mean: a policy
  that knows the geometry, the ceiling up to the simulator's throw and cushion effects.

The humans' recorded actions are the last reference; they are scored in
:func:`neurorl.pool_rl.experiment_parts.human_tables`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neurorl.offline import Normalizer
from neurorl.pool.mdp import layout_from_observation
from neurorl.pool.table import Layout

FloatArray = NDArray[np.float64]
Policy = Callable[[FloatArray], FloatArray]


def constant_policy(theta_deg: float, force: float) -> Policy:
    """The policy that plays ``(theta_deg, force)`` in every state."""

    def act(states: FloatArray) -> FloatArray:
        return np.tile(np.array([theta_deg, force], float), (len(states), 1))

    return act


def fit_best_constant(
    score: Callable[[Policy], float],
    train_hit_theta: FloatArray,
    train_success: NDArray[np.bool_],
    force: float,
    n_grid: int = 15,
) -> tuple[float, float, float]:
    """``(theta, force, training pot rate)`` of the best constant action (module docstring).

    Args:
        score: pot rate of a policy rolled out on (a subsample of) the *training* windows.
        train_hit_theta: the training shots' cue angle at the hit ``(N,)``.
        train_success: their recorded outcomes ``(N,)``.
        force: the constant force (the training mean before the hit).
        n_grid: angles on the 5-95 % quantile grid (>= 2).

    Raises:
        ValueError: no training shot, no successful one, or ``n_grid < 2``.
    """
    theta = np.asarray(train_hit_theta, float)
    ok = np.asarray(train_success, bool)
    if n_grid < 2:
        raise ValueError(f"fit_best_constant: n_grid must be >= 2, got {n_grid}")
    if theta.size == 0 or not ok.any():
        raise ValueError("fit_best_constant needs training shots with at least one success")
    centre = float(theta[ok].mean())
    lo, hi = np.quantile(theta, (0.05, 0.95))
    candidates = np.unique(np.append(np.linspace(lo, hi, n_grid), centre))
    rates = np.array([score(constant_policy(float(t), force)) for t in candidates])
    best = np.flatnonzero(rates == rates.max())
    pick = best[np.argmin(np.abs(candidates[best] - centre))]
    return float(candidates[pick]), float(force), float(rates[pick])


@dataclass(frozen=True, slots=True)
class UniformRandomPolicy:
    """Actions uniform in ``[low, high]`` per dimension, drawn from ``rng`` at every call."""

    low: tuple[float, float]
    """Lower action bounds (deg, force): the training minimum."""
    high: tuple[float, float]
    """Upper action bounds: the training maximum."""
    rng: np.random.Generator
    """The policy's own stream."""

    def __call__(self, states: FloatArray) -> FloatArray:
        """``(B, 2)`` uniform actions."""
        out: FloatArray = self.rng.uniform(self.low, self.high, size=(len(states), 2))
        return out


@dataclass(frozen=True, slots=True)
class LinearBehaviourCloning:
    r"""Ridge regression :math:`a_n = W^\top [s_n, 1]` in normalised units, mapped back to raw."""

    weights: FloatArray
    """``(d_s + 1, 2)`` coefficients (last row: intercept)."""
    normalizer: Normalizer
    """The training split's scaling."""

    @classmethod
    def fit(
        cls, states: FloatArray, actions: FloatArray, normalizer: Normalizer, ridge: float = 1e-3
    ) -> LinearBehaviourCloning:
        """Fit on raw training transitions ``states (N, d_s)``, ``actions (N, 2)``."""
        if len(states) != len(actions) or len(states) < 2:
            raise ValueError(
                f"LinearBehaviourCloning.fit: need >= 2 paired rows, got {len(states)} states "
                f"and {len(actions)} actions"
            )
        x = _design(normalizer.normalize_observation(states))
        y = normalizer.normalize_action(actions)
        weights = np.linalg.solve(x.T @ x + ridge * np.eye(x.shape[1]), x.T @ y)
        return cls(np.asarray(weights, float), normalizer)

    def __call__(self, states: FloatArray) -> FloatArray:
        """Raw actions for raw states (clipped to the training action range)."""
        pred = np.clip(_design(self.normalizer.normalize_observation(states)) @ self.weights, -1, 1)
        return np.asarray(self.normalizer.denormalize_action(pred), float)


def _design(x: NDArray[np.floating[Any]]) -> FloatArray:
    return np.concatenate([np.asarray(x, float), np.ones((len(x), 1))], axis=1)


class MLPBehaviourCloning:
    """An MLP fitted by mean-squared error to the training actions (normalised units)."""

    def __init__(
        self,
        states: FloatArray,
        actions: FloatArray,
        normalizer: Normalizer,
        hidden: Sequence[int],
        steps: int,
        seed: int,
        batch_size: int = 256,
        learning_rate: float = 1e-3,
    ) -> None:
        """Fit on raw training transitions; ``seed`` seeds the weights and the batches."""
        import torch

        from neurorl.offline.nets import backward, make_mlp

        if steps < 1 or len(states) != len(actions) or len(states) < 1:
            raise ValueError(
                f"MLPBehaviourCloning: need steps >= 1 and paired rows, got steps={steps}, "
                f"{len(states)} states, {len(actions)} actions"
            )
        self.normalizer = normalizer
        generator = torch.Generator().manual_seed(seed)
        self.net = make_mlp(states.shape[1], hidden, actions.shape[1], generator)
        x = torch.from_numpy(normalizer.normalize_observation(states).astype(np.float32))
        y = torch.from_numpy(normalizer.normalize_action(actions).astype(np.float32))
        optimizer = torch.optim.Adam(self.net.parameters(), lr=learning_rate)
        rng = np.random.default_rng(seed)
        self.losses: list[float] = []
        for _ in range(steps):
            index = torch.from_numpy(rng.integers(0, len(x), size=min(batch_size, len(x))))
            loss = ((torch.tanh(self.net(x[index])) - y[index]) ** 2).mean()
            optimizer.zero_grad()
            backward(loss)
            optimizer.step()
            self.losses.append(float(loss.detach()))

    def __call__(self, states: FloatArray) -> FloatArray:
        """Raw actions for raw states."""
        import torch

        obs = torch.from_numpy(self.normalizer.normalize_observation(states).astype(np.float32))
        with torch.no_grad():
            out = torch.tanh(self.net(obs)).numpy().astype(float)
        return np.asarray(self.normalizer.denormalize_action(out), float)


@dataclass(frozen=True, slots=True)
class CopyStatePolicy:
    """The state's own cue angle ``atan2(cuedir_z, cuedir_x)`` and a constant force."""

    direction: tuple[int, int]
    """Columns of ``cuedir_x`` and ``cuedir_z``."""
    force: float
    """The constant force (the training mean)."""

    def __call__(self, states: FloatArray) -> FloatArray:
        """``(B, 2)`` actions."""
        theta = np.degrees(np.arctan2(states[:, self.direction[1]], states[:, self.direction[0]]))
        return np.stack([theta, np.full(len(states), self.force)], axis=1)


def aim_angles(states: FloatArray, names: Sequence[str], base: Layout) -> FloatArray:
    """``(B,)`` ghost-ball aim (degrees, the MDP's convention) of each state's layout."""
    return np.array(
        [layout_from_observation(s, names, base).ghost_ball_angle() for s in states], float
    )


@dataclass(frozen=True, slots=True)
class GeometricAimer:
    """Aims at the ghost ball of the state's layout; constant force (the ceiling)."""

    names: tuple[str, ...]
    """The state's feature names."""
    base: Layout
    """Table and physics of the layouts read off the states."""
    force: float
    """The constant force (the training mean)."""

    def __call__(self, states: FloatArray) -> FloatArray:
        """``(B, 2)`` actions."""
        theta = aim_angles(states, self.names, self.base)
        return np.stack([theta, np.full(len(states), self.force)], axis=1)
