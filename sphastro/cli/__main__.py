"""``python -m sphastro.cli``: the ``sphastro`` command."""

import sys

from . import main

sys.exit(main())
