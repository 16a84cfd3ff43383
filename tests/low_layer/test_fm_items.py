"""FM-UE items, their continuous points and the 3D probe's score on synthetic traces with known answers (no physics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from low_layer.outcomes.fm_items import (
    ARRIVAL_RADIUS_M,
    DYSMETRIA_NONE_M,
    DYSMETRIA_SLIGHT_M,
    ELBOW_FAULT_DEG,
    LATE_PHASE,
    MOVEMENTS,
    SCORED_ITEMS,
    TIME_FULL_S,
    TIME_NONE_S,
    CoordinationTrace,
    FMItemError,
    IsolatedScore,
    MovementTrace,
    coordination_items,
    dysmetria_points,
    excursion_points,
    excursion_score,
    isolated_movement,
    isolated_points,
    reached_fraction,
    time_points,
)
from low_layer.outcomes.fugl_meyer import FULL, NONE
from low_layer.outcomes.probe3d_score import IMPUTED_ITEMS, fm_proxy, fm_proxy_points, score_fm_items

FS = 200.0
T = 600  # 3 s
SIDE = np.array([0.0, 0.0, 0.0, 0.17])


def ramp(start, target, share=1.0, n=T):
    """Joint angles moving linearly from start to start + share * (target - start), then holding."""
    s = np.clip(np.linspace(0.0, 1.5, n), 0.0, 1.0)[:, None] * share
    return np.asarray(start) + s * (np.asarray(target) - np.asarray(start))


def movement(start, target, share=1.0):
    return MovementTrace(ramp(start, target, share), np.asarray(start, float), np.asarray(target, float))


def test_reached_fraction_full_none_partial_and_wrong_way():
    assert reached_fraction(np.linspace(0.0, 1.3, 50), 0.0, 1.3) == 1.0
    assert reached_fraction(np.zeros(50), 0.0, 1.3) == 0.0
    assert reached_fraction(np.linspace(0.0, 0.65, 50), 0.0, 1.3) == pytest.approx(0.5)
    assert reached_fraction(np.linspace(0.0, -0.5, 50), 0.0, 1.3) == 0.0
    # towards a lower target (extension) and the largest excursion counts, not the last sample
    assert reached_fraction(np.r_[np.linspace(2.0, 1.0, 20), np.full(20, 1.8)], 2.0, 0.0) == pytest.approx(0.5)


def test_excursion_score_thresholds():
    assert [excursion_score(x) for x in (0.0, 0.04, 0.05, 0.5, 0.89, 0.9, 1.0)] == [0, 0, 1, 1, 1, 2, 2]


def test_excursion_points_meet_the_score_at_the_thresholds_and_are_monotone_and_continuous():
    f = np.linspace(0.0, 1.0, 2001)
    points = np.array([excursion_points(float(x)) for x in f])
    scores = np.array([excursion_score(float(x)) for x in f])
    ends = scores != 1
    np.testing.assert_array_equal(points[ends], scores[ends])  # 0 and 2 wherever the item scores 0 and 2
    assert f[ends & (f > 0.5)].min() == pytest.approx(FULL) and f[ends & (f < 0.5)].max() < NONE
    assert np.all(np.abs(points - scores) <= 1.0)  # inside the partial band: within one point of its 1
    slope = 2.0 / (FULL - NONE)
    assert np.all(np.diff(points) >= 0.0) and np.abs(np.diff(points)).max() <= slope * (f[1] - f[0]) + 1e-12
    assert excursion_points(NONE) == 0.0 and excursion_points(FULL) == 2.0
    assert excursion_points((NONE + FULL) / 2) == pytest.approx(1.0)


def test_part_d_points_meet_the_scores_at_the_thresholds_and_fall_with_the_error():
    miss = np.linspace(0.0, 0.08, 801)
    d = np.array([dysmetria_points(float(m)) for m in miss])
    assert np.all(np.diff(d) <= 0.0) and np.abs(np.diff(d)).max() < 0.01
    assert np.all(d[miss <= DYSMETRIA_NONE_M] == 2.0) and np.all(d[miss >= DYSMETRIA_SLIGHT_M] == 0.0)
    extra = np.linspace(0.0, 8.0, 801)
    t = np.array([time_points(float(x)) for x in extra])
    assert np.all(np.diff(t) <= 0.0) and np.abs(np.diff(t)).max() < 0.01
    assert np.all(t[extra <= TIME_FULL_S] == 2.0) and np.all(t[extra >= TIME_NONE_S] == 0.0)
    assert time_points(4.0) == pytest.approx(1.0)
    # a movement that never arrives takes its share (the item: 0 outright)
    assert time_points(1.0, arrived=0.9) == pytest.approx(1.8) and time_points(1.0, arrived=0.0) == 0.0
    # on the synthetic traces: exact reaches score 2 and 2; never arriving, 0 and 0
    exact, never = coordination_items(coordination()), coordination_items(coordination(arrive=False))
    assert dysmetria_points(float(np.median(exact.miss[::2]))) == 2.0 and time_points(exact.extra_time) == 2.0
    assert dysmetria_points(float(np.median(never.miss[::2]))) == 0.0
    assert time_points(never.extra_time, float(np.mean(never.arrived))) < 2.0 * 0.5


def abduction(elbow_flex_at: float | None, share: float = 1.0) -> MovementTrace:
    """Abduction 0 -> 1.3 rad with the elbow flexing by 40 deg when abduction reaches ``elbow_flex_at``."""
    target = np.array([0.0, 1.3, 0.0, 0.17])
    q = ramp(SIDE, target, share)
    if elbow_flex_at is not None:
        q[q[:, 1] >= elbow_flex_at * 1.3, 3] += math.radians(40.0)
    return MovementTrace(q, SIDE, target)


def test_abduction_with_the_elbow_straight_scores_2_and_without_movement_0():
    assert isolated_movement(abduction(None), 1, ("elbow_flexion",)).score == 2
    assert isolated_movement(abduction(None, share=0.0), 1, ("elbow_flexion",)).score == 0
    partial = isolated_movement(abduction(None, share=0.5), 1, ("elbow_flexion",))
    assert partial.score == 1 and partial.fraction == pytest.approx(0.5) and partial.fault == ""


def test_elbow_flexion_during_abduction_lowers_the_out_of_synergy_item():
    early = isolated_movement(abduction(0.2), 1, ("elbow_flexion",))
    late = isolated_movement(abduction(0.8), 1, ("elbow_flexion",))
    assert early.fraction == late.fraction == 1.0
    assert early.score == 0 and early.fault == "elbow_flexion" and early.fault_progress < LATE_PHASE
    assert late.score == 1 and late.fault_progress >= LATE_PHASE
    # a flexion within the tolerance is no fault
    q = abduction(None).q.copy()
    q[:, 3] += math.radians(ELBOW_FAULT_DEG - 1.0)
    assert isolated_movement(MovementTrace(q, SIDE, abduction(None).target), 1, ("elbow_flexion",)).score == 2


def test_faulted_points_read_the_progress_before_the_fault_within_the_faulted_score():
    early = isolated_movement(abduction(0.2), 1, ("elbow_flexion",))
    late = isolated_movement(abduction(0.8), 1, ("elbow_flexion",))
    clean = isolated_movement(abduction(None), 1, ("elbow_flexion",))
    assert isolated_points(clean) == excursion_points(clean.fraction) == 2.0
    assert isolated_points(late) == late.score == 1.0
    assert isolated_points(early) == pytest.approx((early.fault_progress - NONE) / (LATE_PHASE - NONE))
    assert 0.0 < isolated_points(early) < 1.0
    # continuous across the immediate/late boundary, where the score steps from 0 to 1
    below, above = (IsolatedScore(0, 1.0, "elbow_flexion", LATE_PHASE + e) for e in (-1e-6, 1e-6))
    assert isolated_points(above) - isolated_points(below) < 1e-4
    # monotone in the progress, equal to the score outside (NONE, LATE_PHASE), never above the unfaulted value
    for fraction in (0.3, 0.6, 0.95, 1.0):
        progress = np.linspace(0.0, fraction, 101)
        pts = np.array([isolated_points(IsolatedScore(0, fraction, "abduction", float(p))) for p in progress])
        assert np.all(np.diff(pts) >= 0.0) and np.all(pts <= excursion_points(fraction))
        assert np.all(pts[progress <= NONE] == 0.0) and np.all(pts[progress >= LATE_PHASE] == 1.0)


def test_abduction_during_shoulder_flexion_is_a_fault():
    target = np.array([math.pi / 2, 0.0, 0.0, 0.17])
    q = ramp(SIDE, target)
    q[:, 1] = np.linspace(0.0, 1.2, T)  # abducts from the start: 15 deg a third of the way up
    s = isolated_movement(MovementTrace(q, SIDE, target), 0, ("elbow_flexion", "abduction"))
    assert s.fault == "abduction" and s.score == 0


def coordination(hand_offset=0.0, lag=0.0, arrive=True):
    """Ten knee-face segments of 1.5 s (0.6 s reach); the hand at each target ``lag`` s after the reach."""
    knee, face = np.array([0.4, -0.1, 1.0]), np.array([0.3, 0.1, 1.5])
    seg, reach = 300, 0.6
    hand, targets = [], []
    for k in range(10):
        a, b = (knee, face) if k % 2 == 0 else (face, knee)
        end = b + (np.array([hand_offset, 0.0, 0.0]) if k % 2 == 0 else 0.0)
        if not arrive and k % 2 == 0:
            end = a + 0.3 * (b - a)
        t = np.arange(seg) / FS
        s = np.clip(t / (reach + lag), 0.0, 1.0)[:, None]
        hand.append(a + s * (end - a))
        targets.append(b)
    return CoordinationTrace(
        np.concatenate(hand), np.array(targets), np.arange(10) * seg, np.arange(10) % 2 == 0, reach, FS
    )


def test_coordination_scores_accuracy_and_time():
    exact = coordination_items(coordination())
    assert (exact.dysmetria, exact.time) == (2, 2)
    np.testing.assert_allclose(exact.miss, 0.0, atol=1e-12)
    assert exact.arrived.all() and exact.extra_time < 0.1
    slight = coordination_items(coordination(hand_offset=(DYSMETRIA_NONE_M + DYSMETRIA_SLIGHT_M) / 2))
    assert slight.dysmetria == 1 and slight.time == 2
    assert coordination_items(coordination(hand_offset=0.1)).dysmetria == 0
    # 0.3 s late at each of ten arrivals: about 3 s slower (1); 0.85 s: over 6 s (0)
    slow = coordination_items(coordination(lag=0.3))
    assert slow.time == 1 and 2.0 < slow.extra_time < 6.0
    assert coordination_items(coordination(lag=0.85)).time == 0
    never = coordination_items(coordination(arrive=False))
    assert never.time == 0 and never.dysmetria == 0 and not never.arrived[::2].any()
    assert np.all(never.miss[::2] > ARRIVAL_RADIUS_M)


def all_items(value: int) -> dict[str, int]:
    return dict.fromkeys(SCORED_ITEMS, value)


def test_fm_proxy_imputation():
    assert sum(p for p, _ in IMPUTED_ITEMS.values()) + 2 * len(SCORED_ITEMS) == 66
    assert fm_proxy(all_items(2))[0] == 66.0
    assert fm_proxy(all_items(0))[0] == 0.0
    # half of every scored item: the imputed items get half, but A V needs a full A IV
    half, imputed = fm_proxy(all_items(1))
    assert imputed["A.V.normal_reflex_activity"] == 0.0
    assert half == pytest.approx(10 + (46 - 2) / 2)
    # all 2 but one A IV item at 1: A's share 15/16, no A V
    items = all_items(2) | {"A.IV.shoulder_abduction_0_90": 1}
    total, imputed = fm_proxy(items)
    assert imputed["A.V.normal_reflex_activity"] == 0.0 and imputed["D.tremor"] == 2.0
    assert total == pytest.approx(19 + 42 * 15 / 16 + 2)


def test_fm_proxy_points_is_fm_proxy_on_integer_points_and_continuous_between():
    rng = np.random.default_rng(22)
    for row in rng.integers(0, 3, size=(400, len(SCORED_ITEMS))):
        items = {k: int(v) for k, v in zip(SCORED_ITEMS, row, strict=True)}
        assert fm_proxy_points(items) == fm_proxy(items)
        assert fm_proxy_points({k: float(v) for k, v in items.items()}) == fm_proxy(items)
    # the A V gate rises continuously: all 2 but A IV abduction at 2 - eps is eps-close to 66
    below = fm_proxy_points(all_items(2) | {"A.IV.shoulder_abduction_0_90": 2.0 - 1e-6})[0]
    assert 66.0 - below < 1e-4 and fm_proxy(all_items(2) | {"A.IV.shoulder_abduction_0_90": 1})[0] < 64.0
    # raising any one item's points never lowers the total
    for row in rng.uniform(0.0, 2.0, size=(200, len(SCORED_ITEMS))):
        points = dict(zip(SCORED_ITEMS, row.tolist(), strict=True))
        k = SCORED_ITEMS[int(rng.integers(len(SCORED_ITEMS)))]
        more = points | {k: min(points[k] + 0.1, 2.0)}
        assert fm_proxy_points(more)[0] >= fm_proxy_points(points)[0]


def synthetic_movements(share=1.0) -> dict[str, MovementTrace]:
    ear = np.array([0.0, 1.3, -0.95, 1.99])
    knee = np.array([0.5, -0.42, 0.95, 0.17])
    forward = np.array([math.pi / 2, 0.0, 0.0, 0.17])
    pairs = {
        "flexor_synergy": (SIDE, ear),
        "extensor_synergy": (ear, knee),
        "shoulder_flexion_0_90": (SIDE, forward),
        "shoulder_abduction_0_90": (SIDE, np.array([0.0, 1.3, 0.0, 0.17])),
        "shoulder_flexion_90_180": (forward, np.array([1.99, 0.0, 0.0, 0.17])),
    }
    return {k: movement(a, b, share) for k, (a, b) in pairs.items()}


def test_score_fm_items_full_and_no_movement():
    hold = np.full(400, math.pi / 2)
    full = score_fm_items(synthetic_movements(1.0), coordination(), hold, math.pi / 2, FS)
    assert full.items == tuple((k, 2) for k in SCORED_ITEMS)
    assert full.fm_proxy == full.item_total == 66.0 and full.scored_points == 20 and full.nihss_motor_arm == 0
    assert full.points == tuple((k, 2.0) for k in SCORED_ITEMS)
    assert full.item("A.IV.shoulder_abduction_0_90") == 2 and dict(full.faults)["A.IV.shoulder_abduction_0_90"] == ""
    fallen = np.full(400, 0.1)
    none = score_fm_items(synthetic_movements(0.0), coordination(arrive=False), fallen, math.pi / 2, FS)
    assert none.item_total == 0.0 and none.scored_points == 0
    # the hand gets back to the knee (half the movements arrive, 4.5 s late in all): only time and tremor keep points
    assert dict(none.points) == dict.fromkeys(SCORED_ITEMS, 0.0) | {"D.time": time_points(4.5, 0.5)}
    assert none.fm_proxy == pytest.approx(time_points(4.5, 0.5) * (1 + 2 / 4)) and 0.0 < none.fm_proxy < 1.0
    assert none.nihss_motor_arm == 4  # no movement at all
    assert set(MOVEMENTS) == set(synthetic_movements())


def test_score_fm_items_half_way_keeps_the_items_and_grades_the_proxy():
    """Every movement half way: each item 1 (the item total 10 + 44 / 2), the points those of a 50 % excursion."""
    half = score_fm_items(synthetic_movements(0.5), coordination(), np.full(400, math.pi / 2), math.pi / 2, FS)
    points = dict(half.points)
    for k in SCORED_ITEMS[:8]:
        assert half.item(k) == 1 and points[k] == pytest.approx(excursion_points(0.5))
    assert half.item_total == pytest.approx(fm_proxy(dict(half.items))[0]) and half.scored_points == 12
    assert half.fm_proxy == pytest.approx(fm_proxy_points(points)[0])
    assert half.fm_proxy != half.item_total and 0.0 < half.fm_proxy < 66.0


def test_bad_input_names_the_argument():
    with pytest.raises(FMItemError, match=r"q: expected shape \(T, 4\)"):
        MovementTrace(np.zeros((10, 3)), SIDE, SIDE)
    with pytest.raises(FMItemError, match="target: non-finite"):
        MovementTrace(np.zeros((10, 4)), SIDE, np.full(4, np.nan))
    with pytest.raises(FMItemError, match="trace.target: target equals start"):
        isolated_movement(MovementTrace(np.zeros((10, 4)), SIDE, SIDE), 1, ())
    with pytest.raises(FMItemError, match="kept: unknown fault 'wrist'"):
        isolated_movement(abduction(None), 1, ("wrist",))
    with pytest.raises(FMItemError, match="joint: expected a joint index"):
        isolated_movement(abduction(None), 7, ())
    with pytest.raises(FMItemError, match="fraction: expected a number in"):
        excursion_score(1.5)
    with pytest.raises(FMItemError, match="items: missing 'A.II.flexor.shoulder_abduction'"):
        fm_proxy({})
    with pytest.raises(FMItemError, match=r"items\['D.time'\]: expected 0, 1 or 2, got 3"):
        fm_proxy(all_items(2) | {"D.time": 3})
    for bad in (math.nan, 2.5, -0.1, "1", True, None):
        with pytest.raises(FMItemError, match=r"points\['D.time'\]: expected a number in \[0, 2\]"):
            fm_proxy_points(all_items(2) | {"D.time": bad})
    with pytest.raises(FMItemError, match="points: missing 'A.II.flexor.shoulder_abduction'"):
        fm_proxy_points({})
    with pytest.raises(FMItemError, match="points: unknown item 'E.x'"):
        fm_proxy_points(all_items(2) | {"E.x": 1.0})
    with pytest.raises(FMItemError, match="points: expected a mapping"):
        fm_proxy_points([2.0] * 10)
    for bad in (math.nan, 1.2, "0.5", False):
        with pytest.raises(FMItemError, match=r"fraction: expected a finite number in \[0, 1\]"):
            excursion_points(bad)
    with pytest.raises(FMItemError, match=r"median_miss: expected a finite number in \[0, inf\]"):
        dysmetria_points(-0.01)
    for bad in (math.nan, math.inf, "2"):
        with pytest.raises(FMItemError, match="extra_time: expected a finite number"):
            time_points(bad)
    with pytest.raises(FMItemError, match=r"arrived: expected a finite number in \[0, 1\]"):
        time_points(1.0, arrived=1.5)
    with pytest.raises(FMItemError, match="score: expected an IsolatedScore"):
        isolated_points(0.5)
    with pytest.raises(FMItemError, match="score.fault: expected ''"):
        isolated_points(IsolatedScore(0, 0.5, "wrist", 0.2))
    with pytest.raises(FMItemError, match=r"score.fault_progress: expected a finite number in \[0, 0.5\]"):
        isolated_points(IsolatedScore(0, 0.5, "abduction", 0.7))
    with pytest.raises(FMItemError, match="score.fault_progress: expected a finite number"):
        isolated_points(IsolatedScore(0, 0.5, "abduction", math.nan))
    with pytest.raises(FMItemError, match="starts: expected increasing"):
        CoordinationTrace(np.zeros((10, 3)), np.zeros((2, 3)), np.array([5, 2]), np.array([True, False]), 0.6, FS)
    with pytest.raises(FMItemError, match="aimed: expected 2 booleans"):
        CoordinationTrace(np.zeros((10, 3)), np.zeros((2, 3)), np.array([0, 5]), np.array([False, False]), 0.6, FS)
    with pytest.raises(FMItemError, match="reach_time: must be a finite number > 0"):
        CoordinationTrace(np.zeros((10, 3)), np.zeros((2, 3)), np.array([0, 5]), np.array([True, False]), 0.0, FS)
    moves = synthetic_movements()
    with pytest.raises(FMItemError, match=r"movements\['extensor_synergy'\]: expected a MovementTrace"):
        score_fm_items(
            {k: v for k, v in moves.items() if k != "extensor_synergy"}, coordination(), np.ones(400), 1.0, FS
        )
    with pytest.raises(FMItemError, match="hold_elevation: 100 samples, need at least one second"):
        score_fm_items(moves, coordination(), np.ones(100), 1.0, FS)
    with pytest.raises(FMItemError, match="hold_target: must be a number > 0"):
        score_fm_items(moves, coordination(), np.ones(400), -1.0, FS)
    with pytest.raises(FMItemError, match="name: unknown item 'E.x'"):
        score_fm_items(moves, coordination(), np.ones(400), 1.0, FS).item("E.x")
