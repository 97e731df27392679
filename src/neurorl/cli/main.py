"""``neurorl``: list, run, plot and reproduce experiments.

Other modules of :mod:`neurorl.cli` that define ``app`` (a :class:`typer.Typer`) and
``COMMAND_NAME`` are added as sub-command groups (``neurorl offline ...``, ``neurorl pool ...``);
they must import heavy dependencies (torch) inside their commands, not at module level.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from neurorl.cli.errors import fail, message_of, set_debug
from neurorl.runner.executors import make_executor
from neurorl.runner.registry import (
    Experiment,
    apply_overrides,
    discover,
    get_experiment,
)
from neurorl.runner.results import ResultsDir
from neurorl.runner.run import RunError, resume_config, run_experiment

app = typer.Typer(
    help="neurorl: neuro-inspired reinforcement learning.",
    no_args_is_help=True,
    add_completion=False,
    # Errors are reported by neurorl.cli.errors.fail; an unexpected one keeps Python's plain
    # traceback rather than rich's, whose markup would reflow file names and line numbers.
    pretty_exceptions_enable=False,
)

_COMMON = {"seed", "out", "quick", "set", "variant", "workers", "scheduler", "resume", "no-figures"}


def _print_version(value: bool) -> None:
    if value:
        from neurorl import __version__

        typer.echo(f"neurorl {__version__}")
        raise typer.Exit()


@app.callback()
def _main_options(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_print_version,
            is_eager=True,
            help="print the version (from the package metadata) and exit",
        ),
    ] = False,
    debug: Annotated[
        bool,
        typer.Option("--debug", help="show the traceback behind an error"),
    ] = False,
) -> None:
    """neurorl: neuro-inspired reinforcement learning."""
    set_debug(debug)


@app.command("list")
def list_experiments() -> None:
    """List the registered experiments with one-line descriptions."""
    table = Table("experiment", "description", "presets")
    for name, exp in sorted(discover().items()):
        table.add_row(name, exp.description, ", ".join(sorted(exp.presets)) or "-")
    Console().print(table)


def _parse_extra(args: list[str], experiment: Experiment) -> dict[str, str]:
    """Turn ``--agents 10 --cost time`` into config overrides via the experiment's aliases."""
    overrides: dict[str, str] = {}
    i = 0
    valid = sorted(experiment.cli_aliases)
    while i < len(args):
        token = args[i]
        if not token.startswith("--"):
            fail(f"unexpected argument {token!r}")
        name, _, value = token[2:].partition("=")
        if name not in experiment.cli_aliases:
            fail(
                f"{experiment.name}: unknown option --{name}; options of this experiment: "
                f"{['--' + v for v in valid]} plus the common ones "
                f"{['--' + c for c in sorted(_COMMON)]}; any config key with --set key=value"
            )
        if not value:
            if i + 1 >= len(args):
                fail(f"option --{name} needs a value")
            value = args[i + 1]
            i += 1
        overrides[experiment.cli_aliases[name]] = value
        i += 1
    return overrides


def build_config(
    experiment: Experiment,
    variant: str | None,
    quick: bool,
    aliases: dict[str, str],
    sets: list[str],
) -> Any:
    """The config of a run: preset, then ``--quick``, then aliases, then ``--set`` pairs."""
    config = experiment.default_config(variant)
    if quick and experiment.quick is not None:
        config = experiment.quick(config)
    overrides = dict(aliases)
    for item in sets:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects key=value, got {item!r}")
        overrides[key.strip()] = value.strip()
    return apply_overrides(config, overrides)


