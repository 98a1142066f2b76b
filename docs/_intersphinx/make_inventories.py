"""Write the small offline Sphinx inventories that docs/conf.py's intersphinx reads.

The docs build without network access (CI and the developers' machines reach only the
package registries), so intersphinx cannot download astropy's and numpy's
``objects.inv``. This script writes inventories, in Sphinx's version-2 format, of the
objects our pages link to, with their URLs in the real astropy and numpy documentation.
Run it after adding a link: ``python docs/_intersphinx/make_inventories.py``.
"""

import zlib
from pathlib import Path

HERE = Path(__file__).parent

#: (name, role, page relative to the project's docs root) per project.
OBJECTS = {
    "astropy": (
        "stable",
        [
            ("astropy.units.Quantity", "py:class", "api/astropy.units.Quantity.html"),
            ("astropy.units.Unit", "py:class", "api/astropy.units.Unit.html"),
            ("astropy.units.UnitBase", "py:class", "api/astropy.units.UnitBase.html"),
            ("astropy.units.UnitsError", "py:class", "api/astropy.units.UnitsError.html"),
            ("astropy.units.UnitConversionError", "py:class",
             "api/astropy.units.UnitConversionError.html"),
            ("astropy.units.UnitTypeError", "py:class", "api/astropy.units.UnitTypeError.html"),
            ("astropy.table.QTable", "py:class", "api/astropy.table.QTable.html"),
            ("astropy.table.Table", "py:class", "api/astropy.table.Table.html"),
            ("astropy.units", "py:module", "units/index.html"),
        ],
    ),
    "numpy": (
        "stable",
        [
            ("numpy.ndarray", "py:class", "reference/generated/numpy.ndarray.html"),
            ("numpy.float64", "py:class", "reference/arrays.scalars.html#numpy.float64"),
        ],
    ),
}


def write(project: str, version: str, objects) -> Path:
    lines = "".join(f"{name} {role} 1 {uri} -\n" for name, role, uri in objects)
    header = (
        "# Sphinx inventory version 2\n"
        f"# Project: {project}\n"
        f"# Version: {version}\n"
        "# The remainder of this file is compressed using zlib.\n"
    )
    path = HERE / f"{project}.inv"
    path.write_bytes(header.encode() + zlib.compress(lines.encode()))
    return path


if __name__ == "__main__":
    for project, (version, objects) in OBJECTS.items():
        print(write(project, version, objects))
