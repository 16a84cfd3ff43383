"""Checked option types and path checks shared by the ``camdp`` subcommands.

The rules themselves (ranges of counts, durations, rests, seeds) live once in
:mod:`sims.options`; the types here read an option's text through them.

Every check runs before a command does anything (prints its header, creates a directory, opens a
recording) and fails with one line that names the option in the user's words, e.g.
``--seed: expected a non-negative integer, got -1``. The argparse ``type=`` callables raise
:class:`argparse.ArgumentTypeError` (argparse prefixes the option name); the path checks raise
:class:`UsageError`.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Final

import low_layer
from sims import options as rules
from sims.errors import SimsError
from sims.options import MAX_BLOCK_DURATION, MIN_BLOCK_DURATION, Count

__all__ = [
    "COMPILE_NOTICE",
    "MAX_BLOCK_DURATION",
    "MIN_BLOCK_DURATION",
    "UsageError",
    "add_engine_options",
    "block_duration",
    "check_input_file",
    "check_input_files",
    "check_output_dir",
    "check_output_file",
    "count",
    "finite_float",
    "hours_between",
    "non_negative_int",
    "positive_int",
    "probability",
    "rest",
    "scheduler_address",
    "seed",
    "session_practice",
    "uncertainty",
]


class UsageError(SimsError):
    """A command-line option or path that cannot work; the message names the option."""


def count(low: int, high: int | None = None) -> Callable[[str], int]:
    """A type reading an integer in ``[low, high]`` (:class:`sims.options.Count`)."""
    parse = Count(low, high).parse
    return parse


#: An integer >= 0 (``--episode``).
non_negative_int: Final = count(0)
#: An integer >= 1 (``--blocks``, ``--starts``, ``--workers``).
positive_int: Final = count(1)
#: ``--seed``, ``--trial-seed`` (:data:`sims.options.SEED`).
seed: Final = rules.SEED.parse
#: ``--block-duration`` (:data:`sims.options.BLOCK_DURATION`).
block_duration: Final = rules.BLOCK_DURATION.parse
#: ``--rest`` (:data:`sims.options.REST`).
rest: Final = rules.REST.parse
#: ``--session-practice`` (:data:`sims.options.SESSION_PRACTICE`).
session_practice: Final = rules.SESSION_PRACTICE.parse
#: ``--hours-between`` (:data:`sims.options.HOURS_BETWEEN`).
hours_between: Final = rules.HOURS_BETWEEN.parse
#: ``--factors`` (:data:`sims.options.FACTOR`).
factor: Final = rules.FACTOR.parse
#: ``--uncertainty`` (:data:`sims.options.UNCERTAINTY`).
uncertainty: Final = rules.UNCERTAINTY.parse


def finite_float(low: float, high: float | None = None, *, what: str = "a number") -> Callable[[str], float]:
    """A type checking a finite float in ``[low, high]`` (``high`` optional): the rule's own parser.

    The rule is a :class:`sims.options.Number`, so a command's option and a config's field
    checked by the same rule say the same thing.
    """
    return rules.Number(low, high, what=what).parse


def probability(text: str) -> float:
    """A float in ``(0, 1)`` (``--credibility``, ``--test-alpha``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text}")
    return value


#: Address schemes of a Dask scheduler (``distributed.comm``).
SCHEDULER_SCHEMES: Final = ("tcp", "tls", "ws", "wss", "inproc", "ucx")


def scheduler_address(text: str) -> str:
    """A Dask scheduler address ``SCHEME://HOST[:PORT]`` (``--scheduler``)."""
    scheme, sep, rest = text.partition("://")
    if not sep or scheme not in SCHEDULER_SCHEMES or not rest or any(c.isspace() for c in rest):
        raise argparse.ArgumentTypeError(
            f"expected an address like tcp://127.0.0.1:8786 (schemes {', '.join(SCHEDULER_SCHEMES)}), got {text!r}"
        )
    return text


def _first_file_ancestor(path: Path) -> Path | None:
    """The first existing ancestor of ``path`` that is not a directory, if any."""
    for parent in reversed(path.parents):
        if parent.exists() and not parent.is_dir():
            return parent
    return None


