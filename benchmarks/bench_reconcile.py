"""Identification and false-alarm rates of `mrvalve reconcile` over a seeded batch of hidden-effect cases.

For each noise level (σ as a fraction of each signal's range) every effect of
the library is hidden once per seed at a random plausible strength
(synthetic.PLAUSIBLE) in its campaign (synthetic.HIDDEN_EFFECT_CASES), and
every null campaign (synthetic.NULL_CASES) is run with nothing hidden.

    python benchmarks/bench_reconcile.py [--seeds 1] [--noise 0.005 0.02 0.05] [--jobs 2] [--out FILE]
    python benchmarks/bench_reconcile.py --tables FILE [FILE ...]     # the tables of stored runs, combined

Identified: the named effects are the hidden ones (or an alternative the
report calls indistinguishable on those data). False alarm: a null case names
any effect. Writes benchmarks/results/reconcile_rates.json and prints the
README tables.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from mrvalve import reconcile
from mrvalve.reconcile.fit import reconcile_settings
from mrvalve.reconcile.synthetic import (
    HIDDEN_EFFECT_CASES,
    NULL_CASES,
    campaign,
    case_design,
    draw_strength,
    synthesise,
)

CACHE = Path("results/reconcile/bench_tables")
OUT = Path("benchmarks/results/reconcile_rates.json")


def run(which: str, kinds: tuple[str, ...], hidden_ids: tuple[str, ...], noise: float, seed: int) -> dict:
    design = case_design(which)
    rng = np.random.default_rng(seed)
    hidden = {e: draw_strength(e, rng) for e in hidden_ids}
    t0 = time.perf_counter()
    data = synthesise(design, campaign(design, kinds), hidden, noise, rng, CACHE)
    rec = reconcile(design, data, reconcile_settings(design), cache_dir=CACHE)
    named = list(rec.final.effects)
    twins = {a for r in rec.rounds for a in r.alternatives}
    identified = len(named) == len(hidden) and set(hidden) <= set(named) | twins
    return {"valve": which, "kinds": list(kinds), "hidden": hidden, "noise": noise, "seed": seed, "named": named,
            "identified": identified, "gap_before": rec.baseline.gap, "gap_after": rec.final.gap,
            "verdict": rec.verdict, "seconds": time.perf_counter() - t0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--noise", type=float, nargs="+", default=[0.005, 0.02, 0.05])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--tables", type=Path, nargs="+", help="print the tables of stored runs and stop")
    args = parser.parse_args()
    if args.tables:
        rows = {(r["noise"], r["seed"], r["valve"], tuple(r["hidden"])): r
                for f in args.tables for r in json.loads(f.read_text())["rows"]}  # a case run twice counts once
        print(tables(list(rows.values())))
        return
    cases = []
    for noise in args.noise:
        for seed in range(args.seeds):
            cases += [(w, k, (e,), noise, 100 * seed + i) for i, (e, (w, k)) in enumerate(HIDDEN_EFFECT_CASES.items())]
            cases += [(w, k, (), noise, 1000 + 100 * seed + i) for i, (w, k) in enumerate(NULL_CASES)]
    t0 = time.perf_counter()
    rows = Parallel(n_jobs=args.jobs, verbose=5)(delayed(run)(*c) for c in cases)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "wall_seconds": time.perf_counter() - t0}, indent=1,
                                   default=float))
    print(tables(rows))


def tables(rows: list[dict]) -> str:
    """The README's summary (rates per noise level) and detail (effect × noise) tables."""
    noises = sorted({r["noise"] for r in rows})
    lines = ["| noise σ (of range) | identified | false alarms | median gap after (σ) | mean time per case |",
             "|---|---:|---:|---:|---:|"]
    for n in noises:
        hidden = [r for r in rows if r["noise"] == n and r["hidden"]]
        null = [r for r in rows if r["noise"] == n and not r["hidden"]]
        alarms = sum(1 for r in null if r["named"])
        lines.append(f"| {n * 100:g} % | {sum(r['identified'] for r in hidden)}/{len(hidden)} | "
                     f"{alarms}/{len(null)} | {np.median([r['gap_after'] for r in rows if r['noise'] == n]):.2f} | "
                     f"{np.mean([r['seconds'] for r in rows if r['noise'] == n]):.0f} s |")
    lines += ["", "| hidden effect | " + " | ".join(f"{n * 100:g} %" for n in noises) + " |",
              "|---|" + "---|" * len(noises)]
    for effect in HIDDEN_EFFECT_CASES:
        cells = []
        for n in noises:
            found = [r for r in rows if r["noise"] == n and list(r["hidden"]) == [effect]]
            cells.append(" ".join("✓" if r["identified"] else f"✗ ({', '.join(r['named']) or 'none'})"
                                  for r in found))
        lines.append(f"| {effect} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
