"""What every ``sphastro`` command shares: options from declared parameters, output
directory checks, and logging.

**The rule for bare numbers on the command line** is that of
:mod:`sphastro.parameters`, applied by :func:`add_parameter_option` to every option that
is a declared parameter: a dimensional option takes a value with its unit
(``--t-end "20 h"``, ``--mass "0.5 M_jup"``); a plain number is accepted where the scene is
dimensionless (``sphastro sod``), when it is 0, and where the declaration says what it
means (``--velocity 1.5``: a multiple of the mutual escape speed). Values are checked
when the command line is parsed, before any work: a bad one is a usage error (exit
status 2) and no output directory is created.
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import astropy.units as u

from ..parameters import Parameter, format_value, physical_unit
from ..scenes.registry import require_unit, text_example, textual

__all__ = [
    "log",
    "add_parameter_option",
    "ParameterType",
    "option_values",
    "writable_dir",
    "output_directory",
    "refuse_overwrite",
    "usage_error",
    "logging_to_stderr",
]

log = logging.getLogger("sphastro")

#: ``--quiet`` / ``--verbose`` -> the ``sphastro`` logger's level (INFO by default).
LEVELS = {"quiet": logging.WARNING, "normal": logging.INFO, "verbose": logging.DEBUG}


class ParameterType:
    """An argparse ``type``: text parsed by a declared :class:`Parameter`
    (:meth:`Parameter.parse`), with the rule for bare numbers where the command's scene
    has units (``units=True``). Errors become argparse usage errors (exit status 2)."""

    def __init__(self, param: Parameter, units: bool):
        self.param = param
        self.units = units
        self.__name__ = param.name  # argparse names the type in some messages

    def __call__(self, text: str):
        try:
            value = self.param.parse(text, "")
            if self.units:
                require_unit(self.param, value)
                if self.param.dimensional and not self.param.plain and value == 0:
                    value = 0.0 * physical_unit(self.param.physical_type)  # 0 in any unit
        except (TypeError, ValueError, OSError, u.UnitsError) as exc:
            message = textual(str(exc))
            prefix = f"{self.param.name}: "
            if message.startswith(prefix):
                message = message[len(prefix) :]
            raise argparse.ArgumentTypeError(message) from None
        return value


def describe(param: Parameter, units: bool | None) -> str:
    """What an option takes, for ``--help`` and the docs: the declaration's type, and for
    a dimensional value an example with its unit (``units=True``: the scene has units),
    "code units" (``False``: a dimensionless scene) or just the example (``None``)."""
    if param.kind == "object" and param.example:
        return f"e.g. {param.example}"
    text = param.describe_type()
    if param.dimensional and not param.special and not param.plain:
        example = f"e.g. '{text_example(param)}'"
        text += {True: f", with its unit, {example}", False: " (code units)"}.get(
            units, f", {example}"
        )
    return text


def shown(value) -> str:
    """A default as one would type it (``1 M_jup``, ``20 h``, ``cubic``)."""
    if value is None:
        return "none"
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, u.Quantity) and value.isscalar:
        unit = value.unit
        names = [unit.name, *getattr(unit, "aliases", [])] if hasattr(unit, "name") else []
        name = names[0] if names and len(names[0]) <= 3 else (names[1:] or [None])[0]
        if name is None:
            name = unit.to_string()
        return f"{value.value:g} {name}"
    if isinstance(value, float):
        return f"{value:g}"
    return format_value(value)


def option_help(param: Parameter, units: bool, default, doc: str | None = None) -> str:
    """``--help`` text from the declaration: doc, what it takes, default."""
    text = f"{doc or param.doc}: {describe(param, units)} (default: {shown(default)})"
    return text.replace("%", "%%")


def add_parameter_option(
    parser,
    param: Parameter,
    *,
    units: bool,
    flag: str | None = None,
    default=...,
    metavar: str | None = None,
    doc: str | None = None,
):
    """Add ``--name-with-dashes`` for a declared parameter (help from its declaration).

    Parameters
    ----------
    parser : argparse.ArgumentParser
    param : Parameter
    units : bool
        Whether the command's scene has units (then a dimensional value needs one).
    flag : str, optional
        The option (default: from the parameter's name).
    default : optional
        The command's default (default: the declaration's).
    metavar, doc : str, optional
        Shown in ``--help`` (doc replaces the declaration's one-line doc).
    """
    flag = flag or "--" + param.name.replace("_", "-")
    default = param.default if default is ... else default
    parser.add_argument(
        flag,
        dest=param.name,
        type=ParameterType(param, units),
        default=default,
        metavar=metavar or param.name.upper(),
        help=option_help(param, units, default, doc),
    )


def option_values(args, params) -> dict:
    """The parsed values of the options of ``params`` (by parameter name)."""
    return {p.name: getattr(args, p.name) for p in params if hasattr(args, p.name)}


def usage_error(args, message: str):
    """Stop with a usage error of the command (exit status 2, usage on stderr)."""
    args.parser.error(message)


def writable_dir(path: Path, option: str) -> Path:
    """Create ``path`` and check that it can be written, before any work starts (see
    :func:`output_directory` to remove it again if the work fails)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        # A real write probe: os.access says yes to root even on read-only file systems.
        with tempfile.NamedTemporaryFile(dir=path, prefix=".sphastro-probe-"):
            pass
    except OSError as exc:
        raise SystemExit(f"sphastro: error: {option} {path}: cannot write there ({exc})") from None
    return path


@contextmanager
def output_directory(path: Path, option: str):
    """:func:`writable_dir`, removed again if it was created here and the work in the
    ``with`` block fails before writing anything into it."""
    created = not path.exists()
    out = writable_dir(path, option)
    try:
        yield out
    except BaseException:
        if created:
            try:
                out.rmdir()  # only if still empty
            except OSError:
                pass
        raise


def refuse_overwrite(paths, overwrite: bool, command: str) -> None:
    """Stop before any work if an output exists and --overwrite was not given."""
    existing = [str(p) for p in paths if Path(p).exists()]
    if existing and not overwrite:
        raise SystemExit(
            f"sphastro {command}: error: {', '.join(existing)} exist(s); "
            "pass --overwrite to replace, or choose another --output"
        )


@contextmanager
def logging_to_stderr(verbosity: str = "normal"):
    """Messages of the ``sphastro`` logger to stderr, as plain lines, at the level of
    ``--quiet`` (warnings only), the default (info) or ``--verbose`` (debug), for the
    duration of a command."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    level = LEVELS[verbosity]
    handler.setLevel(level)
    old_level = log.level
    log.addHandler(handler)
    log.setLevel(level)
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(old_level)
