"""Build the wheel, install it into a fresh venv outside the checkout, and run it from elsewhere.

Proves that the wheel carries the package data (the Massi 2022 inputs, the provenance notes)
and the ``neurorl`` entry point, so that ``pip install neurorl`` runs every experiment with
nothing beside it. Steps:

1. ``pip wheel --no-deps`` the checkout into a temporary folder and check that the wheel lists
   every file of ``neurorl.data.BUNDLED`` and every provenance note;
2. create a fresh venv in another temporary folder and install the wheel alone
   (``--no-deps --no-index``); its dependencies are taken from the development venv through a
   ``.pth`` line (plain path entry: the editable install's hooks there are not run), so the check
   costs seconds, not a download of every dependency;
3. from a third, empty temporary folder (neither the checkout nor ``src`` on the path), run
   ``neurorl --version`` (must equal the metadata version), ``neurorl list``, ``neurorl data
   check``, ``neurorl run massi2022-circular --quick`` and ``neurorl offline make-pendulum``, and
   check that ``neurorl`` was imported from the fresh venv.

Usage: ``python tools/check_wheel.py [--keep]`` (run by ``make check-wheel``, part of
``make test``). Exits non-zero with the failing step's output.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> str:
    started = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    took = time.perf_counter() - started
    shown = " ".join(Path(c).name if i == 0 else c for i, c in enumerate(cmd))
    if proc.returncode != 0:
        sys.exit(
            f"check-wheel: `{shown}` failed (exit {proc.returncode}) in {cwd}\n"
            f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}"
        )
    print(f"check-wheel: ok ({took:5.1f} s) {shown}")
    return proc.stdout


def _bundled_paths() -> list[str]:
    sys.path.insert(0, str(REPO / "src"))
    from neurorl.data import BUNDLED, NOTES

    return [f"neurorl/data/{e.path}" for e in BUNDLED] + [f"neurorl/data/{n}" for n in NOTES]


def main() -> None:
    """Run the three steps of the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--keep", action="store_true", help="keep the temporary folders")
    args = parser.parse_args()
    base = Path(tempfile.mkdtemp(prefix="neurorl-wheel-"))
    try:
        wheel = _build(base)
        venv_python = _install(base, wheel)
        _exercise(base, venv_python)
    finally:
        if args.keep:
            print(f"check-wheel: kept {base}")
        else:
            shutil.rmtree(base, ignore_errors=True)
    print("check-wheel: the installed wheel runs from outside the checkout")


def _build(base: Path) -> Path:
    dist = base / "dist"
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(REPO)], REPO
    )
    (wheel,) = dist.glob("neurorl-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = [p for p in _bundled_paths() if p not in names]
    if missing:
        sys.exit(f"check-wheel: {wheel.name} lacks package data: {missing}")
    stray = [n for n in names if n.endswith((".pyc", ".partial")) or "__pycache__" in n]
    if stray:
        sys.exit(f"check-wheel: {wheel.name} carries build leftovers: {stray[:5]}")
    print(f"check-wheel: {wheel.name} carries all {len(_bundled_paths())} data files")
    return wheel


def _install(base: Path, wheel: Path) -> Path:
    venv = base / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], base)
    python = venv / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)], base)
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()
    )  # fmt: skip
    # The dependencies of the development venv, as a plain path entry after the fresh venv's own.
    (site / "_neurorl_dev_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python


def _exercise(base: Path, python: Path) -> None:
    work = base / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NEURORL_DATA")}
    env["MPLBACKEND"] = "Agg"
    neurorl = str(python.parent / "neurorl")
    where = _run(
        [str(python), "-c", "import neurorl, neurorl.data as d; print(neurorl.__file__); "
         "print(d.bundled_root()); print(neurorl.__version__)"],
        work, env,
    ).split()  # fmt: skip
    venv = str(python.parent.parent)
    if not (where[0].startswith(venv) and where[1].startswith(venv)):
        sys.exit(f"check-wheel: neurorl was imported from {where[0]}, not from the fresh venv")
    version = _run([neurorl, "--version"], work, env).strip()
    if version != f"neurorl {where[2]}":
        sys.exit(f"check-wheel: --version printed {version!r}, metadata says {where[2]!r}")
    listing = _run([neurorl, "list"], work, env)
    if "massi2022-circular" not in listing:
        sys.exit(f"check-wheel: `neurorl list` does not list massi2022-circular:\n{listing}")
    _run([neurorl, "data", "check"], work, env)
    _run([neurorl, "run", "massi2022-circular", "--quick", "--out", "circular"], work, env)
    for table in ("config.json", "manifest.json"):
        if not (work / "circular" / table).is_file():
            sys.exit(f"check-wheel: the circular run wrote no {table}")
    if not list((work / "circular").glob("*.parquet")):
        sys.exit("check-wheel: the circular run wrote no table")
    _run(
        [neurorl, "offline", "make-pendulum", "--episodes", "3", "--horizon", "20",
         "--out", "pendulum.parquet"],
        work, env,
    )  # fmt: skip
    if not (work / "pendulum.parquet").is_file():
        sys.exit("check-wheel: make-pendulum wrote no dataset")


if __name__ == "__main__":
    main()
