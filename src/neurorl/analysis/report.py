"""``neurorl reproduce``: run a reproduction's experiments and write ``report.md``.

The report shows each figure next to the paper's claim it checks and the number this run
measured (the experiments' ``claims`` functions read saved tables only).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from neurorl.experiments.registry import Experiment, discover
from neurorl.runner.executors import Executor
from neurorl.runner.results import ResultsDir, atomic_write_text, now_iso
from neurorl.runner.run import run_experiment


def reproductions() -> dict[str, list[Experiment]]:
    """Reproduction name -> its experiments, in run order."""
    groups: dict[str, list[Experiment]] = {}
    for exp in discover().values():
        for name in exp.reproductions:
            groups.setdefault(name, []).append(exp)
    for exps in groups.values():
        exps.sort(key=lambda e: (e.order, e.name))
    return groups


def reproduce_all(
    target: str,
    out: Path,
    quick: bool,
    seed: int,
    executor_factory: Callable[[], Executor],
) -> Path:
    """Run (or resume) every experiment of ``target`` under ``out`` and write the report."""
    sections = [
        f"# Reproduction: {target}\n",
        f"Generated {now_iso()} with seed {seed}{' (--quick)' if quick else ''}.\n",
    ]
    summary: list[tuple[str, str, str]] = []
    executor = executor_factory()  # one pool for all experiments: workers start once
    try:
        _run_all(target, out, quick, seed, executor, sections, summary)
    finally:
        executor.close()
    table = ["\n## Summary\n", "| experiment | claim | verdict |", "|---|---|---|"]
    table += [f"| {e} | {c} | {v} |" for e, c, v in summary]
    report = out / "report.md"
    atomic_write_text(report, "\n".join(sections + table) + "\n")
    return report


def _run_all(
    target: str,
    out: Path,
    quick: bool,
    seed: int,
    executor: Executor,
    sections: list[str],
    summary: list[tuple[str, str, str]],
) -> None:
    for exp in reproductions()[target]:
        if quick and not exp.in_quick_reproduction:
            sections.append(f"\n## {exp.name}\n\nSkipped with --quick (run without it).\n")
            continue
        config = exp.default_config()
        if quick and exp.quick is not None:
            config = exp.quick(config)
        exp_dir = out / exp.name
        resume = ResultsDir(exp_dir).config_path.exists() and _same_run(exp_dir, exp, config, seed)
        if not resume and exp_dir.exists() and ResultsDir(exp_dir).finished_units():
            raise FileExistsError(f"{exp_dir} holds another run; remove it or choose another --out")
        results = run_experiment(exp, config, exp_dir, seed=seed, executor=executor, resume=resume)
        sections.append(f"\n## {exp.name}\n\n{exp.description}\n")
        claims = exp.claims(results) if exp.claims is not None else []
        shown: set[str] = set()
        for claim in claims:
            verdict = {True: "holds", False: "does NOT hold", None: "undecided"}[claim.holds]
            summary.append((exp.name, claim.claim, verdict))
            sections.append(
                f"\n**Claim.** {claim.claim}\n\n**Measured.** {claim.measured} (**{verdict}**)\n"
            )
            if claim.figure and claim.figure not in shown:
                # each figure once, under the first claim it supports
                shown.add(claim.figure)
                sections.append(f"\n![{claim.figure}]({exp.name}/figures/{claim.figure})\n")
        for fig in sorted(results.figures_dir.glob("*.png")):
            if fig.name not in shown:
                sections.append(f"\n![{fig.name}]({exp.name}/figures/{fig.name})\n")


def _same_run(exp_dir: Path, exp: Experiment, config: object, seed: int) -> bool:
    from neurorl.experiments.registry import config_to_dict

    saved = ResultsDir(exp_dir).config()
    return bool(
        saved.get("experiment") == exp.name
        and saved.get("seed") == seed
        and saved.get("config") == json.loads(json.dumps(config_to_dict(config)))
    )
