"""camdp: simulate robot-assisted upper-limb rehabilitation with a Co-adaptive MDP (CaMDP).

A patient and a rehabilitation robot are two agents that adapt to each other. ``camdp`` solves a
CaMDP spec, reproduces the paper's numerical example, runs headless episodes of a MuJoCo
arm-exoskeleton model driven by a CaMDP policy (recorded for the Rerun viewer), estimates the
CaMDP back from recordings or transition tables, and runs whole exploration-estimation-evaluation
campaigns over a virtual patient cohort. ``camdp COMMAND --help`` describes each command.

Errors a user can act on (bad options, files, specs, policies, tables: subclasses of
``high_layer.errors.HighLayerError``, ``low_layer.errors.LowLayerError``,
``sims.errors.SimsError``, and ``OSError``) end in one line on stderr and exit status 2.
Anything else is a bug: one line asking to report it, with the traceback written to a log file
(or printed, with ``--debug``), exit status 1. A closed stdout (``camdp solve ... | head -1``) ends
the command quietly. Ctrl-C and SIGTERM end any command at once with one line (status 130 or 143),
at any moment, also while it starts; a trial or campaign keeps every task it finished.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.metadata
import os
import re
import signal
import sys
import tempfile
import textwrap
import threading
import time
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final, NoReturn

from sims.runtime.signals import exit_status, interruption_of, stop_on_signals

__all__ = ["COMMANDS", "USER_ERRORS", "is_user_error", "main"]

#: Subcommand name -> (module, one-line help).
COMMANDS: Final = {
    "solve": ("sims.cli.solve", "solve a CaMDP spec: centralized optimum and best decentralized policy"),
    "paper": ("sims.cli.paper", "reproduce the paper's numerical example (values, Table 1, figures)"),
    "episode": ("sims.cli.episode", "run a headless CaMDP-driven rehabilitation episode, recorded to .rrd"),
    "estimate": ("sims.cli.estimate", "estimate the abstract P and R from recordings or transition tables"),
    "campaign": ("sims.cli.campaign", "explore, estimate, solve and evaluate over a virtual patient cohort"),
    "trial": ("sims.cli.trial", "virtual clinical trial: compare therapy policies on recovery, paired by patient"),
    "replicate": ("sims.cli.replicate", "virtual replications of published trials: predicted against published"),
    "calibrate": ("sims.cli.calibrate", "choose a calibrated recovery parameter on the calibration protocols"),
    "sensitivity": ("sims.cli.sensitivity", "global sensitivity of a policy contrast to the uncertain physiology"),
    "answer": ("sims.cli.answer", "which policy for which patient, and how sure: robust trials and sensitivity"),
}

#: The exceptions that mean bad input (exit status 2, one line), as ``(module, class)``; anything
#: else is a bug. Looked up only in modules already imported (``camdp solve`` never loads MuJoCo,
#: so it cannot meet a LowLayerError).
USER_ERRORS: Final = (
    ("high_layer.errors", "HighLayerError"),
    ("low_layer.errors", "LowLayerError"),
    ("sims.errors", "SimsError"),
)


def is_user_error(exc: BaseException) -> bool:
    """Whether ``exc`` is bad input (a layer's user error or an :class:`OSError`), not a bug."""
    if isinstance(exc, OSError):
        return True
    for module, name in USER_ERRORS:
        loaded = sys.modules.get(module)
        if loaded is not None and isinstance(exc, getattr(loaded, name)):
            return True
    return False


#: Where to report bugs.
ISSUES_URL: Final = "https://github.com/camdp-rehab/camdp-rehab/issues"

EXIT_USAGE: Final = 2
EXIT_BUG: Final = 1
EXIT_SIGPIPE: Final = 141  # 128 + SIGPIPE, what a shell reports for a Unix tool whose reader went away


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (``camdp episode: error: --seed: ...``)."""

    def error(self, message: str) -> NoReturn:
        message = message.replace("argument ", "", 1) if message.startswith("argument ") else message
        self.exit(EXIT_USAGE, f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n")


def _version() -> str:
    try:
        return importlib.metadata.version("camdp-rehab")
    except importlib.metadata.PackageNotFoundError:
        return "unknown (not installed)"


#: A word of a message longer than this (a huge nested value echoed back) is shortened.
_MAX_WORD: Final = 80
#: A file path is what the user needs to find the problem: kept whole up to this length.
_MAX_PATH: Final = 1000


def _one_line(text: str) -> str:
    """``text`` on one line, with any overlong word (a path: past ``_MAX_PATH``) cut in its middle."""
    words = str(text).split()
    return " ".join(
        w if len(w) <= (_MAX_PATH if "/" in w and "[" not in w else _MAX_WORD) else f"{w[:40]}...{w[-12:]}"
        for w in words
    )


def _build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported (``camdp --help`` and ``--version`` stay quick)."""
    doc = (__doc__ or "camdp").split("\n\n")
    parser = _Parser(
        prog="camdp",
        description="\n\n".join(textwrap.fill(" ".join(d.replace("``", "").split()), 88) for d in doc[:2]),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"camdp {_version()}")
    parser.add_argument(
        "--debug", action="store_true", help="on an internal error, print the traceback instead of logging it"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        if name != command:
            sub.add_parser(name, help=help_text, description=help_text)
            continue
        module = importlib.import_module(module_name)
        p = sub.add_parser(
            name,
            help=help_text,
            description=_plain(module.__doc__ or help_text),
            formatter_class=_HelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def _plain(doc: str) -> str:
    """A module docstring as help text: Sphinx roles and double backquotes removed."""
    return re.sub(r":\w+:`~?([^`]+)`", r"\1", doc).replace("``", "").replace("::\n", ":\n").strip()


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (the first word that is one), if any."""
    return next((a for a in argv if a in COMMANDS), None)


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the module docstring's layout and appends each option's default unless its help states it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if "default" in text or default is None or default is False or default == argparse.SUPPRESS:
            return text
        if not action.option_strings:
            return text
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else default
        return f"{text} (default: {shown})"


def _user_message(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename is not None else None
        return f"{where}: {exc.strerror}" if where is not None else exc.strerror
    return _one_line(str(exc)) or type(exc).__name__


def _report_bug(command: str, exc: BaseException, debug: bool) -> None:
    first = f"{type(exc).__name__}: {_one_line(str(exc))[:200]}"
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
        where = "traceback above"
    else:
        log = Path(tempfile.gettempdir()) / f"camdp-{command}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
        try:
            log.write_text(
                f"camdp {_version()} {command}: argv {sys.argv!r}\n" + "".join(traceback.format_exception(exc)),
                encoding="utf-8",
            )
            where = f"traceback in {log}"
        except OSError:
            where = "run again with --debug for the traceback"
    print(
        f"camdp {command}: internal error ({first}); this is a bug, please report it at {ISSUES_URL} ({where})",
        file=sys.stderr,
    )


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that the interpreter's final flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a real file (e.g. captured)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``camdp`` console script; returns the exit status."""
    from_console = argv is None  # the console script (not a caller in this process) may end the process
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv) or "camdp"
    args: argparse.Namespace | None = None
    try:
        with stop_on_signals(ignore_after_stop=True):
            try:
                parser = _build_parser(_command_of(argv))
                try:
                    args = parser.parse_args(argv)
                except SystemExit as exc:  # --help, --version, or a bad option (already printed in one line)
                    return exc.code if isinstance(exc.code, int) else EXIT_USAGE
                return _run_command(args, from_console)
            except Exception as exc:  # a stop signal inside an extension's import surfaces as its ImportError
                stop = interruption_of(exc)
                if stop is None:
                    raise
                raise stop from None
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM, at any moment (also while the command loads)
        status = exit_status(exc)
        hint = _interrupted_hint(args)
        name = getattr(exc, "name", "SIGINT")
        print(f"camdp {command}: interrupted ({name}){'; ' + hint if hint else ''}", file=sys.stderr)
        if from_console:
            _wind_down(status)
        else:  # a caller in this process keeps its signals
            signal.signal(signal.SIGINT, signal.default_int_handler)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
        return status


#: Longest wait, s, for pools and clients to wind down after an interruption before the process ends anyway.
WIND_DOWN: Final = 1.5


def _wind_down(status: int) -> None:
    """After an interruption's line: ignore further stop signals, and end within :data:`WIND_DOWN` s.

    The interpreter's exit then releases the pool's resources (no leaked semaphores reported by
    multiprocessing's resource tracker); should anything wait longer (a Dask client on a lost
    scheduler), the process ends anyway, with nothing more on stderr.
    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(ValueError, OSError):
            signal.signal(sig, signal.SIG_IGN)
    timer = threading.Timer(WIND_DOWN, _exit_now, args=(status,), kwargs={"quiet_native": True})
    timer.daemon = True
    timer.start()


def _interrupted_hint(args: argparse.Namespace | None) -> str | None:
    """The command's own words on what an interruption kept (``interrupted_hint`` of its module), if any."""
    if args is None:
        return None
    module = sys.modules.get(COMMANDS[args.command][0])
    hint = getattr(module, "interrupted_hint", None)
    return hint(args) if callable(hint) else None


def _run_command(args: argparse.Namespace, from_console: bool) -> int:
    """Run the parsed command, turning bad input into one line and a bug into a report."""
    numeric: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = _numeric_warning_sink(numeric, warnings.showwarning)
        try:
            status = int(args._run(args) or 0)
            sys.stdout.flush()
        except BrokenPipeError:
            _quiet_stdout()
            return EXIT_SIGPIPE
        except Exception as exc:  # noqa: BLE001 - sorted below: an interruption, bad input, or a bug
            if interruption_of(exc) is not None:  # a stop signal inside an extension's import: main() ends it
                raise
            if is_user_error(exc):  # the error says what is wrong; numeric warnings on the way there do not
                print(f"camdp {args.command}: error: {_user_message(exc)}", file=sys.stderr)
                if from_console and _ends_at_once(exc):
                    # Rerun's stopped writer would hang the interpreter's exit, a lost Dask scheduler's client
                    # would log its own tracebacks: the one line above is the whole report.
                    _exit_now(EXIT_USAGE, quiet_native=True)
                return EXIT_USAGE
            _print_numeric(args.command, numeric)
            _report_bug(args.command, exc, args.debug)
            return EXIT_BUG
    _print_numeric(args.command, numeric)
    return status


def _ends_at_once(exc: BaseException) -> bool:
    """Whether the process should end right after the message of ``exc`` (a failed recording, lost tasks)."""
    lost = sys.modules.get("sims.runtime.tasks")
    return _is_recording_error(exc) or (lost is not None and isinstance(exc, lost.TasksLostError))


def _is_recording_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a failed recording (:class:`sims.recording.guard.RecordingError`)."""
    guard = sys.modules.get("sims.recording.guard")  # not loaded: no recording was written
    return guard is not None and isinstance(exc, guard.RecordingError)


def _exit_now(status: int, *, quiet_native: bool = False) -> NoReturn:
    """End the process at once with ``status``, after flushing the standard streams.

    With ``quiet_native``, file descriptor 2 is sent to ``/dev/null`` once Python's streams are flushed,
    so that native threads (Rerun's file writer) add nothing after the command's own message.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    if quiet_native:
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), 2)
    os._exit(status)


def _numeric_warning_sink(sink: list[str], show: Any) -> Any:
    """A ``warnings.showwarning`` that keeps numpy's RuntimeWarnings (one line each) and shows the rest."""

    def showwarning(message: Any, category: type[Warning], filename: str, lineno: int, *rest: Any) -> None:
        if issubclass(category, RuntimeWarning):
            line = f"{_one_line(str(message))} ({Path(filename).name}:{lineno})"
            if line not in sink:
                sink.append(line)
            return
        show(message, category, filename, lineno, *rest)

    return showwarning


def _print_numeric(command: str, lines: list[str]) -> None:
    """Numeric warnings of a command that went on, one line each, after its output."""
    for line in lines:
        print(f"camdp {command}: warning: {line}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
