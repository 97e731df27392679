"""Render a reproduction's ``report.html`` in headless Chromium and check what the browser shows.

Usage::

    python tools/screenshot_report.py REPORT_HTML OUT_PNG [--report-md REPORT_MD]

Writes a screenshot of the page's top (1280 x 4000 pixels by default) to ``OUT_PNG``, checks
that it is not blank and that the verdict badges are drawn in their colours, then asks Chromium
for the DOM after rendering (``--dump-dom``) and checks that it holds the claims of
``report.md`` (beside ``REPORT_HTML`` unless given): the same claims (experiment, the paper's
words, the measurement, the verdict), as many of each verdict. Needs Debian's ``chromium`` (``apt-get install chromium``) and
the project's environment (``neurorl``, ``matplotlib``). Exits 0 when every check passes,
1 when one fails, 2 when Chromium is missing or fails.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

DEFAULT_CHROMIUM = "/usr/bin/chromium"
INSTALL_HINT = "install Debian's chromium: apt-get install chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
]
# The badges' fill colours in report_html's style sheet (the header's counts always show all).
BADGE_RGB = {
    "holds": (0x1A, 0x7F, 0x37),
    "does NOT hold": (0xCF, 0x22, 0x2E),
    "undecided": (0x9A, 0x67, 0x00),
}


class CheckFailed(Exception):
    """A check of the rendered page failed."""


def find_chromium(requested: str | None) -> str | None:
    """The Chromium binary to use: the one asked for, else /usr/bin/chromium, else PATH's."""
    if requested is not None:
        return requested if Path(requested).is_file() else None
    if Path(DEFAULT_CHROMIUM).is_file():
        return DEFAULT_CHROMIUM
    return shutil.which("chromium")


def chromium(binary: str, args: list[str], timeout: float) -> subprocess.CompletedProcess[str]:
    """Run Chromium headless with a fresh profile folder; raise on failure."""
    with tempfile.TemporaryDirectory(prefix="neurorl-chromium-") as profile:
        command = [binary, *FLAGS, f"--user-data-dir={profile}", *args]
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)
    if done.returncode != 0:
        raise RuntimeError(
            f"chromium exited with {done.returncode}: {' '.join(command)}\n{done.stderr[-3000:]}"
        )
    return done


def check_screenshot(png: Path, width: int, height: int) -> str:
    """Check that the screenshot has the window's size, is not blank and shows the badges."""
    import matplotlib.image
    import numpy as np

    if not png.is_file() or png.stat().st_size == 0:
        raise CheckFailed(f"chromium wrote no screenshot at {png}")
    image = matplotlib.image.imread(png)
    pixels = np.round(np.asarray(image)[..., :3] * 255).astype(np.int16)
    if pixels.shape[:2] != (height, width):
        raise CheckFailed(
            f"screenshot is {pixels.shape[1]}x{pixels.shape[0]}, not {width}x{height}"
        )
    ink = float(np.mean(np.any(pixels < 235, axis=-1)))
    colours = len(np.unique(pixels.reshape(-1, 3)[::7], axis=0))
    if ink < 0.02 or colours < 50:
        raise CheckFailed(f"screenshot looks blank ({ink:.1%} non-white pixels, {colours} colours)")
    missing = []
    for verdict, rgb in BADGE_RGB.items():
        close = np.all(np.abs(pixels - np.array(rgb)) <= 8, axis=-1)
        if int(close.sum()) < 40:
            missing.append(verdict)
    if missing:
        raise CheckFailed(f"no badge coloured for {missing}: was the style sheet applied?")
    return (
        f"screenshot {width}x{height}: {ink:.1%} non-white pixels, {colours} colours, badges drawn"
    )


def check_dom(dom: str, markdown: str) -> str:
    """Check that the rendered DOM holds report.md's claims with the same verdicts."""
    from neurorl.analysis.report import read_markdown_claims
    from neurorl.analysis.report_html import read_html_claims

    expected = read_markdown_claims(markdown)
    shown = read_html_claims(dom)
    want = Counter(verdict for *_, verdict in expected)
    got = Counter(verdict for *_, verdict in shown)
    if not expected:
        raise CheckFailed("report.md has no claims to compare")
    if got != want:
        raise CheckFailed(f"claims by verdict: DOM {dict(got)}, report.md {dict(want)}")
    # the page groups the claims by figure, so their order may differ from report.md's
    only_md = Counter(expected) - Counter(shown)
    only_dom = Counter(shown) - Counter(expected)
    if only_md or only_dom:
        raise CheckFailed(
            f"claims differ: only in report.md {sorted(only_md)}; only in the DOM {sorted(only_dom)}"
        )
    if "<img" in dom and 'src="data:image/png;base64,' not in dom:
        raise CheckFailed("the DOM's images are not embedded data URIs")
    counts = ", ".join(f"{n} {v}" for v, n in sorted(want.items()))
    return f"DOM holds report.md's {len(expected)} claims ({counts})"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("report_html", type=Path)
    parser.add_argument("out_png", type=Path)
    parser.add_argument("--report-md", type=Path, help="default: report.md beside REPORT_HTML")
    parser.add_argument("--chromium", help=f"Chromium binary (default {DEFAULT_CHROMIUM})")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=4000)
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per Chromium run")
    args = parser.parse_args(argv)

    binary = find_chromium(args.chromium)
    if binary is None:
        print(f"error: chromium not found; {INSTALL_HINT}", file=sys.stderr)
        return 2
    html = args.report_html.resolve()
    md = (args.report_md or html.with_name("report.md")).resolve()
    for path in (html, md):
        if not path.is_file():
            print(f"error: {path} does not exist", file=sys.stderr)
            return 2
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))  # outside the venv too
    os.environ.setdefault("MPLBACKEND", "Agg")
    png = args.out_png.resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    url = html.as_uri()
    try:
        size = f"--window-size={args.width},{args.height}"
        chromium(binary, [f"--screenshot={png}", size, url], args.timeout)
        dom = chromium(binary, ["--dump-dom", size, url], args.timeout).stdout
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        print(check_screenshot(png, args.width, args.height))
        print(check_dom(dom, md.read_text(encoding="utf-8")))
    except CheckFailed as exc:
        print(f"FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"ok: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
