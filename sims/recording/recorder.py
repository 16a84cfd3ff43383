"""The Rerun recording of an episode: one ``.rrd`` per episode, written while it runs.

Layout (entity paths; timelines ``sim_time`` (episode time, s) and ``block`` (block index)):

=================================  ==================================================================  ============
entity                             content                                                             logged
=================================  ==================================================================  ============
``/world/<body>/<geom>``           MuJoCo geoms of the arm and exoskeleton (capsules, boxes,           static, once
                                   spheres, cylinders, ellipsoids, meshes) in the body frame
``/world/<body>``                  ``Transform3D`` of each body (world pose) per frame                 per block
``/plots/joints/{q,q_ref,q_exo}``  human joint angles, reference, exo joint angles (rad)               per block
``/plots/torque/<kind>``           ``human``, ``voluntary``, ``reflex``, ``exo``,                      per block
                                   ``interaction`` torques (N m), shoulder and elbow
``/plots/fatigue/<joint>``         3-compartment fatigue ``MA, MR, MF`` per joint                      per block
``/plots/assistance``              the controller's assistance level                                   per block
``/camdp/state``, ``/action``,     abstract state ``(s0, ss, s1)``, actions ``(a0, a1)``,              per block
``/reward``                        reward components ``(r0, rs, r1)`` (Scalars)
``/camdp/transitions``             the transition row (``AnyValues``: the 13 columns of                per block
                                   :data:`high_layer.transitions.load.TRANSITION_COLUMNS
                                   <.TRANSITION_COLUMNS>`, labels, status), read back by
                                   :func:`high_layer.load_transitions <.load.load_transitions>`
``/events``                        ``TextLog``: block summaries, policy switches, safety stops,        as they come
                                   divergences, episode end
``/meta``                          metadata (patient parameters, seed, versions) as a Markdown         static
                                   page and as JSON (``AnyValues``); ``/meta/spec`` and
                                   ``/meta/policy``: the CaMDP spec and the policy (JSON)
=================================  ==================================================================  ============

Time series are logged with ``send_columns`` (whole blocks at once, optionally decimated to
``series_rate`` Hz, each block's series ending in one NaN sample so that the viewer leaves the rest
after it blank); the recording is flushed after every block and each block's transition row is
also appended, flushed and fsynced to a JSON-lines sidecar ``<file>.rrd.blocks.jsonl``, so a
process killed mid-episode leaves every finished block readable even if the ``.rrd`` was cut
inside a message (:func:`sims.recording.reader.load_transitions` falls back to the sidecar).

Writing goes through the one writer of ``.rrd`` files, :class:`sims.recording.writer.RrdWriter`:
an exclusive lock (``<file>.rrd.lock``) while it writes, so a second process given the same file is
refused; an existing recording is replaced only when asked (``replace=True``; ``camdp episode
--force``); a write that fails (disk full, read-only or vanished folder) raises
:class:`~sims.recording.guard.RecordingError` naming the file and how many blocks stay readable;
and :meth:`EpisodeRecorder.close` checks after the last flush that the file is whole and the
sidecar holds every block, else raises naming what was lost.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Final

import numpy as np
import rerun as rr

from low_layer.model import arm_spec
from sims.recording.blueprint import blueprint
from sims.recording.geometry import geometry_archetypes, xyzw
from sims.recording.guard import RecordingError
from sims.recording.layout import META_ENTITY, POLICY_ENTITY, RRD_ENTITY, SPEC_ENTITY, sidecar_path
from sims.recording.metadoc import metadata_markdown
from sims.recording.writer import RrdWriter

__all__ = ["APPLICATION_ID", "EpisodeRecorder"]

APPLICATION_ID: Final = "camdp-rehab"
JOINTS: Final = ("shoulder", "elbow")
_TORQUES: Final = (
    ("human", "tau_human"),
    ("voluntary", "tau_voluntary"),
    ("reflex", "tau_reflex"),
    ("exo", "tau_exo"),
    ("interaction", "tau_interaction"),
)


def _blocks(n: int) -> str:
    return f"{n} block{'s' if n != 1 else ''}"


def _decimate(time: np.ndarray, rate: float | None) -> np.ndarray:
    """Indices of the samples kept at about ``rate`` Hz (all when ``rate`` is None)."""
    n = len(time)
    if rate is None or n < 2:
        return np.arange(n)
    dt = float(np.median(np.diff(time)))
    step = max(int(round(1.0 / (rate * dt))), 1) if dt > 0 else 1
    idx = np.arange(0, n, step)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


class EpisodeRecorder:
    """Writes one episode to a ``.rrd`` file (and its block sidecar) while it runs.

    Parameters
    ----------
    path : path-like
        The ``.rrd`` file; its folder is created.
    recording_id : str
        Rerun recording id (deterministic, e.g. ``"episode-0-seed-3"``).
    metadata : mapping
        JSON-able static metadata (patient parameters, seed, versions, ...), logged under ``/meta``.
    spec : mapping, optional
        The CaMDP spec object (``high_layer.spec.camdp_to_dict``), logged as static JSON.
    policy : mapping, optional
        The policy or schedule description, logged as static JSON.
    series_rate : float or None
        Rate (Hz) the control-rate time series are decimated to; None keeps every sample.
    replace : bool
        Replace an existing recording and sidecar; by default they are an error.
    arm : str
        The arm-exo model (:data:`low_layer.model.ARMS`): its joints label the series (planar:
        ``shoulder``, ``elbow``; ``arm4``: ``shoulder_flex``, ``shoulder_abd``, ``shoulder_rot``,
        ``elbow``) and its geoms are the 3D arm.

    Raises
    ------
    RecordingError
        If another process writes the same file, a recording exists and ``replace`` is false, or the
        file cannot be created.

    Notes
    -----
    Use as a context manager, or call :meth:`close`. Not thread-safe. Library code: prints nothing.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        recording_id: str,
        metadata: Mapping[str, Any],
        spec: Mapping[str, Any] | None = None,
        policy: Mapping[str, Any] | None = None,
        series_rate: float | None = 100.0,
        replace: bool = False,
        arm: str = "arm_exo",
    ) -> None:
        self.path = Path(path)
        self.arm = arm
        self.joints = JOINTS if arm == "arm_exo" else tuple(arm_spec(arm).human_joints)
        self.sidecar = sidecar_path(self.path)
        self.series_rate = series_rate
        self._geometry_done = False
        self._closed = False
        self.blocks_written = 0
        self._writer = RrdWriter(
            self.path,
            application_id=APPLICATION_ID,
            recording_id=recording_id,
            blueprint=blueprint(),
            replace=replace,
            contents=lambda: _blocks(self.blocks_written),
            redo="run the episode again",
        )
        try:
            self._side = open(self.sidecar, "w", encoding="utf-8")  # noqa: SIM115 (closed in close())
        except OSError as exc:
            with contextlib.suppress(RecordingError):
                self._writer.close()
            raise RecordingError(f"{self.sidecar}: cannot create the block sidecar ({exc.strerror or exc})") from None
        rec = self._writer.stream
        meta = _jsonable(dict(metadata))
        rec.log("/meta", rr.TextDocument(metadata_markdown(meta), media_type=rr.MediaType.MARKDOWN), static=True)
        rec.log(META_ENTITY, rr.AnyValues(metadata_json=json.dumps(meta)), static=True)
        if spec is not None:
            rec.log(SPEC_ENTITY, rr.TextDocument(json.dumps(_jsonable(spec))), static=True)
        if policy is not None:
            rec.log(POLICY_ENTITY, rr.TextDocument(json.dumps(_jsonable(policy), indent=1)), static=True)
        joint_names = self.joints
        rec.log("/plots/joints/q", rr.SeriesLines(names=[f"q_{j}" for j in joint_names]), static=True)
        rec.log("/plots/joints/q_ref", rr.SeriesLines(names=[f"q_ref_{j}" for j in joint_names]), static=True)
        rec.log("/plots/joints/q_exo", rr.SeriesLines(names=[f"q_exo_{j}" for j in joint_names]), static=True)
        for kind, _ in _TORQUES:
            rec.log(f"/plots/torque/{kind}", rr.SeriesLines(names=[f"{kind}_{j}" for j in joint_names]), static=True)
        for j in joint_names:
            rec.log(f"/plots/fatigue/{j}", rr.SeriesLines(names=[f"{c}_{j}" for c in ("MA", "MR", "MF")]), static=True)
        rec.log("/plots/assistance", rr.SeriesLines(names=["assistance"]), static=True)
        rec.log("/camdp/state", rr.SeriesLines(names=["s0", "ss", "s1"]), static=True)
        rec.log("/camdp/action", rr.SeriesLines(names=["a0", "a1"]), static=True)
        rec.log("/camdp/reward", rr.SeriesLines(names=["r0", "rs", "r1"]), static=True)
        try:  # the static part goes to disk now: fd 2 is not held while the first block runs
            self._writer.flush()
        except RecordingError:
            with contextlib.suppress(OSError):
                self._side.close()
            self._writer.close()
            raise

    # -- geometry -------------------------------------------------------------------------
    @property
    def geometry_logged(self) -> bool:
        """Whether :meth:`log_geometry` has run."""
        return self._geometry_done

    def log_geometry(self, model: Any, body_names: Sequence[str]) -> None:
        """Log the model's geoms once, static, under ``/world/<body>/<geom>``.

        Bodies not in ``body_names`` (which get no per-frame transform) get their rest pose as a
        static transform; the world body's geoms go under ``/world/world``.
        """
        if self._geometry_done:
            return
        import mujoco

        rec = self._writer.stream
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        tracked = set(body_names)
        logged_bodies: set[str] = set()
        for body_id, geom, arch in geometry_archetypes(model):
            body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id) or f"body{body_id}"
            rec.log(f"/world/{body}/{geom}", arch, static=True)
            if body not in tracked and body not in logged_bodies:
                logged_bodies.add(body)
                rec.log(
                    f"/world/{body}",
                    rr.Transform3D(
                        translation=data.xpos[body_id].copy(), quaternion=rr.Quaternion(xyzw=xyzw(data.xquat[body_id]))
                    ),
                    static=True,
                )
        self._geometry_done = True

    # -- per block ------------------------------------------------------------------------
    def log_trace(self, trace: Any, t0: float) -> None:
        """Log a block's ``BlockTrace`` with ``send_columns``, its time shifted by ``t0`` seconds."""
        time = np.asarray(trace.time, dtype=np.float64)
        idx = _decimate(time, self.series_rate)
        # one NaN sample just after the block's last one: the viewer breaks the line there instead of
        # drawing a straight line across the rest that follows (nothing is measured during a rest)
        step = float(np.median(np.diff(time[idx]))) if idx.size > 1 else 1e-3
        times = [rr.TimeColumn("sim_time", duration=np.append(t0 + time[idx], t0 + time[idx][-1] + step))]
        send = self._writer.stream.send_columns

        def series(entity: str, values: Any) -> None:
            arr = np.asarray(values, dtype=np.float64)[idx].reshape(len(idx), -1)
            arr = np.vstack([arr, np.full((1, arr.shape[1]), np.nan)])
            send(entity, indexes=times, columns=rr.Scalars.columns(scalars=arr))

        series("/plots/joints/q", trace.q)
        series("/plots/joints/q_ref", trace.q_ref)
        if getattr(trace, "q_exo", None) is not None:
            series("/plots/joints/q_exo", trace.q_exo)
        for kind, attr in _TORQUES:
            if getattr(trace, attr, None) is not None:
                series(f"/plots/torque/{kind}", getattr(trace, attr))
        fatigue = np.asarray(trace.fatigue, dtype=np.float64)
        for j, joint in enumerate(self.joints):
            series(f"/plots/fatigue/{joint}", fatigue[:, j, :])
        series("/plots/assistance", np.asarray(trace.assistance, dtype=np.float64).reshape(-1, 1))
        body_time = np.asarray(getattr(trace, "body_time", ()), dtype=np.float64)
        if body_time.size:
            pos = np.asarray(trace.body_pos, dtype=np.float64)
            quat = xyzw(np.asarray(trace.body_quat, dtype=np.float64))
            btimes = [rr.TimeColumn("sim_time", duration=t0 + body_time)]
            for b, body in enumerate(trace.body_names):
                send(
                    f"/world/{body}",
                    indexes=btimes,
                    columns=rr.Transform3D.columns(translation=pos[:, b], quaternion=quat[:, b]),
                )

    def log_block(self, row: Mapping[str, Any], *, t_end: float, extra: Mapping[str, Any] | None = None) -> None:
        """Log a block's transition row (Scalars, ``AnyValues``, sidecar line), then flush both files.

        Parameters
        ----------
        row : mapping
            The transition row: the 13 transition columns.
        t_end : float
            Episode time (s) at the end of the block, where the per-block scalars are placed.
        extra : mapping, optional
            More JSON-able fields stored with the row (labels, status, strategy, controller, ...).
        """
        block = int(row["block"])
        idx = [rr.TimeColumn("block", sequence=[block]), rr.TimeColumn("sim_time", duration=[t_end])]
        rec = self._writer.stream
        send = rec.send_columns
        send(
            "/camdp/state",
            indexes=idx,
            columns=rr.Scalars.columns(scalars=np.array([[row["s0_next"], row["ss_next"], row["s1_next"]]], float)),
        )
        send(
            "/camdp/action", indexes=idx, columns=rr.Scalars.columns(scalars=np.array([[row["a0"], row["a1"]]], float))
        )
        send(
            "/camdp/reward",
            indexes=idx,
            columns=rr.Scalars.columns(scalars=np.array([[row["r0"], row["rs"], row["r1"]]])),
        )
        full = {k: _jsonable(v) for k, v in row.items()}
        full.update({k: _jsonable(v) for k, v in (extra or {}).items()})
        rec.set_time("block", sequence=block)
        rec.set_time("sim_time", duration=t_end)
        values = {k: v for k, v in full.items() if isinstance(v, int | float | str) and not isinstance(v, bool)}
        rec.log(RRD_ENTITY, rr.AnyValues(**values))  # type: ignore[arg-type]  # (stub types kwargs as bool)
        rec.reset_time()
        self.flush()
        try:
            self._side.write(json.dumps(full) + "\n")
            self._side.flush()
            os.fsync(self._side.fileno())
        except OSError as exc:
            self._writer.fail(self.sidecar, exc)
        self.blocks_written += 1

    def log_events(self, events: Sequence[tuple[float, str, str]]) -> None:
        """Log ``(time, level, text)`` events (levels ``INFO``, ``WARN``, ``ERROR``) as one ``TextLog`` column."""
        if not events:
            return
        t = np.array([e[0] for e in events], dtype=np.float64)
        self._writer.stream.send_columns(
            "/events",
            indexes=[rr.TimeColumn("sim_time", duration=t)],
            columns=rr.TextLog.columns(text=[e[2] for e in events], level=[e[1] for e in events]),
        )

    def flush(self) -> None:
        """Flush the recording to disk.

        Raises
        ------
        RecordingError
            If the write fails (disk full, read-only, folder deleted): the blocks flushed before stay
            readable.
        """
        self._writer.flush()

    def close(self) -> None:
        """Flush, write the footer, close the files and check that they are whole (idempotent).

        Raises
        ------
        RecordingError
            If the last flush fails, or afterwards the file or its sidecar is missing, not whole, or
            not this recorder's (removed or replaced while written): the message names what was lost.
            Not raised again after a write already failed.
        """
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(OSError):
            self._side.close()
        self._writer.close()
        if not self._writer.failed:
            self._check_sidecar()

    def _check_sidecar(self) -> None:
        """After the last flush (the file is whole): the sidecar holds every block."""
        n = self.blocks_written
        try:
            with open(self.sidecar, encoding="utf-8") as fh:
                lines = sum(1 for line in fh if line.endswith("\n"))
        except OSError:
            raise RecordingError(
                f"{self.sidecar}: the block sidecar is gone after the last flush (the recording itself is whole)"
            ) from None
        if lines != n:
            raise RecordingError(f"{self.sidecar}: the block sidecar holds {lines} of the {_blocks(n)} written")

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
