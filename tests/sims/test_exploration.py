"""Exploration design and coverage report."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sims.clinical import ClinicalAbstraction, impairment_from_fm
from sims.episode.actions import REST
from sims.exploration import (
    ExplorationDesign,
    ExplorationError,
    coverage_report,
    explore,
    rerate,
    session_actions,
)


def test_session_actions_are_balanced_without_repeats_and_repeat_with_them():
    rng = np.random.default_rng(0)
    a = session_actions(64, 2, 4, 0.0, rng)
    pairs, counts = np.unique(a[:, 0] * 4 + a[:, 1], return_counts=True)
    assert pairs.tolist() == list(range(8)) and counts.tolist() == [8] * 8
    b = session_actions(2000, 2, 4, 0.5, np.random.default_rng(1))
    same = np.all(b[1:] == b[:-1], axis=1).mean()
    assert 0.5 <= same <= 0.6  # repeats, plus the odd permutation draw equal to the last pair


def test_explore_is_seeded_and_rates_rests_as_supported_rests():
    design = ExplorationDesign(
        presets=("moderate",), sessions=1, blocks=6, block_duration=3.0, rest_between_blocks=5.0, repeat=0.0, seed=3
    )
    t1, t2 = explore(design), explore(design)
    pd.testing.assert_frame_equal(t1, t2)
    assert len(t1) == 6
    assert (t1["impairment"] == [impairment_from_fm(x) for x in t1["fm_proxy"]]).all()  # rated by the probe
    rest = t1[t1["a0"] == design.strategies.index(REST)]
    assert len(rest) > 0
    assert (rest["s0_next"] == 0).all() and (rest["s1_next"] == 2).all()  # no participation, exo holds the arm
    assert (rest["old_ss_next"] == -1).all()
    # the chain: each row's state is the previous row's next state
    for a, b in zip(t1.iloc[:-1].itertuples(), t1.iloc[1:].itertuples(), strict=True):
        assert (b.s0, b.ss, b.s1) == (a.s0_next, a.ss_next, a.s1_next)
    assert t1[["r0", "rs", "r1"]].to_numpy().min() >= 0.05


def test_coverage_flags_decisions_resting_on_the_prior():
    sizes = (2, 2, 2, 2, 2)
    rows = [dict(s0=0, ss=0, s1=0, a0=0, a1=0)] * 3 + [dict(s0=1, ss=1, s1=1, a0=1, a1=1)]
    table = pd.DataFrame(rows)
    cov = coverage_report(table, sizes)
    assert cov.N0.tolist() == [[3, 0], [0, 1]]
    assert cov.Ns[0, 0].tolist() == [3, 0] and cov.Ns[1, 1].tolist() == [0, 1]
    pi0 = np.zeros((2, 2), int)
    pi1 = np.zeros((2, 2), int)
    cov = coverage_report(table, sizes, pi0, pi1)
    # patient at (s0=1, *) -> a0=0: P0 row [0, 1] unvisited; at ss=1, Ps rows (0, 0, 1) unvisited
    assert cov.decisions == 8
    assert len(cov.prior_only) == 6
    assert not any(line.startswith("patient at (S0=0; Ss=0)") for line in cov.prior_only)
    assert cov.summary()["P0"]["unvisited"] == 2


def test_bad_design_and_table_name_the_field():
    with pytest.raises(ExplorationError, match="sessions"):
        ExplorationDesign(sessions=0)
    with pytest.raises(ExplorationError, match="repeat"):
        ExplorationDesign(repeat=1.0)
    with pytest.raises(ExplorationError, match="unknown preset"):
        explore(ExplorationDesign(presets=("nobody",), sessions=1, blocks=1))
    with pytest.raises(ExplorationError, match="column 'a1'"):
        coverage_report(pd.DataFrame(dict(s0=[0], ss=[0], s1=[0], a0=[0])), (1, 1, 1, 1, 1))
    with pytest.raises(ExplorationError, match="outside"):
        coverage_report(pd.DataFrame(dict(s0=[5], ss=[0], s1=[0], a0=[0], a1=[0])), (1, 1, 1, 1, 1))


def test_rerate_reproduces_the_ratings_and_applies_new_thresholds():
    design = ExplorationDesign(
        presets=("mild",), sessions=1, blocks=5, block_duration=3.0, rest_between_blocks=0.0, seed=4
    )
    table = explore(design)
    cols = ["s0", "ss", "s1", "s0_next", "ss_next", "s1_next", "r0", "rs", "r1"]
    same = rerate(table, ClinicalAbstraction())
    pd.testing.assert_frame_equal(same[cols], table[cols])
    strict = rerate(table, ClinicalAbstraction(participation_edges=(0.98, 0.99)))
    assert (strict.loc[table["a0"] == 0, "s0_next"] <= table.loc[table["a0"] == 0, "s0_next"]).all()
    with pytest.raises(ExplorationError, match="missing columns"):
        rerate(table.drop(columns=["f_error"]), ClinicalAbstraction())


def test_warmup_starts_sessions_tired_and_rerate_keeps_that_start():
    design = ExplorationDesign(
        presets=("moderate",), sessions=2, blocks=2, block_duration=10.0, rest_between_blocks=0.0, warmup=3, seed=5
    )
    table = explore(design)
    first = table[table["block"] == 0].set_index("episode")
    _, fatigue_band = divmod(int(first.loc[0, "ss"]), 3)
    assert fatigue_band >= 1 and np.isfinite(first.loc[0, "warm_fatigue"])  # session 0 warmed up
    assert first.loc[1, "ss"] % 3 == 0 and np.isnan(first.loc[1, "warm_fatigue"])  # session 1 did not
    cols = ["s0", "ss", "s1", "s0_next", "ss_next", "s1_next"]
    pd.testing.assert_frame_equal(rerate(table, ClinicalAbstraction())[cols], table[cols])
