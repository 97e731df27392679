"""Help text of one experiment, from its registration and its config's field docstrings.

``neurorl run NAME --help`` and ``neurorl list --details NAME`` print it: the presets, the
experiment's own options, and every ``--set`` key with the type the command line accepts, its
default (in the syntax the command line accepts) and its meaning, the attribute docstring that
follows the field in the config dataclass. Docstrings are written in reST for the API reference;
:func:`plain` removes the markup before it reaches a terminal.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
import textwrap
import types
import typing
from typing import Any

_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`~?([^`<]*?)(?:\s*<[^>]*>)?`")
_LITERAL = re.compile(r"``(.+?)``")
_REF = re.compile(r"`([^`]+?)`_?")


def plain(text: str) -> str:
    """``text`` without reST markup: roles, double-backquoted literals, interpreted text."""

    def role(match: re.Match[str]) -> str:
        target = match.group(1)
        # :func:`~a.b.c` shows as c in Sphinx; without the tilde the whole dotted name.
        return target.rsplit(".", 1)[-1] if match.group(0).split("`")[1].startswith("~") else target

    text = _ROLE.sub(role, text)
    text = _LITERAL.sub(r"\1", text)
    return _REF.sub(r"\1", text)


def field_docs(config_type: type[Any]) -> dict[str, str]:
    """Field name -> its attribute docstring (one line, no markup), over the dataclass's bases."""
    docs: dict[str, str] = {}
    for cls in reversed(config_type.__mro__):
        if not dataclasses.is_dataclass(cls):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        except (OSError, TypeError, SyntaxError):  # no source (built dynamically, frozen app)
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for node, after in zip(body, [*body[1:], None], strict=True):
            if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
                continue
            if (
                isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[node.target.id] = " ".join(plain(after.value.value).split())
    return docs


def describe_type(annotation: Any) -> str:
    """The values a config field accepts on the command line, in words."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        non_none = [a for a in args if a is not type(None)]
        inner = " or ".join(describe_type(a) for a in non_none)
        return f"{inner} or none" if type(None) in args else inner
    if origin is typing.Literal:
        return "one of " + "|".join(str(a) for a in args)
    if origin is tuple:
        item = describe_type(args[0]) if args else "str"
        return f"comma-separated list of {item}"
    if annotation is bool:
        return "true/false"
    if annotation in (int, float, str):
        return str(annotation.__name__)
    return f"{getattr(annotation, '__name__', annotation)} (not settable with --set)"


def format_value(value: Any) -> str:
    """A value written as the command line would accept it (``true``, ``a,b``, ``none``)."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return ",".join(format_value(v) for v in value) if value else "(empty)"
    if dataclasses.is_dataclass(value):
        return type(value).__name__ + "(...)"
    return str(value)


def _wrap(text: str, indent: str, width: int = 88) -> list[str]:
    return textwrap.wrap(text, width=width, initial_indent=indent, subsequent_indent=indent) or []


def experiment_help(experiment: Any, common: list[tuple[str, str]]) -> str:
    """The help page of one experiment (an :class:`~neurorl.runner.registry.Experiment`).

    Args:
        experiment: the registered experiment.
        common: ``(option, help)`` pairs of the options every ``neurorl run`` accepts.
    """
    from neurorl.runner.registry import config_fields

    name = experiment.name
    config = experiment.default_config()
    fields = config_fields(experiment.config_type)
    docs = field_docs(experiment.config_type)
    lines = [f"{name}: {plain(experiment.description)}", ""]
    lines.append(f"usage: neurorl run {name} [OPTIONS] [EXPERIMENT OPTIONS] [--set KEY=VALUE ...]")
    lines.append("")
    presets = sorted(experiment.presets)
    if presets:
        default = "paper" if "paper" in presets else "the config defaults"
        lines.append(f"presets (--variant): {', '.join(presets)}; default: {default}")
    else:
        lines.append("presets (--variant): none (the config defaults)")
    if experiment.quick is not None:
        lines.append("--quick: a small, fast version of the run (for smoke tests and the demo)")
    lines.append("")
    aliases = dict(experiment.cli_aliases)
    deprecated = dict(getattr(experiment, "deprecated_aliases", {}))
    lines.append("experiment options:")
    if not aliases:
        lines.append("  (none; use --set)")
    for option, key in sorted(aliases.items()):
        if option in deprecated:
            continue
        lines.append(
            f"  --{option} VALUE: same as --set {key}=VALUE ({describe_type(fields[key])})"
        )
    for option, replacement in sorted(deprecated.items()):
        lines.append(f"  --{option} VALUE: deprecated, use --{replacement}")
    lines.append("")
    lines.append("config keys (--set KEY=VALUE; the defaults are those of the default preset):")
    for key, annotation in fields.items():
        value = format_value(getattr(config, key))
        lines.append(f"  {key}: {describe_type(annotation)} = {value}")
        lines.extend(_wrap(docs.get(key, "(undocumented)"), "      "))
    lines.append("")
    lines.append("common options:")
    for option, text in common:
        lines.extend(_wrap(f"{option}: {plain(text)}", "  "))
    return "\n".join(lines)
