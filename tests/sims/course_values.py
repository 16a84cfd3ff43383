"""Made-up trial courses for tests of the report, the endpoints and the robust analysis.

They are real :class:`~sims.trial.results.CourseResult` values (what a course returns), with the
numbers a test chooses and neutral values elsewhere, so that the code under test reads exactly the
attributes it reads on a simulated course.
"""

from __future__ import annotations

from collections.abc import Sequence

from sims.trial.results import BlockRow, CourseResult, CourseTotals, ProbeSummary, SessionCounts, SessionResult

TIMING = ("blocks", "rests", "probes", "dose", "recovery", "abstraction")


def probe(fm_proxy: float, fm_ue_true: float | None = None, nihss: int = 2) -> ProbeSummary:
    """A planar probe summary with this proxy (and error-free FM-UE, default the proxy)."""
    true = fm_proxy if fm_ue_true is None else fm_ue_true
    return ProbeSummary("planar", true, {"D.time": 2}, fm_proxy, nihss, (0.8, 0.9), ("ok",),
                        subscores=(0.8, 0.8, 0.8, 0.8))  # fmt: skip


def course(
    *,
    index: int = 0,
    patient: str = "moderate#0",
    policy: str = "heuristic",
    rested: Sequence[float] = (40.0, 41.0),
    session_ends: Sequence[float] | None = None,
    fm_ue: tuple[int, int] = (30, 30),
    days: float = 400.0,
    endpoint: float | None = None,
    blocks_per_session: int = 0,
    block: tuple[str, str] = ("transparent", "active"),
    repetitions: float = 0.0,
    rests: int = 0,
    fatigue: tuple[float, float] = (0.0, 0.0),
    true: Sequence[float] | None = None,
) -> CourseResult:
    """One course: the FM proxy at each rested probe (``rested``: every session's start, then post).

    ``session_ends`` is the proxy at each session's end probe (default: its start + 0.1); ``fm_ue`` the
    rated baseline and post; ``true`` the error-free FM-UE at the rested probes (default the proxy);
    ``endpoint`` defaults to the proxy's change; ``repetitions`` are spread evenly over the sessions.
    """
    sessions = len(rested) - 1
    ends = [r + 0.1 for r in rested[:-1]] if session_ends is None else list(session_ends)
    trues = list(rested) if true is None else list(true)
    per = SessionCounts(blocks_per_session, 0, 0, 0, repetitions / max(sessions, 1), 0.0)
    result = [
        SessionResult(
            s,
            per,
            probe(rested[s], trues[s]),
            probe(ends[s]),
            fm_ue[0],
            fm_ue[0],
            0.0,
            0.0,
            0.0,
            (0.5, 0.5),
            (0.0, 0.0),
            0.0,
            days + s,
        )  # fmt: skip
        for s in range(sessions)
    ]
    rows = tuple(
        BlockRow(s, b, 0.0, "practice", block[0], block[1], "ok", 0.0)
        for s in range(sessions)
        for b in range(blocks_per_session)
    )
    counts = SessionCounts(sessions * blocks_per_session, rests, 0, 0, repetitions, 0.0)
    totals = CourseTotals(counts, repetitions / 35.0, fatigue[0], fatigue[1], (0.5, 0.5), (0.0, 0.0), 0.0)
    return CourseResult(
        policy=policy,
        describe={"policy": policy},
        index=index,
        patient=patient,
        baseline=probe(rested[0], trues[0]),
        post=probe(rested[-1], trues[-1]),
        fm_ue_baseline=fm_ue[0],
        fm_ue_post=fm_ue[1],
        sessions=tuple(result),
        blocks=rows,
        totals=totals,
        timing=dict.fromkeys(TIMING, 0.1),
        seconds=1.0,
        cpu_seconds=1.0,
        endpoint=rested[-1] - rested[0] if endpoint is None else endpoint,
    )
