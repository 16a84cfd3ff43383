"""Sphinx configuration of the camdp-rehab documentation.

Build it from the repository root with warnings as errors::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The API reference is generated from the docstrings (autosummary over ``high_layer``, ``low_layer``
and ``sims``, one page per module), the command-line reference from the real ``camdp`` parsers
(sphinx-argparse), and the paper's figures by running ``camdp paper`` into ``docs/_generated``.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

# MuJoCo picks its rendering backend when it is first imported; autodoc imports every module.
os.environ.setdefault("MUJOCO_GL", "egl")

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))

# autosummary writes one page per module into reference/api but never removes the page of a module
# that was moved or deleted, and a stale page fails the -W build: every build starts from none.
shutil.rmtree(DOCS / "reference" / "api", ignore_errors=True)

project = "camdp-rehab"
author = "the camdp-rehab authors"
copyright = "the camdp-rehab authors, Apache-2.0"  # noqa: A001 - Sphinx's name

try:
    from importlib.metadata import version as _version

    release = _version("camdp-rehab")
except Exception:  # noqa: BLE001 - not installed: the docs still build from the tree
    release = "0.1.0"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinxarg.ext",
    "camdp_figures",
    "camdp_docstrings",
    "camdp_navigation",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated/runs/paper/*.json", "_generated/runs/paper/*.md", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# Markdown pages (MyST): fenced directives, ``$...$`` maths, definition lists, heading anchors.
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist", "fieldlist"]
myst_heading_anchors = 3

# API reference: one page per module, generated at build time from the packages' own structure, so a
# module added to a package appears without editing the docs.
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types (with shapes)
numpydoc_show_class_members = False  # the class page lists members through autodoc, once
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Every cross-reference must resolve (with -W, an unresolved one fails the build) except those below:
# other projects' objects, whose documentation is not linked (the docs build offline, without
# intersphinx inventories), and the private names autodoc shows in "Bases:" lines.
nitpicky = True
nitpick_ignore_regex = [
    # the standard library: external docs not linked offline
    (r"py:.*", r"(abc|argparse|collections|concurrent|enum|json|math|os|tomllib|typing)(\..+)?"),
    # third-party packages: external docs not linked offline
    (r"py:.*", r"(gymnasium|mujoco|numpy|pandas|pettingzoo|scipy|statsmodels)(\..+)?"),
    # private base class and type variables of public classes: undocumented by design
    (r"py:(class|obj)", r"low_layer\.(exercise\._Cycle|jit\._[PR]|memo\._V)"),
]

html_theme = "furo"
html_title = "camdp-rehab"
html_static_path = ["_static"]
html_theme_options = {"source_repository": "https://github.com/camdp-rehab/camdp-rehab/", "source_branch": "main"}
pygments_style = "sphinx"
pygments_dark_style = "monokai"
smartquotes = False  # keep "--option" as typed in command lines and help texts
