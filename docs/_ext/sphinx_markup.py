"""Griffe extension for the documentation site: Sphinx markup in docstrings -> Markdown.

The docstrings of neurorl follow the Google style, with a few reStructuredText constructs that
Markdown does not know. Before mkdocstrings renders a docstring, this extension rewrites the text
of the docstring in memory (the source files are not touched):

* doctest blocks (``>>>`` lines and their output, up to a blank line) into ``pycon`` code blocks,
  except inside an ``Examples:`` section, which griffe already renders as code;
* literal blocks introduced by a paragraph ending in ``::`` into code blocks;
* ``.. math::`` directives into ``tex`` code blocks;
* simple reStructuredText tables (``====  ====`` borders) into Markdown tables;
* the roles ``:class:``, ``:func:``, ``:meth:``, ``:mod:``, ``:data:``, ``:attr:``, ``:exc:``,
  ``:obj:`` and ``:const:`` into optional cross-references (a link when the target is rendered
  somewhere on the site, plain code otherwise: never a warning), and ``:math:`` and any other
  role into code spans.

Used by ``mkdocs.yml`` (``plugins.mkdocstrings.handlers.python.options.extensions``).
"""

from __future__ import annotations

import ast
import html
import re
import textwrap
from collections.abc import Callable
from typing import Any

import griffe

_XREF_ROLES = {"class", "func", "meth", "mod", "data", "attr", "exc", "obj", "const"}
_ROLE = re.compile(r"(?<![\w:`]):(?P<role>[a-z]+(?::[a-z]+)?):`(?P<text>[^`]+)`")
_DOCTEST = re.compile(r"^(?P<indent>\s*)>>>(\s|$)")
_EXAMPLES = re.compile(r"^(?P<indent>\s*)Examples:\s*$")
_MATH = re.compile(r"^(?P<indent>\s*)\.\. math::\s*(?P<rest>.*)$")
_BORDER = re.compile(r"^\s*=+(\s+=+)+\s*$")
_FENCE = re.compile(r"^\s*(```|~~~)")
_FENCED_BLOCK = re.compile(r"(^[ \t]*```[^\n]*\n.*?^[ \t]*```[ \t]*$)", re.M | re.S)

# A block handler gets the lines, the index of the current line and the output so far; it
# appends its Markdown and returns the index of the first line it did not consume, or None when
# the current line does not start its kind of block.
Handler = Callable[[list[str], int, list[str]], "int | None"]


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _separate(out: list[str], indent: int) -> None:
    """End the paragraph above a new block; a section title (less indented) stays attached."""
    if out and out[-1].strip() and _indent(out[-1]) >= indent:
        out.append("")


def _fence(out: list[str], indent: int, language: str, body: list[str]) -> None:
    _separate(out, indent)
    pad = " " * indent
    lines = textwrap.dedent("\n".join(body)).split("\n")
    out += [f"{pad}```{language}", *(f"{pad}{b}" if b else "" for b in lines), f"{pad}```", ""]


def _paragraph_end(lines: list[str], start: int) -> int:
    """Index of the first blank line at or after ``start`` (or the end)."""
    end = start
    while end < len(lines) and lines[end].strip():
        end += 1
    return end


def _indented_end(lines: list[str], start: int, base: int) -> int:
    """Index one past the block from ``start`` whose lines are indented more than ``base``."""
    end = start
    while end < len(lines) and (not lines[end].strip() or _indent(lines[end]) > base):
        end += 1
    while end > start and not lines[end - 1].strip():
        end -= 1
    return end


def _doctest(lines: list[str], i: int, out: list[str]) -> int | None:
    if not (m := _DOCTEST.match(lines[i])):
        return None
    end = _paragraph_end(lines, i)
    _fence(out, len(m["indent"]), "pycon", lines[i:end])
    return end


def _math(lines: list[str], i: int, out: list[str]) -> int | None:
    if not (m := _MATH.match(lines[i])):
        return None
    base = len(m["indent"])
    end = _indented_end(lines, i + 1, base)
    body = [m["rest"]] if m["rest"] else []
    if end > i + 1:
        body += textwrap.dedent("\n".join(lines[i + 1 : end])).split("\n")
    _fence(out, base, "tex", body)
    return end


