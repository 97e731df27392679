"""Griffe extension for the documentation site: Sphinx markup in docstrings -> Markdown.

The docstrings of neurorl follow the Google style, with a few reStructuredText constructs that
Markdown does not know. Before mkdocstrings renders a docstring, this extension rewrites, in the
text of the docstring only (the source files are not touched):

* doctest blocks (``>>>`` lines and their output, up to a blank line) into ``pycon`` code blocks,
  except inside an ``Examples:`` section, which griffe already renders as code;
* literal blocks introduced by a paragraph ending in ``::`` into code blocks;
* ``.. math::`` directives into ``tex`` code blocks;
* simple reStructuredText tables (``====  ====`` borders) into text blocks;
* the roles ``:class:`X```, ``:func:`X```, ``:meth:`X```, ``:mod:`X```, ``:data:`X```,
  ``:attr:`X```, ``:exc:`X``` and ``:obj:`X``` into optional cross-references (a link when ``X``
  is rendered somewhere on the site, plain code otherwise: never a warning), and ``:math:`X```
  and other roles into code spans.

Used by ``mkdocs.yml`` (``plugins.mkdocstrings.handlers.python.options.extensions``).
"""

from __future__ import annotations

import ast
import html
import re
import textwrap
from typing import Any

import griffe

_XREF_ROLES = {"class", "func", "meth", "mod", "data", "attr", "exc", "obj", "const"}
_CODE_ROLES = {"math", "ref", "doc", "term", "py:class", "py:func"}
_ROLE = re.compile(r"(?<![\w:`]):(?P<role>[a-z]+(?::[a-z]+)?):`(?P<text>[^`]+)`")
_DOCTEST = re.compile(r"^(?P<indent>\s*)>>>(\s|$)")
_EXAMPLES = re.compile(r"^(?P<indent>\s*)Examples?:\s*$")
_MATH = re.compile(r"^(?P<indent>\s*)\.\. math::\s*(?P<rest>.*)$")
_BORDER = re.compile(r"^\s*=+(\s+=+)+\s*$")
_FENCE = re.compile(r"^\s*(```|~~~)")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _fence(indent: str, language: str, body: list[str]) -> list[str]:
    body = textwrap.dedent("\n".join(body)).split("\n")
    return ["", f"{indent}```{language}", *(f"{indent}{b}" if b else "" for b in body), f"{indent}```", ""]


def _block_after(lines: list[str], start: int, base: int) -> int:
    """Index one past the indented block that starts at ``start`` (lines indented > ``base``)."""
    end = start
    while end < len(lines) and (not lines[end].strip() or _indent(lines[end]) > base):
        end += 1
    while end > start and not lines[end - 1].strip():
        end -= 1
    return end


def _blocks(text: str) -> str:
    lines = text.split("\n")
    out: list[str] = []
    examples_indent: int | None = None
    in_fence = False
    i = 0
    while i < len(lines):
        line = lines[i]
        if _FENCE.match(line):
            in_fence = not in_fence
        if in_fence:
            out.append(line)
            i += 1
            continue
        if examples_indent is not None and line.strip() and _indent(line) <= examples_indent:
            examples_indent = None
        if m := _EXAMPLES.match(line):
            examples_indent = len(m["indent"])
            out.append(line)
            i += 1
            continue
        if examples_indent is None and (m := _DOCTEST.match(line)):
            end = i
            while end < len(lines) and lines[end].strip():
                end += 1
            out += _fence(m["indent"], "pycon", lines[i:end])
            i = end
            continue
        if m := _MATH.match(line):
            base = len(m["indent"])
            end = _block_after(lines, i + 1, base)
            body = [m["rest"]] if m["rest"] else []
            body += textwrap.dedent("\n".join(lines[i + 1 : end])).split("\n") if end > i + 1 else []
            out += _fence(m["indent"], "tex", body)
            i = end
            continue
        if _BORDER.match(line):
            end = i + 1
            while end < len(lines) and lines[end].strip():
                end += 1
            out += _fence(" " * _indent(line), "text", lines[i:end])
            i = end
            continue
        stripped = line.rstrip()
        if stripped.endswith("::") and not stripped.lstrip().startswith(".."):
            base = _indent(line)
            start = i + 1
            while start < len(lines) and not lines[start].strip():
                start += 1
            if start < len(lines) and _indent(lines[start]) > base:
                end = _block_after(lines, start, base)
                body = textwrap.dedent("\n".join(lines[start:end]))
                try:
                    ast.parse(body)
                    language = "python"
                except SyntaxError:
                    language = "text"
                lead = stripped[:-2].rstrip()
                if lead:
                    out.append(lead + ":")
                out += _fence(" " * base, language, body.split("\n"))
                i = end
                continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _identifier(obj: griffe.Object, target: str) -> str:
    if target.startswith("neurorl."):
        return target
    first, _, rest = target.partition(".")
    try:
        resolved = obj.resolve(first)
    except (griffe.NameResolutionError, KeyError, AttributeError, ValueError):
        return target
    return f"{resolved}.{rest}" if rest else resolved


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

    parts = re.split(r"(^\s*```[^\n]*\n.*?^\s*```\s*$)", text, flags=re.M | re.S)
    return "".join(p if i % 2 else _ROLE.sub(replace, p) for i, p in enumerate(parts))


def _rewrite(obj: griffe.Object) -> None:
    if obj.docstring is not None:
        obj.docstring.value = _roles(obj, _blocks(obj.docstring.value))
    for member in obj.members.values():
        if not member.is_alias:
            _rewrite(member)  # type: ignore[arg-type]


class SphinxMarkup(griffe.Extension):
    """Rewrite the Sphinx markup of every docstring of a package once it is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Rewrite the docstrings of ``pkg`` and of everything it defines."""
        _rewrite(pkg)
