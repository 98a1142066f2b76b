"""The check that every scene builder makes first: its Python arguments against the
declarations of :data:`sphastro.scenes.registry.BUILDERS` (the same ones YAML files and
the command line are parsed by), so a bad argument is refused, named, before any work."""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["check_arguments"]


def check_arguments(builder: str, arguments: Mapping) -> dict:
    """The arguments checked by :meth:`~sphastro.scenes.registry.Builder.check` of the
    builder named ``builder`` (``locals()`` at the top of the builder will do: what it
    does not declare passes unchanged)."""
    from .registry import BUILDERS  # the registry imports the builders' modules

    return BUILDERS[builder].check(arguments)