def _table(lines: list[str], i: int, out: list[str]) -> int | None:
    """A simple reStructuredText table (header, then body, between ``=`` borders)."""
    if not _BORDER.match(lines[i]):
        return None
    end = _paragraph_end(lines, i)
    starts = [m.start() for m in re.finditer(r"=+", lines[i])]
    rows: list[list[str]] = []
    borders = header = 0
    for line in lines[i:end]:
        if _BORDER.match(line):
            borders += 1
            header = len(rows) if borders == 2 else header
            continue
        cells = [line[a:b].strip() for a, b in zip(starts, [*starts[1:], len(line)], strict=True)]
        if rows and not cells[0]:  # a continuation line extends the row above
            rows[-1] = [f"{old} {new}".strip() for old, new in zip(rows[-1], cells, strict=True)]
        else:
            rows.append(cells)
    if borders < 3:  # no header row
        rows, header = [[""] * len(starts), *rows], 1
    pad = " " * _indent(lines[i])
    table = [rows[0], ["---"] * len(starts), *rows[1:header], *rows[header:]]
    _separate(out, len(pad))
    out += [f"{pad}| {' | '.join(cells)} |" for cells in table] + [""]
    return end


def _literal(lines: list[str], i: int, out: list[str]) -> int | None:
    """A paragraph ending in ``::`` and the indented literal block after it."""
    stripped = lines[i].rstrip()
    if not stripped.endswith("::") or stripped.lstrip().startswith(".."):
        return None
    base = _indent(lines[i])
    start = i + 1
    while start < len(lines) and not lines[start].strip():
        start += 1
    if start == len(lines) or _indent(lines[start]) <= base:
        return None
    end = _indented_end(lines, start, base)
    body = textwrap.dedent("\n".join(lines[start:end]))
    try:
        ast.parse(body)
        language = "python"
    except SyntaxError:
        language = "text"
    if lead := stripped[:-2].rstrip():
        out.append(lead + ":")
    _fence(out, base, language, body.split("\n"))
    return end


def _blocks(text: str) -> str:
    lines = text.split("\n")
    out: list[str] = []
    examples: int | None = None  # indentation of the Examples: title we are under
    in_fence = False
    i = 0
    while i < len(lines):
        line = lines[i]
        if _FENCE.match(line):
            in_fence = not in_fence
        if examples is not None and line.strip() and _indent(line) <= examples:
            examples = None
        if m := _EXAMPLES.match(line):
            examples = len(m["indent"])
        if not in_fence:
            handlers: list[Handler] = [_math, _table, _literal]
            if examples is None:
                handlers.insert(0, _doctest)
            end: int | None = None
            for handler in handlers:
                if (end := handler(lines, i, out)) is not None:
                    break
            if end is not None:
                i = end
                continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _canonical(obj: griffe.Object, path: str) -> str:
    """The path where ``path`` is defined (the site documents objects there, not re-exports)."""
    try:
        found = obj.modules_collection[path]
    except (KeyError, ValueError, AttributeError, griffe.AliasResolutionError):
        return path
    if found.is_alias:
        try:
            return str(found.final_target.path)
        except (griffe.AliasResolutionError, griffe.CyclicAliasError):
            return str(found.target_path)
    return str(found.path)


def _identifier(obj: griffe.Object, target: str) -> str:
    if target.startswith("neurorl."):
        return _canonical(obj, target)
    first, _, rest = target.partition(".")
    try:
        resolved = obj.resolve(first)
    except (griffe.NameResolutionError, KeyError, AttributeError, ValueError):
        return target
    return _canonical(obj, f"{resolved}.{rest}" if rest else resolved)


def _roles(obj: griffe.Object, text: str) -> str:
    def replace(match: re.Match[str]) -> str:
        role, content = match["role"], match["text"]
        if role not in _XREF_ROLES:
            return f"`{content}`"
        target = content.strip().removesuffix("()")
        short = target.startswith("~")
        target = target.lstrip("~.")
        shown = target.rsplit(".", 1)[-1] if short else target
        identifier = _identifier(obj, target)
        return (
            f'<autoref identifier="{html.escape(identifier)}" optional>'
            f"<code>{html.escape(shown)}</code></autoref>"
        )

    parts = _FENCED_BLOCK.split(text)  # odd parts are code blocks: left as they are
    return "".join(p if k % 2 else _ROLE.sub(replace, p) for k, p in enumerate(parts))


def _rewrite(obj: griffe.Object) -> None:
    if obj.docstring is not None:
        obj.docstring.value = _roles(obj, _blocks(obj.docstring.value))
    for member in obj.members.values():
        if isinstance(member, griffe.Object):  # aliases are rewritten where they are defined
            _rewrite(member)


class SphinxMarkup(griffe.Extension):
    """Rewrite the Sphinx markup of every docstring of a package once it is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Rewrite the docstrings of ``pkg`` and of everything it defines."""
        _rewrite(pkg)
