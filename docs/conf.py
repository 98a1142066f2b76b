"""Sphinx configuration for the sphastro documentation.

Build with (warnings are errors)::

    sphinx-build -W -b html docs docs/_build/html

sphastro is imported for real (nothing is mocked): install it first, ``pip install ".[docs]"``.
The plot on the validation page runs a short shock-tube simulation at build time.
"""

import os
import sys

# Fall back to the source tree when sphastro is not installed (an installed copy wins
# only if it is the same checkout, as with ``pip install -e .``).
sys.path.insert(0, os.path.abspath(".."))
# Local extensions: the command-line and scene-file references, generated from the code,
# and the measured numbers of the pages, read from docs/data/*.ecsv at build time.
sys.path.insert(0, os.path.abspath("_ext"))

import sphastro  # noqa: E402

# -- Project -------------------------------------------------------------------------
project = "sphastro"
author = "the sphastro developers"
copyright = "the sphastro developers"
release = sphastro.__version__
version = ".".join(release.split(".")[:2])

# -- General -------------------------------------------------------------------------
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "matplotlib.sphinxext.plot_directive",
    "sphinx_gallery.gen_gallery",
    "sphinx.ext.intersphinx",
    "clidoc",
    "datavalues",
]

# -- intersphinx: links to astropy and numpy, from inventories kept in the repo -----------
# (the docs build offline; docs/_intersphinx/make_inventories.py writes them)
intersphinx_mapping = {
    "astropy": ("https://docs.astropy.org/en/stable/", "_intersphinx/astropy.inv"),
    "numpy": ("https://numpy.org/doc/stable/", "_intersphinx/numpy.inv"),
}

# -- sphinx-gallery: examples/ run at small N when the docs build -----------------------
# Set before the gallery executes the scripts (they read it at import).
os.environ.setdefault("SPHASTRO_EXAMPLE_N", "400")
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    # Our examples are not named plot_*.py: run every top-level example script.
    "filename_pattern": r"/[a-z_]+\.py$",
    "ignore_pattern": r"__init__\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_signature": False,
    "write_computation_times": False,
}

exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "auto_examples/*.ipynb"]
nitpicky = False
# ``math`` is the role used most in this text; single backticks stay "title reference".
default_role = None
math_eqref_format = "({number})"
math_numfig = True
numfig = True

# -- autodoc / napoleon --------------------------------------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autodoc_class_signature = "mixed"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = False
napoleon_attr_annotations = True

# -- matplotlib plot directive -------------------------------------------------------
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_pre_code = "import numpy as np\nimport matplotlib.pyplot as plt\n"
plot_rcparams = {"figure.dpi": 110}

# -- HTML ----------------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"sphastro {release}"
html_theme_options = {
    "description": "Smoothed Particle Hydrodynamics for astronomy, in Python and Numba",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "230px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "searchbox.html"]}
