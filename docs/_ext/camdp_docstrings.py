"""Docstring handling for the API reference.

- Gymnasium's convention, which the environments follow, writes an env's class docstring in
  Markdown (``## Action space`` sections and pipe tables, as in ``gymnasium/envs/mujoco``); such a
  docstring is turned into reStructuredText (rubrics and list tables) before numpydoc reads it.
- An object autodoc finds no signature for (a type alias such as ``Sizes = tuple[int, ...]``) is
  left without one: numpydoc's signature handler would return one anyway, which Sphinx 9 cannot
  take for an object with no signature (an ``IndexError`` reported as a warning).
- numpydoc loads and compiles its docstring template anew for every docstring (a fresh Jinja
  environment each time: a fifth of the build); it is loaded once per builder here, through the
  replacement ``numpydoc.numpydoc.setup`` takes for ``get_doc_object``.
- A module-level function wrapped by an object that is not itself a function (``low_layer.jit``'s
  compiled functions, ``functools.update_wrapper`` over the formula) is documented as the function
  it wraps; autodoc would otherwise skip it, and every reference to it would be left unresolved.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numpydoc import docscrape_sphinx
from numpydoc import numpydoc as _numpydoc

_HEADING = re.compile(r"^(\s*)#{2,3} +(.+?)\s*$")
_ROW = re.compile(r"^\s*\|.*\|\s*$")
_RULE = re.compile(r"^\s*\|[\s:|-]+\|\s*$")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def markdown_to_rst(lines: list[str]) -> list[str]:
    """``lines`` with Markdown headings as rubrics and pipe tables as list tables (other lines kept)."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        heading = _HEADING.match(lines[i])
        if heading:
            out += [f"{heading.group(1)}.. rubric:: {heading.group(2)}", ""]
            i += 1
            continue
        if _ROW.match(lines[i]) and i + 1 < len(lines) and _RULE.match(lines[i + 1]):
            indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
            rows = [_cells(lines[i])]
            i += 2
            while i < len(lines) and _ROW.match(lines[i]):
                rows.append(_cells(lines[i]))
                i += 1
            out += [f"{indent}.. list-table::", f"{indent}   :header-rows: 1", ""]
            for row in rows:
                out += [f"{indent}   * - {row[0] or ' '}"] + [f"{indent}     - {c or ' '}" for c in row[1:]]
            out.append("")
            continue
        out.append(lines[i])
        i += 1
    return out


def _process_docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    if any(_HEADING.match(line) for line in lines) or any(
        _ROW.match(a) and _RULE.match(b) for a, b in zip(lines, lines[1:], strict=False)
    ):
        lines[:] = markdown_to_rst(lines)


def _only_with_signature(handler: Callable[..., Any]) -> Callable[..., Any]:
    """``handler`` for ``autodoc-process-signature``, called only when autodoc found a signature."""

    def process(app: Any, what: str, name: str, obj: Any, options: Any, sig: Any, ret: Any) -> Any:
        return None if sig is None else handler(app, what, name, obj, options, sig, ret)

    return process


_TEMPLATE_ATTRIBUTE = "_camdp_numpydoc_template"
_WITHOUT_BUILDER: dict[str, Any] = {}


def _template(builder: Any) -> Any:
    """The docstring template of numpydoc, loaded as numpydoc loads it, once per builder (kept on it)."""
    holder = _WITHOUT_BUILDER if builder is None else builder.__dict__
    if _TEMPLATE_ATTRIBUTE not in holder:
        dirs = [str(Path(docscrape_sphinx.__file__).parent / "templates")]
        if builder is not None:
            loader: Any = docscrape_sphinx.BuiltinTemplateLoader()
            loader.init(builder, dirs=dirs)
        else:
            loader = docscrape_sphinx.FileSystemLoader(dirs)
        env = docscrape_sphinx.SandboxedEnvironment(loader=loader)
        holder[_TEMPLATE_ATTRIBUTE] = env.get_template("numpydoc_docstring.rst")
    return holder[_TEMPLATE_ATTRIBUTE]


def get_doc_object(obj: Any, what: Any = None, doc: Any = None, config: Any = None, builder: Any = None) -> Any:
    """:func:`numpydoc.docscrape_sphinx.get_doc_object` with its template loaded once per builder."""
    config = {} if config is None else config
    config["template"] = _template(builder)
    return docscrape_sphinx.get_doc_object_orig(
        obj,
        what=what,
        doc=doc,
        config=config,
        class_doc=docscrape_sphinx.SphinxClassDoc,
        func_doc=docscrape_sphinx.SphinxFunctionDoc,
        obj_doc=docscrape_sphinx.SphinxObjDoc,
    )


def _wrapped_function(member: Any) -> bool:
    """Whether ``member`` is a callable object standing for the function it wraps (``__wrapped__``)."""
    return (
        callable(member) and not inspect.isroutine(member) and inspect.isfunction(getattr(member, "__wrapped__", None))
    )


def _document_wrapped_functions() -> bool:
    """Make autodoc and autosummary take a module's wrapped functions for functions (Sphinx 9 internals).

    False where this Sphinx has not the internals (the wrapped functions are then left out, as autodoc
    does, and :func:`_ignore_wrapped_references` keeps the nitpicky build passing without their links).
    """
    try:
        from sphinx.ext import autosummary
        from sphinx.ext.autodoc._dynamic import _member_finder

        best = _member_finder._best_object_type_for_member
    except (ImportError, AttributeError):
        return False
    if getattr(best, "_camdp_wrapped", False):
        return True

    def best_object_type(member: Any, member_name: str, is_attr: bool, **kwargs: Any) -> Any:
        if kwargs.get("parent_obj_type") == "module" and _wrapped_function(member):
            return "function"
        return best(member, member_name, is_attr, **kwargs)

    best_object_type._camdp_wrapped = True  # type: ignore[attr-defined]
    _member_finder._best_object_type_for_member = best_object_type
    if hasattr(autosummary, "_best_object_type_for_member"):
        autosummary._best_object_type_for_member = best_object_type
    return True


def _ignore_wrapped_references(app: Any, config: Any) -> None:
    """Without the hook: the references to the packages' wrapped functions are not nitpicked (no page to link)."""
    import importlib
    import pkgutil

    names = set()
    for package in ("low_layer", "high_layer", "sims"):
        root = importlib.import_module(package)
        for info in pkgutil.walk_packages(root.__path__, f"{package}."):
            module = importlib.import_module(info.name)
            names |= {k for k, v in vars(module).items() if _wrapped_function(v) and v.__module__ == info.name}
    if names:  # the references name them in full, relatively or bare
        pattern = rf"(?:[\w.~]*\.)?(?:{'|'.join(sorted(map(re.escape, names)))})"
        config.nitpick_ignore_regex = [*config.nitpick_ignore_regex, ("py:func", pattern)]


def setup(app: Any) -> dict[str, Any]:
    """Sphinx extension entry point."""
    app.setup_extension("numpydoc")
    if not _document_wrapped_functions():
        app.connect("config-inited", _ignore_wrapped_references)
    _numpydoc.get_doc_object = get_doc_object  # what numpydoc's setup(app, get_doc_object_=...) installs
    for listener in list(app.events.listeners["autodoc-process-signature"]):
        if getattr(listener.handler, "__module__", "").startswith("numpydoc"):
            app.disconnect(listener.id)
            app.connect("autodoc-process-signature", _only_with_signature(listener.handler), listener.priority)
    app.connect("autodoc-process-docstring", _process_docstring, priority=100)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
