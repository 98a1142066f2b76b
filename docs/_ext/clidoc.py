"""Sphinx directives that render the command line and the YAML scene format from the code.

- ``.. sphastro-cli::`` -- every ``sphastro`` command from :func:`sphastro.cli.build_parser`:
  its usage, description and options (with the help text argparse shows);
- ``.. sphastro-scene-format::`` -- the YAML scene file: its keys, every builder of
  :data:`sphastro.scenes.registry.BUILDERS` and every physics module of
  :data:`sphastro.physics.base.MODULES`, with their declared parameters
  (:func:`sphastro.parameters.parameter_table`).

The text comes from :func:`cli_reference` and :func:`scene_reference` (reST), which the
tests call too, so neither the docs nor the tests can lose a command or a parameter
without the other noticing. docutils/Sphinx are imported only in :func:`setup`.
"""

from __future__ import annotations

import argparse
import inspect
import re

__all__ = ["cli_reference", "scene_reference", "setup"]


def _escape(text: str) -> str:
    """Plain text safe inside reST paragraphs and table cells (options as literals, so
    that ``--quiet`` keeps its two dashes)."""
    text = re.sub(r"([\\*`|_])", r"\\\1", " ".join(str(text).split()))
    return re.sub(r"(?<![\w`])(--?[a-z][a-z-]*(?:=[^\s,;)]*)?)", r"``\1``", text)


def _literal(text: str) -> str:
    text = " ".join(str(text).split())
    return f"``{text}``" if text else ""


def _first_line(doc: str | None) -> str:
    """The first paragraph of a docstring (reST, as it is)."""
    doc = inspect.cleandoc(doc or "")
    return doc.split("\n\n", 1)[0].replace("\n", " ")


def _help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    """An option's help as ``--help`` shows it (``%(default)s`` and ``%%`` expanded)."""
    if not action.help or action.help == argparse.SUPPRESS:
        return ""
    try:
        return parser._get_formatter()._expand_help(action)
    except (AttributeError, KeyError, TypeError, ValueError):
        return action.help.replace("%%", "%")


def _option_label(action: argparse.Action) -> str:
    if not action.option_strings:
        return action.metavar or action.dest
    if action.nargs == 0:
        return ", ".join(action.option_strings)
    metavar = action.metavar or action.dest.upper()
    return ", ".join(f"{flag} {metavar}" for flag in action.option_strings)


def _options(parser: argparse.ArgumentParser) -> list[str]:
    lines = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) or action.help == argparse.SUPPRESS:
            continue
        if action.dest == "help":
            continue
        lines += [_literal(_option_label(action)), f"    {_escape(_help(parser, action))}", ""]
    return lines


def _usage(parser: argparse.ArgumentParser) -> list[str]:
    usage = parser.format_usage().strip()
    return ["::", "", *("    " + line for line in usage.splitlines()), ""]


def cli_reference(parser: argparse.ArgumentParser | None = None) -> str:
    """reST for the ``sphastro`` command and each of its subcommands."""
    if parser is None:
        from sphastro.cli import build_parser

        parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    lines = [_escape(parser.description or ""), "", *_usage(parser)]
    lines += ["Options before (or after) the command:", "", *_options(parser)]
    lines += ["Commands:", ""]
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name in sub.choices:
        lines.append(f"- :ref:`sphastro {name} <cli-{name}>`: {_escape(helps.get(name, ''))}")
    lines.append("")
    for name, command in sub.choices.items():
        lines += [f".. _cli-{name}:", "", f".. rubric:: sphastro {name}", ""]
        lines += [_escape(command.description or helps.get(name, "")), "", *_usage(command)]
        lines += _options(command)
    return "\n".join(lines) + "\n"


def _table(rows, header=("Key", "Takes", "Default", "What")) -> list[str]:
    lines = [".. list-table::", "   :header-rows: 1", "   :widths: 18 30 16 36", ""]
    for i, row in enumerate([header, *rows]):
        cells = list(row)
        if i:
            cells = [_literal(cells[0]), _escape(cells[1]), _literal(cells[2]),
                     _escape(cells[3])]  # fmt: skip
        lines.append(f"   * - {cells[0]}")
        lines += [f"     - {c}" for c in cells[1:]]
    return [*lines, ""]


def _rows(params, units=None) -> list[tuple[str, str, str, str]]:
    from sphastro.cli.common import describe, shown
    from sphastro.parameters import REQUIRED, parameter_table

    rows = []
    for p, (name, _takes, _default, doc) in zip(params, parameter_table(params), strict=True):
        default = "(required)" if p.default is REQUIRED else shown(p.default)
        rows.append((name, describe(p, units), default, doc))
    return rows


def scene_reference() -> str:
    """reST for the YAML scene file: keys, builders and physics modules."""
    from sphastro.physics.base import MODULES
    from sphastro.scenes.files import MAX_FILE_BYTES, MAX_NODES, OUTPUT, TOP_KEYS
    from sphastro.scenes.registry import BUILDERS

    lines = ["Top-level keys:", ""]
    for key, what in TOP_KEYS.items():
        lines += [_literal(key), f"    {_escape(what)}", ""]
    lines += ["The ``output`` section:", "", *_table(_rows(OUTPUT))]
    lines += [
        f"A file is at most {MAX_FILE_BYTES} bytes and {MAX_NODES} YAML nodes (each use "
        "of an alias counted), so an alias bomb is refused at once.",
        "",
        ".. rubric:: Builders (``initial_conditions``)",
        "",
        "``builder: NAME`` and the builder's arguments; a dimensional value is written with "
        "its unit where the builder's scene has units.",
        "",
    ]
    for name, builder in BUILDERS.items():
        units = {"dimensionless": " Dimensionless: plain numbers.",
                 "physical": " With units: dimensional values need them."}.get(
                     builder.units or "", "")  # fmt: skip
        rows = _rows(builder.parameters, {"dimensionless": False, "physical": True}.get(
            builder.units or ""))  # fmt: skip
        lines += [f"``{name}``: {_escape(builder.doc)}.{units}", "", *_table(rows)]
    lines += [
        ".. rubric:: Physics modules (``physics``)",
        "",
        "Each module by its name, with its parameters; those not given are the builder's "
        "module's of the same name, else the defaults below.",
        "",
    ]
    for name, cls in MODULES.items():
        lines += [f"``{name}`` (:class:`{cls.__module__}.{cls.__qualname__}`): "
                  f"{_first_line(cls.__doc__)}", ""]  # fmt: skip
        lines += _table(_rows(cls.PARAMETERS)) if cls.PARAMETERS else ["No parameters.", ""]
    return "\n".join(lines) + "\n"


def setup(app):
    from docutils import nodes
    from docutils.statemachine import StringList
    from sphinx.util.docutils import SphinxDirective

    class _Generated(SphinxDirective):
        has_content = False

        def text(self) -> str:
            raise NotImplementedError

        def run(self):
            node = nodes.container()
            node.document = self.state.document
            self.state.nested_parse(StringList(self.text().splitlines(), "<sphastro>"),
                                    self.content_offset, node)  # fmt: skip
            return node.children

    class CliDirective(_Generated):
        def text(self) -> str:
            return cli_reference()

    class SceneFormatDirective(_Generated):
        def text(self) -> str:
            return scene_reference()

    app.add_directive("sphastro-cli", CliDirective)
    app.add_directive("sphastro-scene-format", SceneFormatDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
