"""Figures, ``summary.json`` and claims of ``pool-offline-rl``, from the saved tables only.

Figures (names under ``figures/``; report numbers in brackets):

* ``losses_<algo>.png``: actor and critic losses over training [5.1, 5.3, 5.5];
* ``actions_<algo>.png``: cue angle and force at the hit, agent vs human, with the ranges
  [5.2, 5.4, 5.6];
* ``success_test.png``: mean success over the test shots, agents vs humans (metric, hard range,
  simulator) [5.7];
* ``rollout_<algo>.gif``: 2-D animation of a rollout, agent cue vs the human's reference cue [5.8];
* ``simulator_success.png``: success in the shot simulator over training steps [5.10];
* ``cueball_angle.png``: the cue-ball trajectory angle over training vs the humans' [5.11];
* ``ope_vs_simulator.png``: WIS (and FQE) estimates next to the simulator and metric rates;
* ``adaptation.png``: the agent's adaptation to the rotation beside the two human groups, with
  linear and exponential fits compared by AIC (``neurorl.pool.analysis.fit_adaptation``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neurorl.core.io import write_json
from neurorl.pool.analysis import ADAPTATION_MODELS
from neurorl.runner.registry import Claim
from neurorl.runner.results import ResultsDir

SUMMARY_METRICS = (
    "test_success_rate",
    "hard_range_success_rate",
    "simulator_success_rate",
    "wis_estimate",
)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _table(results: ResultsDir, name: str) -> pd.DataFrame | None:
    return results.table(name) if name in results.tables() else None


def summary(results: ResultsDir) -> dict[str, Any]:
    """``summary.json``: per algorithm the rates and OPE estimates; the human rate once."""
    table = results.table("summary")
    out: dict[str, Any] = {"algorithms": {}}
    for source, part in table.groupby("source", sort=False):
        values = {str(m): float(v) for m, v in zip(part["metric"], part["value"], strict=True)}
        if source == "human":
            out.update(values)
        else:
            out["algorithms"][str(source)] = values
    crit = _table(results, "criterion")
    if crit is not None:
        row = crit.iloc[0]
        out["success_range_deg"] = [float(row.range_lo), float(row.range_hi)]
        out["hard_range_deg"] = [float(row.hard_lo), float(row.hard_hi)]
        out["force_threshold"] = float(row.force_threshold)
    selection = _table(results, "td3bc_alpha_selection")
    if selection is not None and not selection.empty:
        out["td3bc_alpha_validation"] = [
            {
                "alpha": float(r["alpha"]),
                "validation_success_rate": float(r["validation_success_rate"]),
            }
            for r in selection.to_dict("records")
        ]
        out["td3bc_selected_alpha"] = selected_alpha(selection)
    fits = adaptation_fits(results)
    if fits is not None:
        out["adaptation_fits"] = [
            {
                "group": str(r["group"]),
                "model": str(r["model"]),
                "aic": float(r["aic"]),
                "best": bool(r["best"]),
            }
            for r in fits.to_dict("records")
        ]
    return out


def selected_alpha(selection: pd.DataFrame) -> float:
    """The arg-max of the validation table (first in grid order on ties)."""
    best = int(np.argmax(selection["validation_success_rate"].to_numpy()))
    return float(selection["alpha"].iloc[best])


def adaptation_fits(results: ResultsDir) -> pd.DataFrame | None:
    """Linear vs exponential fits of every curve (humans per group, agent) over the rotation."""
    curves = _table(results, "adaptation")
    if curves is None or curves.empty:
        return None
    from neurorl.pool.analysis import fit_adaptation

    rotated = curves[curves["source"] == "agent"]["block"]
    blocks = (int(rotated.min()), int(rotated.max())) if len(rotated) else (4, 9)
    return fit_adaptation(curves[["group", "trial", "mean", "sem", "size", "block"]], blocks)


def plot(results: ResultsDir) -> list[Path]:
    """Every figure of the module docstring, plus ``summary.json`` in the results directory."""
    write_json(results.path / "summary.json", summary(results))
    out = results.figures_dir
    paths: list[Path] = []
    losses = _table(results, "losses")
    shots = _table(results, "agent_shots")
    crit = results.table("criterion").iloc[0]
    if losses is not None:
        paths += [plot_losses(part, str(algo), out) for algo, part in losses.groupby("algo")]
    if shots is not None:
        paths += [plot_actions(part, str(algo), crit, out) for algo, part in shots.groupby("algo")]
    paths.append(plot_success(results.table("summary"), out))
    evaluations = _table(results, "training_eval")
    if evaluations is not None:
        paths += plot_training(evaluations, results.table("human_shots"), out)
    ope = _table(results, "ope")
    if ope is not None:
        paths.append(plot_ope(ope, results.table("summary"), out))
    rollouts = _table(results, "rollouts")
    if rollouts is not None:
        paths += [
            animate_rollout(part, str(algo), crit, out) for algo, part in rollouts.groupby("algo")
        ]
    fits = adaptation_fits(results)
    if fits is not None:
        paths.append(plot_adaptation(results.table("adaptation"), fits, out))
    return paths


def plot_losses(losses: pd.DataFrame, algo: str, out: Path) -> Path:
    """Actor and critic losses against the gradient step [Figs 5.1, 5.3, 5.5]."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, column in zip(axes, ("actor_loss", "critic_loss"), strict=True):
        if column in losses:
            rows = losses.dropna(subset=[column])
            ax.plot(rows["step"], rows[column])
        ax.set(
            xlabel="gradient step",
            ylabel=column.replace("_", " "),
            title=f"{algo}: {column.replace('_', ' ')}",
        )
    fig.tight_layout()
    return _save(fig, out / f"losses_{algo}.png")


