"""Measure the simulator's causal structure: which block quantities depend on which agent and on severity.

Runs balanced exploration sessions (:mod:`sims.exploration`; or reads a table it saved) and prints:

1. the fatigue each **active** block adds (``MF`` at the end minus at the start), by controller and
   by preset, with a permutation test (stratified by preset) and Kruskal-Wallis;
2. the next performance rating of the **old** abstraction by preset within each ``(rating, action)``
   stratum (is severity a hidden state?);
3. the targeted conditional-independence tests of :mod:`high_layer.estimation.independence` on the
   old abstraction (``sims.abstraction``) and on the clinical one (``sims.clinical``), every factor
   against every candidate parent and the hidden preset, with the effect size detectable at 80 %
   power at the data size used; on the first ``--subset`` rows too (the old default spec was
   estimated from 216 transitions).

Run (the old episode regime: 20 s blocks, no rest between blocks; the trial regime is
``--block-duration 10 --rest 60``)::

    python benchmarks/causal_structure.py --sessions 12 --block-duration 20 --rest 0 --workers 2
    python benchmarks/causal_structure.py --table /tmp/old_regime.parquet      # reuse a saved table
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import kruskal

from high_layer.estimation.independence import factor_tests
from high_layer.estimation.permutation import permutation_test, stratified_mean_test
from sims.clinical import ClinicalAbstraction
from sims.exploration import EXPLORATION_SEED, ExplorationDesign, explore, rerate

CONTROLLERS = ("transparent", "assist_as_needed", "passive_tracking", "resistive")
FACTOR_COLUMNS = ("s0", "ss", "s1", "s0_next", "ss_next", "s1_next")


def old_table(t: pd.DataFrame) -> pd.DataFrame:
    """The exploration rows as transitions of the old abstraction (with the preset as a column)."""
    t = t[t["old_ss_next"] >= 0]  # the old abstraction cannot rate a supported rest
    cols = {k: t[f"old_{k}"] for k in FACTOR_COLUMNS}
    return pd.DataFrame({**cols, "a0": t["a0"], "a1": t["a1"], "preset": t["preset"]}).reset_index(drop=True)


def print_tests(title: str, table: pd.DataFrame, rows: np.ndarray | None = None) -> None:
    """Print the targeted tests of every factor against every candidate parent and the preset."""
    tests = factor_tests(table, extra_parents=("preset",), rows=rows, seed=1)
    print(f"\n{title} (family-wise 0.05, Bonferroni over {len(tests)} tests, level {tests[0].level:.4f})")
    print("factor parent   n     G      df  p_asym    p_perm  w_obs  w_80%  power(w=0.3)  verdict")
    for x in tests:
        verdict = "DEPENDS" if x.violated else "-"
        print(
            f"{x.factor:6s} {x.parent:7s} {x.n:4d} {x.statistic:7.1f} {x.df:4d}  {x.p_asymptotic:8.2g}  "
            f"{x.p_permutation:.4f}  {x.effect:.2f}   {x.detectable:.2f}   {x.power_medium:.2f}          {verdict}"
        )


def main() -> None:
    """Run or load the exploration table and print the measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", type=Path, default=None, help="read this saved exploration table instead")
    parser.add_argument("--save", type=Path, default=None, help="write the exploration table here (.parquet)")
    parser.add_argument("--sessions", type=int, default=12, help="sessions per preset and seed (default 12)")
    parser.add_argument("--blocks", type=int, default=12)
    parser.add_argument("--block-duration", type=float, default=20.0)
    parser.add_argument("--rest", type=float, default=0.0, help="supported rest between blocks, s")
    parser.add_argument(
        "--seeds",
        type=str,
        default=f"{EXPLORATION_SEED + 1},{EXPLORATION_SEED + 3}",
        help="comma-separated design seeds",
    )
    parser.add_argument(
        "--strategies", type=str, default="active,passive", help="patient actions (default active,passive)"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--subset", type=int, default=216, help="also test the first N rows (default 216)")
    args = parser.parse_args()
    if args.table is not None:
        tables = [pd.read_parquet(p) for p in str(args.table).split(",")]
        t = pd.concat(tables, ignore_index=True)
        print(f"read {len(t)} blocks from {args.table}")
    else:
        start = time.perf_counter()
        runs = []
        for i, seed in enumerate(int(x) for x in args.seeds.split(",")):
            design = ExplorationDesign(
                sessions=args.sessions,
                blocks=args.blocks,
                block_duration=args.block_duration,
                rest_between_blocks=args.rest,
                strategies=tuple(args.strategies.split(",")),
                seed=seed,
                first_episode=1000 * i,
            )
            runs.append(explore(design, workers=args.workers))
        t = pd.concat(runs, ignore_index=True)
        print(f"{len(t)} blocks in {time.perf_counter() - start:.0f} s (seeds {args.seeds})")
        if args.save is not None:
            t.to_parquet(args.save)
    t = t.assign(gain=t["f_fatigue"] - t["fatigue_before"], controller=np.asarray(CONTROLLERS)[t["a1"]])
    act = t[t["a0"] == 0]
    print("\n1. Fatigue added per active block (MF end - start), by controller")
    print(act.groupby("controller")["gain"].agg(["mean", "std", "count"]).round(4).to_string())
    print(act.pivot_table(index="preset", columns="controller", values="gain", aggfunc="mean").round(4).to_string())
    H, p_kw = kruskal(*[g["gain"].to_numpy() for _, g in act.groupby("controller")])
    _, p_perm, _ = stratified_mean_test(act["gain"], act["a1"], act["preset"], n_permutations=9999, seed=2)
    print(f"Kruskal-Wallis H = {H:.1f}, p = {p_kw:.2g}; permutation within presets p = {p_perm:.4f} (9999 perms)")

    print("\n2. Next old performance rating by preset within (rating, action) strata")
    old = old_table(t)
    z = (old["ss"] * 2 + old["a0"]) * 4 + old["a1"]
    G, df, p_asym, p_perm = permutation_test(old["ss_next"], old["preset"], z, n_permutations=9999, seed=3)
    print(f"G = {G:.1f}, df = {df}, p_asym = {p_asym:.2g}, p_perm = {p_perm:.4f}")

    print_tests("3a. Old abstraction, all blocks", old)
    print_tests("3b. Old abstraction, active blocks only", old, rows=(old["a0"] == 0).to_numpy())
    if args.subset and args.subset < len(old):
        print_tests(f"3c. Old abstraction, first {args.subset} blocks", old.iloc[: args.subset])
    clin = rerate(t, ClinicalAbstraction())[[*FACTOR_COLUMNS, "a0", "a1", "preset"]]  # today's thresholds
    print_tests("4a. Clinical abstraction, all blocks", clin)
    print_tests("4b. Clinical abstraction, active blocks only", clin, rows=(clin["a0"] == 0).to_numpy())


if __name__ == "__main__":
    main()
