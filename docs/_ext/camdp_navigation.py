"""The sidebar's navigation tree, collapsed to the current page's branch.

Furo renders the whole site's toctree into every page (``collapse=False``). With an API reference of
a page per module that tree is a few hundred entries, and building and parsing it for each of the
site's ~450 pages was about half of the documentation build. A collapsed tree keeps every top-level
section and expands only the branch the reader is on (its ancestors and their siblings), as the Read
the Docs theme does; the build takes about half the time (``docs/conf.py`` lists this extension).
"""

from __future__ import annotations

from typing import Any

from sphinx.application import Sphinx


def _collapse(app: Sphinx, pagename: str, templatename: str, context: dict[str, Any], doctree: Any) -> None:
    """Wrap the page's ``toctree`` helper so that the theme's full-tree call gets a collapsed tree."""
    toctree = context.get("toctree")
    if toctree is None:
        return

    def collapsed(**kwargs: Any) -> str:
        kwargs["collapse"] = True
        return toctree(**kwargs)

    context["toctree"] = collapsed


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the hook ahead of the theme's own ``html-page-context`` handler."""
    app.connect("html-page-context", _collapse, priority=100)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