def plot_actions(shots: pd.DataFrame, algo: str, crit: pd.Series, out: Path) -> Path:
    """Cue angle and force at the hit, agent (rollout) vs human, per test shot [5.2, 5.4, 5.6]."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    x = shots["shot"]
    axes[0].plot(x, shots["human_theta_hit"], ".", color="tab:green", ms=3, label="human")
    axes[0].plot(x, shots["theta_hit"], ".", color="tab:blue", ms=3, label=f"agent ({algo})")
    axes[0].axhspan(
        crit.range_lo, crit.range_hi, color="tab:orange", alpha=0.15, label="success range"
    )
    axes[0].axhspan(crit.hard_lo, crit.hard_hi, color="tab:red", alpha=0.15, label="hard range")
    axes[0].set(xlabel="test shot", ylabel="cue angle at hit (deg)")
    axes[0].legend(fontsize=7)
    axes[1].plot(x, shots["human_force_hit"], ".", color="tab:green", ms=3, label="human")
    axes[1].plot(x, shots["force_hit"], ".", color="tab:blue", ms=3, label=f"agent ({algo})")
    axes[1].axhline(crit.force_threshold, color="k", ls=":", label="force threshold")
    axes[1].set(xlabel="test shot", ylabel="force at hit (m dV)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out / f"actions_{algo}.png")


def plot_success(table: pd.DataFrame, out: Path) -> Path:
    """Mean success over the test shots: agents vs humans, three ways of scoring [5.7]."""
    plt = _pyplot()
    values = table.set_index(["source", "metric"])["value"]
    human = {
        "metric": "human_metric_success_rate",
        "hard": "human_hard_range_success_rate",
        "simulator": "human_simulator_success_rate",
        "recorded": "human_test_success_rate",
    }
    agent = {
        "metric": "test_success_rate",
        "hard": "hard_range_success_rate",
        "simulator": "simulator_success_rate",
    }
    sources = [s for s in table["source"].unique() if s != "human"]
    fig, ax = plt.subplots(figsize=(7, 4))
    kinds = ["recorded", "metric", "hard", "simulator"]
    width = 0.8 / (len(sources) + 1)
    for j, source in enumerate(["human", *sources]):
        names = human if source == "human" else agent
        heights = [
            float(values.get((source, names[k]), np.nan)) if k in names else np.nan for k in kinds
        ]
        ax.bar(np.arange(len(kinds)) + j * width, heights, width, label=source)
    ax.set_xticks(
        np.arange(len(kinds)) + width * len(sources) / 2,
        ["recorded outcome", "angle range + force", "hard range + force", "simulator"],
    )
    ax.set(ylabel="mean success over test shots", ylim=(0, 1))
    ax.legend()
    fig.tight_layout()
    return _save(fig, out / "success_test.png")


def plot_training(evaluations: pd.DataFrame, human: pd.DataFrame, out: Path) -> list[Path]:
    """Simulator success over training [5.10] and the cue-ball trajectory angle [5.11]."""
    plt = _pyplot()
    paths = []
    for column, human_value, name, label in (
        (
            "simulator_success_rate",
            float(human["simulator_success"].mean()),
            "simulator_success.png",
            "success in the simulator",
        ),
        (
            "cue_ball_angle_mean",
            float(human["theta_hit"].mean()),
            "cueball_angle.png",
            "cue-ball trajectory angle (deg)",
        ),
    ):
        fig, ax = plt.subplots(figsize=(6, 3.8))
        for algo, part in evaluations.groupby("algo"):
            ax.plot(part["step"], part[column], marker="o", ms=3, label=f"agent ({algo})")
        ax.axhline(human_value, color="tab:green", ls="--", label="humans (test shots)")
        ax.set(xlabel="gradient step", ylabel=label)
        ax.legend()
        fig.tight_layout()
        paths.append(_save(fig, out / name))
    return paths


def plot_ope(ope: pd.DataFrame, table: pd.DataFrame, out: Path) -> Path:
    """OPE estimates next to the simulator-executed and the metric success rates."""
    plt = _pyplot()
    values = table.set_index(["source", "metric"])["value"]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    algos = list(ope["algo"].unique())
    kinds = [f"{e}_estimate" for e in ope["estimator"].unique()] + [
        "simulator_success_rate",
        "test_success_rate",
    ]
    width = 0.8 / len(kinds)
    for j, kind in enumerate(kinds):
        ax.bar(
            np.arange(len(algos)) + j * width,
            [float(values.get((a, kind), np.nan)) for a in algos],
            width,
            label=kind,
        )
    ax.set_xticks(np.arange(len(algos)) + width * (len(kinds) - 1) / 2, algos)
    ax.set(ylabel="success / value", ylim=(0, 1), title="off-policy estimates vs the simulator")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out / "ope_vs_simulator.png")


def animate_rollout(rows: pd.DataFrame, algo: str, crit: pd.Series, out: Path) -> Path:
    """GIF of the first stored rollout: table, balls, pocket, agent cue (blue), human cue (green) [5.8]."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    shot = rows[rows["shot"] == rows["shot"].iloc[0]]
    agent = shot[shot["who"] == "agent"].sort_values("step")
    human = shot[shot["who"] == "human"].sort_values("step")
    fig, ax = plt.subplots(figsize=(4.5, 6))
    first = agent.iloc[0]
    ax.add_patch(
        plt.Circle((first.cueballpos_x, first.cueballpos_z), 0.028, color="white", ec="k", zorder=3)
    )
    ax.add_patch(
        plt.Circle((first.targetballpos_x, first.targetballpos_z), 0.028, color="tab:red", zorder=3)
    )
    ax.add_patch(plt.Circle((first.cornerpos_x, first.cornerpos_z), 0.06, color="k", zorder=2))
    (agent_line,) = ax.plot([], [], color="tab:blue", lw=3, label="agent cue")
    (human_line,) = ax.plot([], [], color="tab:green", lw=3, alpha=0.7, label="human cue")
    # the aim lines continue each cue past its tip, so sub-degree differences become visible
    (agent_aim,) = ax.plot([], [], color="tab:blue", lw=0.8, ls="--")
    (human_aim,) = ax.plot([], [], color="tab:green", lw=0.8, ls="--")
    text = ax.text(0.02, 0.98, "", transform=ax.transAxes, fontsize=6, va="top", color="white")
    xs = np.concatenate(
        [shot.cueposback_x, shot.cueposfront_x, shot.cornerpos_x, shot.targetballpos_x]
    )
    zs = np.concatenate(
        [shot.cueposback_z, shot.cueposfront_z, shot.cornerpos_z, shot.targetballpos_z]
    )
    ax.set(
        xlim=(xs.min() - 0.1, xs.max() + 0.1),
        ylim=(zs.min() - 0.1, zs.max() + 0.1),
        aspect="equal",
        xlabel="x (m)",
        ylabel="z (m)",
    )
    ax.set_facecolor("#2e7d32")
    ax.legend(loc="lower right", fontsize=7)
    reach = (
        float(
            np.hypot(
                first.targetballpos_x - first.cueballpos_x,
                first.targetballpos_z - first.cueballpos_z,
            )
        )
        + 0.2
    )

    def aim(row: Any) -> tuple[list[float], list[float]]:
        dx, dz = row.cueposfront_x - row.cueposback_x, row.cueposfront_z - row.cueposback_z
        scale = reach / float(np.hypot(dx, dz))
        return [row.cueposfront_x, row.cueposfront_x + scale * dx], [
            row.cueposfront_z,
            row.cueposfront_z + scale * dz,
        ]

    def draw(step: int) -> tuple[Any, ...]:
        a, h = agent.iloc[step], human.iloc[step]
        agent_line.set_data([a.cueposback_x, a.cueposfront_x], [a.cueposback_z, a.cueposfront_z])
        human_line.set_data([h.cueposback_x, h.cueposfront_x], [h.cueposback_z, h.cueposfront_z])
        agent_aim.set_data(*aim(a))
        human_aim.set_data(*aim(h))
        text.set_text(
            f"step {step}/{len(agent) - 1}: agent {a.theta:.3f} deg, human {h.theta:.3f} deg\n"
            f"success range [{crit.range_lo:.3f}, {crit.range_hi:.3f}]"
        )
        return agent_line, human_line, agent_aim, human_aim, text

    animation = FuncAnimation(fig, draw, frames=len(agent), blit=False)
    path = out / f"rollout_{algo}.gif"
    animation.save(str(path), writer=PillowWriter(fps=2))
    plt.close(fig)
    return path


