"""``sphastro resume``: continue an interrupted ``sphastro collide`` run."""

from __future__ import annotations

from pathlib import Path

from ..runs import CHECKPOINT_NAME
from .common import log


def add_parser(sub):
    p = sub.add_parser(
        "resume",
        help=f"continue an interrupted 'sphastro collide' run from DIR/{CHECKPOINT_NAME}",
        description="Continue a run from the checkpoint in its output directory, exactly "
        "(bit for bit) as it would have gone on, with the same outputs, then write the "
        "same table and figures as 'sphastro collide'.",
    )
    p.add_argument("directory", type=Path, metavar="DIR", help="the run's output directory")
    return p


def run(args) -> int:
    from ..runs import resume_collision
    from .collide import finish

    path = args.directory / CHECKPOINT_NAME
    if path.is_file():
        log.info("sphastro resume: continuing from %s", path)
    try:
        result = resume_collision(path)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"sphastro resume: error: {exc}") from None
    return finish(result, args.directory)
