"""A study directory's result store: one result file per task and the manifest that vouches for them.

Each finished task's result is written to its own file ``DIR/results/<key>.json`` atomically
(:func:`high_layer.files.atomic_write_bytes`), so a file that exists is complete; the manifest
``DIR/manifest.json`` records, after every change, each task's status (``"ok"``, ``"failed"``),
attempts, error and the SHA-256 of its result. A result that does not match its digest (edited,
copied from another task, truncated) or that the manifest does not list is not done, and nothing is
read or written through a symlink out of ``DIR``. Only regular files are read: a directory or FIFO
where a result or the manifest should be is refused in one line (reading a FIFO would block forever).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Literal, Protocol, TypeVar, overload, runtime_checkable

from high_layer.files import atomic_write_bytes, atomic_write_json
from high_layer.jsonfile import read_text
from sims.errors import ResultFormatError, SimsError
from sims.runtime.files import NotRegularFileError, check_regular, sha256_file, sha256_json

__all__ = [
    "JsonResult",
    "ResultStore",
    "StateError",
    "TaskOutcome",
    "finished_results",
    "sha256_file",
    "sha256_json",
]


@runtime_checkable
class JsonResult(Protocol):
    """A typed task result: written as ``to_json()``, read back by its class's ``from_json(data, where)``."""

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        ...


R = TypeVar("R")


@dataclass(frozen=True)
class TaskOutcome:
    """What happened to one task: ``status`` ``"ok"``, ``"skipped"`` (finished earlier) or ``"failed"``."""

    key: str
    status: Literal["ok", "skipped", "failed"]
    attempts: int
    error: str | None = None
    seconds: float = 0.0


class StateError(SimsError):
    """A study directory's state cannot be trusted or read; the message names the file and how to go on."""


_TASK_STATUSES: Final = ("ok", "failed")


def _check_manifest_shape(data: Any, path: Path) -> dict[str, Any]:
    """The parsed manifest, checked enough that no later lookup fails with a KeyError or TypeError."""
    if not isinstance(data, dict):
        raise StateError(f"{path}: malformed manifest: expected a JSON object, got {type(data).__name__}")
    tasks = data.setdefault("tasks", {})
    if not isinstance(tasks, dict):
        raise StateError(f"{path}: malformed manifest: 'tasks' must be an object, got {type(tasks).__name__}")
    for key, entry in tasks.items():
        if not isinstance(entry, dict):
            raise StateError(f"{path}: malformed manifest: tasks[{key!r}] must be an object")
        missing = [k for k in ("status", "attempts") if k not in entry]
        if missing:
            raise StateError(f"{path}: malformed manifest: tasks[{key!r}] lacks {', '.join(missing)}")
        if entry["status"] not in _TASK_STATUSES:
            raise StateError(f"{path}: malformed manifest: tasks[{key!r}].status {entry['status']!r} is not ok/failed")
        if entry["status"] == "ok" and not isinstance(entry.get("sha256"), str):
            raise StateError(f"{path}: malformed manifest: tasks[{key!r}] has no result digest (sha256)")
    return data


