"""What a command may print on stderr besides the message a test is about."""

from __future__ import annotations

from sims.cli.options import COMPILE_NOTICE


def without_compile_notice(err: str) -> str:
    """``err`` without the line saying that the block loop is being compiled.

    A command prints it before its first block when numba's disk cache holds no compiled loop for
    this source and numba version: on a fresh clone, or after another environment's numba rewrote
    the cache. Whether a test meets it depends on which test compiled the loop first, so a test that
    counts a command's lines of stderr counts them without it.
    """
    return "".join(line for line in err.splitlines(keepends=True) if not line.endswith(f": {COMPILE_NOTICE}\n"))
