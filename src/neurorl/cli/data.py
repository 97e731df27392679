"""``neurorl data ...``: the bundled experiment data, where they come from, a copy to edit."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from neurorl.cli.errors import fail, message_of

COMMAND_NAME = "data"
app = typer.Typer(
    help="The experiment data bundled with neurorl: list, export, check.",
    no_args_is_help=True,
    add_completion=False,
)


@app.command("list")
def list_data() -> None:
    """Show every bundled file: size, origin (repository, commit, licence), how it was made."""
    from rich.console import Console
    from rich.table import Table

    from neurorl.data import BUNDLED, ENV_VAR, bundled_root, data_root

    root = bundled_root()
    table = Table("file", "bytes", "origin", "how", "content", "used by")
    table.columns[0].overflow = "fold"
    for entry in BUNDLED:
        size = (root / entry.path).stat().st_size
        table.add_row(
            entry.path,
            f"{size:,}",
            entry.origin,
            entry.how,
            entry.content,
            ", ".join(entry.used_by) or "-",
        )
    console = Console()
    console.print(table)
    console.print(f"bundled in: {root}", markup=False, highlight=False)
    console.print(f"in use: {data_root()} (set ${ENV_VAR} to use another folder)", markup=False)
    console.print("provenance and licences: SOURCE.md in each folder", markup=False)


@app.command("export")
def export(
    directory: Annotated[Path, typer.Argument(help="folder to write the copy to")],
    overwrite: Annotated[bool, typer.Option(help="write into a non-empty folder")] = False,
) -> None:
    """Write a complete, editable copy of the data (with provenance notes) to DIRECTORY."""
    from neurorl.data import ENV_VAR, export_data

    try:
        written = export_data(directory, overwrite=overwrite)
    except FileExistsError as exc:
        fail(message_of(exc), exc=exc)
    typer.echo(f"wrote {len(written)} files to {directory}")
    typer.echo(f"use it with: export {ENV_VAR}={directory.resolve()}")


@app.command("check")
def check(
    directory: Annotated[
        Path | None,
        typer.Argument(help="data folder (default: $NEURORL_DATA, else the bundled copy)"),
    ] = None,
) -> None:
    """Read every data file with the experiments' loaders; name the file and line of a problem."""
    from neurorl.data import data_root
    from neurorl.robot.data_check import check_data_folder

    try:
        root = directory if directory is not None else data_root()
        checked = check_data_folder(root)
    except (OSError, ValueError) as exc:
        fail(message_of(exc), exc=exc)
    typer.echo(f"{root}: {len(checked)} files checked, all valid")