@dataclass
class ResultStore:
    """Per-task result files and the manifest of a study directory.

    Every finished task's entry in the manifest holds the SHA-256 of its result file; a result
    counts as done only when its file is there, is a regular file inside the directory (no symlink
    anywhere below ``directory``) and matches that digest. Anything else (an edited, copied or
    truncated result, a result without an entry) is run again.

    Parameters
    ----------
    directory : path-like
        Study directory; results go to ``directory/results``.
    study : str
        What the directory holds (``"campaign"``, ``"trial"``), for messages.

    Raises
    ------
    StateError
        If the manifest cannot be read or is malformed (one line naming the file).
    """

    directory: Path
    study: str = "study"
    _manifest: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        path = self.manifest_path
        if path.exists() or path.is_symlink():
            self.check_inside(path)
            self._check_regular(path, "manifest")
            try:
                data = json.loads(read_text(path, kind="manifest", error=StateError, max_bytes=1 << 30))
            except json.JSONDecodeError as exc:
                raise StateError(f"{path}: cannot read manifest (invalid JSON at line {exc.lineno})") from None
            except RecursionError:
                raise StateError(f"{path}: cannot read manifest (nested too deep)") from None
            self._manifest = _check_manifest_shape(data, path)
        self._manifest.setdefault("tasks", {})

    @property
    def manifest_path(self) -> Path:
        """``directory/manifest.json``."""
        return self.directory / "manifest.json"

    @property
    def manifest(self) -> dict[str, Any]:
        """The manifest (a copy)."""
        return json.loads(json.dumps(self._manifest))

    def check_inside(self, path: Path) -> None:
        """Refuse a path that leaves the directory through a symlink (``results/`` linked elsewhere).

        Raises
        ------
        StateError
            Naming the symlink and where it points.
        """
        rel = Path(path).relative_to(self.directory)
        here = self.directory
        for part in rel.parts:
            here = here / part
            if here.is_symlink():
                target = os.readlink(here)
                raise StateError(
                    f"{here}: is a symlink (to {target}); a {self.study} keeps its state inside {self.directory}"
                )

    @staticmethod
    def _check_regular(path: Path, what: str) -> bool:
        try:
            return check_regular(path, what=what)
        except NotRegularFileError as exc:
            raise StateError(str(exc)) from None

    def result_path(self, key: str) -> Path:
        """``directory/results/<key>.json``."""
        if not key or key.startswith("/") or ".." in Path(key).parts:
            raise ValueError(f"task key {key!r}: must be a relative path without '..'")
        return self.directory / "results" / f"{key}.json"

    def status(self, key: str) -> Literal["done", "missing", "mismatch"]:
        """``"done"`` (result there, matching its digest), ``"missing"`` or ``"mismatch"`` (changed since written)."""
        entry = self._manifest["tasks"].get(key)
        path = self.result_path(key)
        self.check_inside(path)
        if not self._check_regular(path, "result"):
            return "missing"
        if not isinstance(entry, dict) or entry.get("status") != "ok":
            return "mismatch"  # a result the manifest does not list: copied in, or from a failed write
        return "done" if sha256_file(path, what="result") == entry.get("sha256") else "mismatch"

    def done(self, key: str) -> bool:
        """Whether the task finished and its result file is the one written then (digest checked)."""
        return self.status(key) == "done"

    @overload
    def load(self, key: str) -> dict[str, Any]: ...

    @overload
    def load(self, key: str, kind: type[R]) -> R: ...

    def load(self, key: str, kind: type[Any] | None = None) -> Any:
        """The result of a finished task (digest checked): its JSON object, or ``kind.from_json`` of it.

        Parameters
        ----------
        key : str
        kind : type with a ``from_json(data, where)`` classmethod, optional
            The typed result to build (:class:`sims.trial.results.CourseResult`, ...); None: the dict.

        Raises
        ------
        StateError
            If it is missing, does not match its digest, is not a JSON object, or is not the shape of
            ``kind`` (the message names the file and the key).
        """
        path = self.result_path(key)
        state = self.status(key)
        if state != "done":
            why = "is missing" if state == "missing" else "does not match its digest in the manifest (changed?)"
            raise StateError(f"{path}: result {why}; run the {self.study} again with --resume to recompute it")
        try:
            data = json.loads(read_text(path, kind="result", error=StateError, max_bytes=1 << 30))
        except json.JSONDecodeError as exc:
            raise StateError(f"{path}: cannot read task result (invalid JSON at line {exc.lineno})") from None
        if not isinstance(data, dict):
            raise StateError(f"{path}: task result is not a JSON object")
        if kind is None:
            return data
        try:
            return kind.from_json(data, "")
        except ResultFormatError as exc:
            raise StateError(f"{path}: not a {kind.__name__}: {exc}") from None

    def set_meta(self, **meta: Any) -> None:
        """Store study-level entries (config, input digests, phase timings) in the manifest."""
        self._manifest.update(meta)
        self._write()

    def record(self, key: str, result: dict[str, Any] | JsonResult | None, outcome: TaskOutcome) -> None:
        """Write a finished task's result (if any) and its manifest entry (with the result's digest).

        ``result`` is a JSON-ready dict or a typed result, written as its ``to_json()``.
        """
        entry: dict[str, Any] = {
            "status": outcome.status,
            "attempts": outcome.attempts,
            "error": outcome.error,
            "seconds": outcome.seconds,
        }
        if result is not None:
            path = self.result_path(key)
            self.check_inside(path)
            self._check_regular(path, "result")
            obj = result.to_json() if isinstance(result, JsonResult) else result
            data = json.dumps(obj, allow_nan=False).encode()
            atomic_write_bytes(path, data)
            entry["sha256"] = hashlib.sha256(data).hexdigest()
        self._manifest["tasks"][key] = entry
        self._write()

    def _write(self) -> None:
        self.check_inside(self.manifest_path)
        self._check_regular(self.manifest_path, "manifest")
        atomic_write_json(self.manifest_path, self._manifest)


def finished_results(store: ResultStore, keys: Iterable[str]) -> dict[str, dict[str, Any]]:
    """The results of the tasks among ``keys`` that finished (in any run)."""
    return {k: store.load(k) for k in keys if store.done(k)}
