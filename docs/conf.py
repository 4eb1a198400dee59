"""Sphinx configuration of the evcosim manual.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.
The parameter and scenario references are written at build time from the
schemas and the built-in scenario files (``_ext/evcosim_reference.py``).
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent / "src"))   # document this tree, not an installed copy

import evcosim  # noqa: E402

project = "evcosim"
author = "the evcosim authors"
copyright = "the evcosim authors"
release = version = evcosim.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "evcosim_reference",
    "evcosim_docstrings",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True}
autodoc_mock_imports = []
napoleon_numpy_docstring = True
napoleon_google_docstring = False

html_theme = "furo"
html_title = f"evcosim {release}"
html_static_path = ["_static"]
