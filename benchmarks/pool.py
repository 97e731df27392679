"""Benchmark of the pool task (issue 9).

1. Shots per second of the shot engine (the pot decision, and with the recorder's 0.9 s of
   trajectory).
2. The whole 40 x 250 study: simulate + record, write the Parquet recordings, load and validate
   them, build the MDP dataset (n = 30 / m = 5) and write it. Target: under 60 s on one core.
3. If ``pooltool`` (PyPI ``pooltool-billiards``) is importable: pot / no-pot agreement with it on
   a grid of >= 500 shots around the report layout's ghost-ball aim. Target: >= 95 %.

Usage::

    PYTHONPATH=src python benchmarks/pool.py [--participants 40] [--skip-study] [--grid-only]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from neurorl.pool.shots import shoot
from neurorl.pool.table import Layout


def shots_per_second(n_shots: int = 2000, t_min: float = 0.0) -> float:
    layout = Layout()
    rng = np.random.default_rng(0)
    angles = layout.ghost_ball_angle() + rng.normal(0.0, 2.0, n_shots)
    speeds = rng.uniform(0.8, 2.5, n_shots)
    start = time.perf_counter()
    for angle, speed in zip(angles, speeds, strict=True):
        shoot(layout, float(angle), float(speed), t_min=t_min)
    return n_shots / (time.perf_counter() - start)


def full_study(n_participants: int) -> dict[str, float]:
    from neurorl.pool.dataset import load_recordings, write_recordings
    from neurorl.pool.mdp import MDPConfig, build_mdp
    from neurorl.pool.participants import RecorderConfig, StudyConfig, generate_study

    times: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        frame, truth = generate_study(
            StudyConfig(n_participants=n_participants), RecorderConfig(), seed=0
        )
        t1 = time.perf_counter()
        path = write_recordings(frame, Path(tmp) / "recordings.parquet", {"sample_rate_hz": 90.0})
        t2 = time.perf_counter()
        recordings = load_recordings(path)
        t3 = time.perf_counter()
        dataset, report = build_mdp(recordings, MDPConfig())
        dataset.save(Path(tmp) / "mdp.parquet")
        t4 = time.perf_counter()
    times["simulate_and_record_s"] = t1 - t0
    times["write_recordings_s"] = t2 - t1
    times["load_and_validate_s"] = t3 - t2
    times["build_and_write_mdp_s"] = t4 - t3
    times["total_s"] = t4 - t0
    times["n_samples"] = float(len(frame))
    times["n_episodes"] = float(report.n_episodes)
    times["success_rate"] = float(truth["success"].mean())
    return times


def pooltool_agreement(
    n_angles: int = 101, speeds: tuple[float, ...] = (0.6, 1.0, 1.5, 2.2, 3.0)
) -> dict[str, float] | None:
    """Pot / no-pot agreement with pooltool on ``n_angles x len(speeds)`` shots (None if absent)."""
    try:
        import pooltool as pt
        from pooltool.ruleset.utils import is_ball_pocketed_in_pocket
    except ImportError:
        return None
    layout = Layout()
    table = layout.table
    offset = np.array([table.x_min, table.z_min])  # pooltool's table starts at (0, 0)
    pt_table = pt.Table.default()
    if not (
        math.isclose(pt_table.w, table.width, abs_tol=1e-4)
        and math.isclose(pt_table.l, table.length, abs_tol=1e-4)
    ):
        raise RuntimeError(
            f"pooltool's default table {pt_table.w} x {pt_table.l} differs from ours"
        )
    cue_xy = np.array(layout.cue_ball) - offset
    target_xy = np.array(layout.target_ball) - offset
    aim = layout.ghost_ball_angle()
    angles = aim + np.linspace(-3.0, 3.0, n_angles)
    ours, theirs = [], []
    for speed in speeds:
        for angle in angles:
            ours.append(shoot(layout, float(angle), speed).pocketed)
            balls = {
                "cue": pt.Ball.create("cue", xy=tuple(cue_xy)),
                "1": pt.Ball.create("1", xy=tuple(target_xy)),
            }
            system = pt.System(cue=pt.Cue(cue_ball_id="cue"), table=pt.Table.default(), balls=balls)
            system.strike(V0=speed, phi=float(angle), theta=0.0, a=0.0, b=0.0)
            pt.simulate(system, inplace=True)
            theirs.append(bool(is_ball_pocketed_in_pocket(system, "1", "lt")))
    ours_a, theirs_a = np.array(ours), np.array(theirs)
    return {
        "n_shots": float(len(ours_a)),
        "agreement": float(np.mean(ours_a == theirs_a)),
        "pot_rate_ours": float(ours_a.mean()),
        "pot_rate_pooltool": float(theirs_a.mean()),
    }


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--participants", type=int, default=40)
    parser.add_argument("--skip-study", action="store_true")
    parser.add_argument("--grid-only", action="store_true", help="only the pooltool comparison")
    args = parser.parse_args()
    results: dict[str, object] = {}
    if not args.grid_only:
        results["shots_per_s_pot_decision"] = round(shots_per_second(), 1)
        results["shots_per_s_with_0.9s_trajectory"] = round(shots_per_second(t_min=0.9), 1)
        print(json.dumps(results), flush=True)
        if not args.skip_study:
            study = full_study(args.participants)
            results["study"] = {k: round(v, 3) for k, v in study.items()}
            results["study_under_60s"] = study["total_s"] < 60.0
            print(json.dumps(results["study"]), flush=True)
    agreement = pooltool_agreement()
    results["pooltool"] = agreement if agreement is not None else "not installed (optional)"
    if agreement is not None:
        results["pooltool_agreement_ok"] = agreement["agreement"] >= 0.95
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