def plot_adaptation(curves: pd.DataFrame, fits: pd.DataFrame, out: Path) -> Path:
    """The agent's adaptation beside the human groups', with the fitted models [next step, ch. 6]."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, source in zip(axes, ("human", "agent"), strict=True):
        part_all = curves[curves["source"] == source]
        for group, curve in part_all.groupby("group"):
            line = ax.plot(curve["trial"], curve["mean"], ".", ms=4, label=str(group))[0]
            rotated = curve[curve["block"].between(*_block_span(curves))]
            for fit in fits[fits["group"] == group].to_dict("records"):
                x = rotated["trial"].to_numpy(float)
                y = ADAPTATION_MODELS[str(fit["model"])](x - x.min(), *list(fit["params"]))
                ax.plot(
                    x,
                    y,
                    "-" if fit["best"] else ":",
                    color=line.get_color(),
                    label=f"{group}: {fit['model']} (AIC {fit['aic']:.1f})",
                )
        ax.axhline(0, color="k", lw=0.6)
        xlabel = "trial" if source == "human" else "trial-equivalent of continued training"
        ax.set(xlabel=xlabel, title=f"{source}s" if source == "human" else "offline-RL agent")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6)
    axes[0].set_ylabel("cue-ball direction - baseline (deg)")
    fig.tight_layout()
    return _save(fig, out / "adaptation.png")


def _block_span(curves: pd.DataFrame) -> tuple[int, int]:
    agent = curves[curves["source"] == "agent"]["block"]
    return (int(agent.min()), int(agent.max())) if len(agent) else (4, 9)


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def claims(results: ResultsDir) -> list[Claim]:
    """The report's findings checked on the saved summary."""
    data = summary(results)
    human = data.get("human_test_success_rate", math.nan)
    out = []
    for algo, values in data["algorithms"].items():
        rate, sim = (
            values.get("test_success_rate", math.nan),
            values.get("simulator_success_rate", math.nan),
        )
        out.append(
            Claim(
                "The agent's test success is similar to the humans' (Fig. 5.7, about 40 %)",
                f"{algo}: metric {rate:.3f}, simulator {sim:.3f}; humans (recorded) {human:.3f}",
                bool(rate >= human - 0.05),
                "success_test.png",
            )
        )
    validation = data.get("td3bc_alpha_validation")
    if validation:
        used = data["algorithms"].get("td3bc", {}).get("alpha", math.nan)
        table = ", ".join(f"{v['alpha']:g}: {v['validation_success_rate']:.3f}" for v in validation)
        out.append(
            Claim(
                "TD3+BC's alpha is the arg-max of the validation success (held-out training shots)",
                f"validation success by alpha {table}; selected {data['td3bc_selected_alpha']:g}, "
                f"used {used:g}",
                bool(used == data["td3bc_selected_alpha"]),
                None,
            )
        )
    fits = data.get("adaptation_fits")
    if fits:
        best = {f["group"]: f["model"] for f in fits if f["best"]}
        out.append(
            Claim(
                "Reward-based human adaptation is roughly linear, error-based roughly exponential (Fig. 2.3)",
                ", ".join(f"{g}: {m}" for g, m in best.items()),
                best.get("reward") == "linear" and best.get("error") == "exponential"
                if best
                else None,
                "adaptation.png",
            )
        )
    return out