def _check_parent(option: str, path: Path) -> None:
    for p in (path, *path.parents):  # a dangling link would end the command later in "File exists"
        if p.is_symlink() and not p.exists():
            raise UsageError(f"{option} {path}: {p} is a symbolic link to {os.readlink(p)}, which does not exist")
    blocker = _first_file_ancestor(path)
    if blocker is not None:
        raise UsageError(f"{option} {path}: {blocker} is a file, not a directory")
    existing = next(p for p in path.parents if p.exists())
    _probe(option, path, existing)


def _probe(option: str, path: Path, folder: Path) -> None:
    """Create and remove a scratch file in ``folder``: the only sure test that it can be written (as root, too)."""
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".camdp-probe-"):
            pass
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise UsageError(f"{option} {path}: cannot write in {folder} ({why})") from None


def check_output_file(option: str, path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` can be written as a file, leaving nothing behind.

    Raises
    ------
    UsageError
        If it is a directory, has an empty name, lies under a file, or its nearest existing
        directory is not writable.
    """
    p = Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise UsageError(f"{option}: expected a file name, got {str(path)!r}")
    if p.is_dir():
        raise UsageError(f"{option} {p}: is a directory; give a file name in it")
    _check_parent(option, p)
    if p.exists() and not os.access(p, os.W_OK):
        raise UsageError(f"{option} {p}: file is not writable")
    return p


def check_output_dir(option: str, path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` is or can be created as a writable directory, leaving nothing behind."""
    p = Path(path)
    if str(path) == "":
        raise UsageError(f"{option}: expected a directory name")
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {p}: is a file, not a directory")
    if p.is_dir():
        _probe(option, p, p)
        return p
    _check_parent(option, p)
    return p


def _input_problem(p: Path) -> str | None:
    if not p.exists():
        return "no such file"
    if p.is_dir():
        return "is a directory, not a file"
    if not os.access(p, os.R_OK):
        return "file is not readable"
    return None


def check_input_file(option: str, path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` is an existing readable file (``option`` names it in the message, if given)."""
    if str(path) == "":
        raise UsageError(f"{option + ': ' if option else ''}expected a file name, got ''")
    p = Path(path)
    problem = _input_problem(p)
    if problem is not None:
        raise UsageError(f"{option + ' ' if option else ''}{p}: {problem}")
    return p


def check_input_files(paths: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Check that every path is an existing readable file, naming all that are not in one line."""
    out = [Path(p) for p in paths]
    bad = []
    for raw, p in zip(paths, out, strict=True):
        if str(raw) == "":
            bad.append("an input: expected a file name, got ''")
        elif (why := _input_problem(p)) is not None:
            bad.append(f"{p}: {why}")
    if len(bad) == 1:
        raise UsageError(bad[0])
    if bad:
        raise UsageError(f"{len(bad)} of {len(out)} inputs cannot be read: " + "; ".join(bad))
    return out


#: What :func:`say_if_compiling` prints after ``camdp COMMAND:`` (one line on stderr, before the first block).
COMPILE_NOTICE: Final = "compiling the block loop (once per machine and version, about 20-35 s) ..."


def say_if_compiling(command: str) -> None:
    """Say on stderr, before the first block, that the block loop is about to be compiled.

    The compiled loop is cached on disk (numba); on a new machine, or after the low layer's source
    changed, the first block compiles it, which takes about 20-35 s on two cores. Without this
    line the command would sit silent for that long. Checking costs the import of numba only.
    """
    if low_layer.compile_pending():
        print(f"camdp {command}: {COMPILE_NOTICE}", file=sys.stderr, flush=True)


def add_engine_options(parser: argparse.ArgumentParser, *, scheduler_help: str = "address of a Dask scheduler") -> None:
    """Register a study's engine, ``--workers K`` or ``--scheduler tcp://HOST:PORT`` (one of the two)."""
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=positive_int, default=1, metavar="K", help="local worker processes")
    engine.add_argument("--scheduler", type=scheduler_address, metavar="tcp://HOST:PORT", help=scheduler_help)