@app.command("run", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def run(
    ctx: typer.Context,
    name: Annotated[str, typer.Argument(help="experiment name (see `neurorl list`)")],
    seed: Annotated[int, typer.Option(help="run seed")] = 0,
    out: Annotated[Path | None, typer.Option(help="results directory")] = None,
    quick: Annotated[bool, typer.Option(help="a small, fast version")] = False,
    variant: Annotated[
        str | None, typer.Option(help="preset: paper (default) or reference")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    workers: Annotated[int, typer.Option(help="local worker processes")] = 1,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address")] = None,
    resume: Annotated[Path | None, typer.Option(help="resume the run in this directory")] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the figures")] = False,
) -> None:
    """Run an experiment; extra options (``--agents N``...) are the experiment's own."""
    try:
        if resume is not None:
            experiment, config, seed = resume_config(resume)
            if experiment.name != name:
                fail(f"{resume} holds a run of {experiment.name!r}, not {name!r}")
            out = resume
            saved_variant = ResultsDir(resume).config().get("variant")
        else:
            experiment = get_experiment(name)
            config = build_config(
                experiment, variant, quick, _parse_extra(ctx.args, experiment), set_ or []
            )
            saved_variant = variant
            out = out or Path("results") / name
        executor = make_executor(workers, scheduler)
        try:
            results = run_experiment(
                experiment,
                config,
                out,
                seed=seed,
                executor=executor,
                resume=resume is not None,
                variant=saved_variant,
                make_figures=not no_figures,
            )
        finally:
            executor.close()
    except (KeyError, ValueError, RunError, FileNotFoundError) as exc:
        fail(message_of(exc), exc=exc)
    typer.echo(f"results: {results.path}")
    for fig in sorted(results.figures_dir.glob("*")):
        typer.echo(f"figure: {fig}")


@app.command("plot")
def plot(directory: Annotated[Path, typer.Argument(help="a results directory")]) -> None:
    """Redraw the figures of a results directory from its saved tables."""
    try:
        results = ResultsDir(directory)
        experiment = get_experiment(results.config()["experiment"])
        figures = experiment.plot(results)
    except (KeyError, FileNotFoundError) as exc:
        fail(message_of(exc), exc=exc)
    for fig in figures:
        typer.echo(f"figure: {fig}")


@app.command("reproduce")
def reproduce(
    target: Annotated[str, typer.Argument(help="what to reproduce, e.g. massi2022 or lectures")],
    quick: Annotated[bool, typer.Option(help="small, fast versions of every experiment")] = False,
    workers: Annotated[int, typer.Option(help="local worker processes")] = 1,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address")] = None,
    out: Annotated[Path | None, typer.Option(help="output directory")] = None,
    seed: Annotated[int, typer.Option(help="run seed")] = 0,
) -> None:
    """Run every experiment of a reproduction; write ``report.md`` and ``report.html``."""
    from neurorl.analysis.report import write_report
    from neurorl.runner.reproduce import reproductions, run_reproduction

    available = reproductions()
    if target not in available:
        fail(f"unknown reproduction {target!r}; valid: {sorted(available)}")
    out = out or Path("results") / target
    try:
        collected = run_reproduction(
            target,
            out,
            quick=quick,
            seed=seed,
            executor_factory=lambda: make_executor(workers, scheduler),
        )
    except (RunError, FileExistsError) as exc:
        fail(message_of(exc), exc=exc)
    report = write_report(collected, out)
    typer.echo(f"report: {report}")
    typer.echo(f"page: {out / 'report.html'}")
    typer.echo(f"figures: {out}/*/figures/")


def _add_plugins() -> None:
    package = importlib.import_module("neurorl.cli")
    for info in pkgutil.iter_modules(package.__path__):
        if info.name == "main":
            continue
        module = importlib.import_module(f"neurorl.cli.{info.name}")
        sub = getattr(module, "app", None)
        if isinstance(sub, typer.Typer):
            app.add_typer(sub, name=getattr(module, "COMMAND_NAME", info.name))


_add_plugins()


def main() -> None:
    """Entry point of the ``neurorl`` script."""
    app(prog_name="neurorl")


if __name__ == "__main__":
    main()
    sys.exit(0)
