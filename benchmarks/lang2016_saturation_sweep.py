"""Whether the failed Lang 2016 validation is a parameter or the structure: its rows over the saturation dose.

Lang et al. 2016 found no dose-response between 3200, 6400 and 9600 repetitions in chronic stroke;
the replication on the card (``camdp replicate ... --seed 2026``) agrees on 1 of its 5 rows, the model
giving more gain to more repetitions. The within-session saturation (``recovery.saturation_dose``,
log-normal, median 50 effective repetitions, geometric SD 2) is what flattens the response in the
model. This script replicates Lang 2016 at its published arm sizes once per factor on every patient's
draw of that parameter (the same patients and noise streams at every factor: one seed), and prints
each row's simulated estimate with its 95 % range at the published n and whether the published
estimate lies in it. Factors 0.25 and 4 put the median at the edges of the card's central 95 %
(50 / 2**1.96 to 50 * 2**1.96, about 13 to 195).

It is a question asked of the model, not a fit: the card is not changed by it, and the seed is one
used for nothing else.

Usage::

    python benchmarks/lang2016_saturation_sweep.py [--factors 0.25 1 4] [--seed 3001] [--workers 2]
        [--out runs/lang2016_sweep]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from low_layer.patient.recovery.card import load_card
from sims.replication.runner import ReplicationConfig, run_replication


def main() -> None:
    """Run the sweep and print one table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--factors", type=float, nargs="+", default=[0.25, 1.0, 4.0])
    parser.add_argument("--seed", type=int, default=3001)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/lang2016_sweep"))
    args = parser.parse_args()

    rows_by_factor = {}
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for factor in args.factors:
            config = ReplicationConfig(protocols=("lang2016",), seed=args.seed,
                                       recovery_scale=(("saturation_dose", factor),))  # fmt: skip
            out = args.out / f"factor-{factor:g}"
            result = run_replication(config, out, pool, resume=(out / "manifest.json").exists(), progress=False,
                                     plots=False)  # fmt: skip
            rows_by_factor[factor] = result.report["protocols"][0]["rows"]
    wall = time.perf_counter() - start

    print(f"Lang 2016 at its published n, seed {args.seed}, saturation_dose median x factor ({wall:.0f} s wall);")
    print("each cell: simulated standardized effect [central 95 % at the published n], y/n: the published lies in it")
    labels = [r["label"].removesuffix(" (arat)") for r in rows_by_factor[args.factors[0]]]
    print(f"{'row':28s} {'published':>19s}  " + "  ".join(f"{'x' + format(f, 'g'):>22s}" for f in args.factors))
    for i, label in enumerate(labels):
        pub = rows_by_factor[args.factors[0]][i]["published"]
        cells = []
        for f in args.factors:
            r = rows_by_factor[f][i]
            lo, hi = r["simulated"]["interval_at_published_n"]
            cells.append(f"{r['simulated']['value']:+.2f} [{lo:+.2f}, {hi:+.2f}] {'y' if r['agrees'] else 'n'}")
        published = f"{pub['smd']:+.2f} [{pub['smd_ci'][0]:+.2f}, {pub['smd_ci'][1]:+.2f}]"
        print(f"{label:28s} {published:>19s}  " + "  ".join(f"{c:>22s}" for c in cells))
    for f in args.factors:
        agree = sum(bool(r["agrees"]) for r in rows_by_factor[f])
        median = f * load_card().section("recovery").get("saturation_dose").center()
        print(f"  factor {f:g} (median {median:g} effective repetitions): {agree} of {len(labels)} rows agree")


if __name__ == "__main__":
    main()
