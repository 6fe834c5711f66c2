"""Identification and false-alarm rates of `mrvalve reconcile` over seeded batches of hidden-effect cases.

Two batches:

- `synthetic` (default): the library's own effect code hides each effect
  (mrvalve/reconcile/synthetic.py). For each noise level (σ as a fraction of each signal's range) every effect of
the library is hidden once per seed at a random plausible strength
(synthetic.PLAUSIBLE) in its campaign (synthetic.HIDDEN_EFFECT_CASES), and
every null campaign (synthetic.NULL_CASES) is run with nothing hidden.

    python benchmarks/bench_reconcile.py [--seeds 1] [--noise 0.005 0.02 0.05] [--jobs 2] [--out FILE]
    python benchmarks/bench_reconcile.py --tables FILE [FILE ...]     # the tables of stored runs, combined

  Identified: the named effects are the hidden ones (or an alternative the
  report calls indistinguishable on those data). False alarm: a null case
  names any effect. Writes benchmarks/results/reconcile_rates.json.

- `--forms`: the independent batch of tests/hidden_forms.py: the
  baseline curves with each effect applied in another functional form or by
  other physics than the library's, out-of-library effects and noise-only
  controls with white, AR(1), Student-t, hum + drift, zero-error and outlier
  noise, on the campaigns real rigs give (12-point sweeps, scope-sampled
  steps, 30 s steps, a ΔP–flow file logging the measured current with ripple).

    python benchmarks/bench_reconcile.py --forms [GROUP ...] [--cases TEXT ...] [--seeds 1] [--noise 0.005]
                                         [--jobs 2] [--out FILE]
    python benchmarks/bench_reconcile.py --tables benchmarks/results/reconcile_forms*.json

  GROUP: hydraulic, steps, circuit, outside, controls (default all);
  --cases keeps the cases whose name contains any TEXT. Each case is
  classified (`classify`): identified (the named families are the hidden
  ones), partly explained, unexplained, misnamed (a confident wrong name),
  missed (nothing named: "agrees within the noise"); out-of-library cases
  are honest (unexplained or partly explained, or named only as a fair
  equivalent) or overclaimed; a control that names anything is a false alarm
  (quiet: "agrees"; noise misread: nothing named but no agreement either).
  Writes benchmarks/results/reconcile_forms.json.

- `--coverage`: how often the 95 % intervals of a named effect cover the true value. In-library cases
  (synthetic.PLAUSIBLE strengths, 12-point sweeps) and the independent generator's cases whose hidden
  parameter is a library parameter (COVERAGE_FORMS: a source resistance in its own coil ODE, sensor dead
  time and lag), each reconciled with that effect as the only candidate, so the table measures the
  intervals, not the search. Writes benchmarks/results/reconcile_coverage.json.

    python benchmarks/bench_reconcile.py --coverage [--seeds 10] [--noise 0.01] [--jobs 2]

- `--pairs`: two ΔP–flow effects hidden together. Every pair of the five ΔP–flow families' first forms
  (PAIR_EFFECTS), at random plausible strengths, on the original valve's 12-point sweeps at three currents, the
  full library as candidates, on two campaigns (PAIR_CAMPAIGNS): all sweeps in one file, whose σ (1 % of its
  range) is set by the full-current drop, and the off state in a file of its own (a low-range transducer, σ 1 %
  of the off-state range). A case is identified when both hidden families are named (or a twin its round
  reported indistinguishable) and nothing else; the same seed hides the same strengths on both campaigns.
  Writes benchmarks/results/reconcile_pairs.json.

    python benchmarks/bench_reconcile.py --pairs [--seeds 3] [--noise 0.01] [--jobs 2] [--campaigns one_file]

All print the README tables.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from mrvalve.reconcile.effects import EFFECTS
from mrvalve.reconcile.fit import INDISTINGUISHABLE, fit_model, reconcile_settings, run_reconcile
from mrvalve.reconcile.noise import observed
from mrvalve.reconcile.results import PRACTICAL_NOISE, PRACTICAL_SIGNAL
from mrvalve.reconcile.synthetic import (
    HIDDEN_EFFECT_CASES,
    NULL_CASES,
    campaign,
    case_design,
    draw_strength,
    synthesise,
)
from mrvalve.reconcile.synthetic import STATIC as STATIC_KINDS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import hidden_forms as hf  # noqa: E402  (test data: the independent generator lives with the tests)

CACHE = Path("results/reconcile/bench_tables")
OUT = Path("benchmarks/results/reconcile_rates.json")
FORMS_OUT = Path("benchmarks/results/reconcile_forms.json")
COVERAGE_OUT = Path("benchmarks/results/reconcile_coverage.json")
PAIRS_OUT = Path("benchmarks/results/reconcile_pairs.json")
PAIR_EFFECTS = ("shear_thinning", "minor_losses", "yield_stress_scale", "flow_field_loss", "friction_offset")
"""The ΔP–flow families (first forms) of the pair batch."""
COVERAGE_EFFECTS = ("minor_losses", "yield_stress_scale", "flow_field_loss", "friction_offset", "shear_thinning",
                    "source_resistance", "coil_heating", "fluid_compressibility", "chain_formation",
                    "current_sensor_dead_time", "current_sensor_lag", "pressure_sensor_dead_time",
                    "pressure_sensor_lag")
"""In-library effects of the coverage batch (the cheap ones: no field solutions, no eddy-current runs)."""
COVERAGE_FORMS = {"source_resistance_ode": ("source_resistance", {"R_s_ohm": "R_s_ohm"}),
                  "dead_time_dp": ("pressure_sensor_dead_time", {"delay_ms": "delay_ms"}),
                  "lag_dp": ("pressure_sensor_lag", {"tau_ms": "tau_ms"}),
                  "lag_current": ("current_sensor_lag", {"tau_ms": "tau_ms"})}
"""Independent-generator effects (hidden_forms.HIDDEN) → (library effect, hidden parameter → its parameter)."""


def run(which: str, kinds: tuple[str, ...], hidden_ids: tuple[str, ...], noise: float, seed: int) -> dict:
    design = case_design(which)
    rng = np.random.default_rng(seed)
    hidden = {e: draw_strength(e, rng) for e in hidden_ids}
    t0 = time.perf_counter()
    data = synthesise(design, campaign(design, kinds), hidden, noise, rng, CACHE)
    rec = run_reconcile(design, data, reconcile_settings(design), cache_dir=CACHE)
    named = list(rec.final.effects)
    twins = {a for r in rec.rounds for a in r.alternatives}
    identified = len(named) == len(hidden) and set(hidden) <= set(named) | twins
    return {"valve": which, "kinds": list(kinds), "hidden": hidden, "noise": noise, "seed": seed, "named": named,
            "identified": identified, "gap_before": rec.baseline.gap, "gap_after": rec.final.gap,
            "verdict": rec.verdict, "seconds": time.perf_counter() - t0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--noise", type=float, nargs="+", help="σ as fractions of each signal's range "
                        "(default 0.005 0.02 0.05; --forms: 0.005)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, help=f"JSON results (default {OUT}; --forms: {FORMS_OUT})")
    parser.add_argument("--tables", type=Path, nargs="+", help="print the tables of stored runs and stop")
    parser.add_argument("--forms", nargs="*", choices=list(hf.GROUPS), metavar="GROUP",
                        help=f"run the independent-form batch (groups: {', '.join(hf.GROUPS)}; default all)")
    parser.add_argument("--cases", nargs="+", metavar="TEXT", help="--forms: only cases whose name contains a TEXT")
    parser.add_argument("--coverage", action="store_true", help="the coverage batch of the 95 %% intervals")
    parser.add_argument("--pairs", action="store_true", help="the batch of two ΔP–flow effects hidden together")
    parser.add_argument("--campaigns", nargs="+", choices=list(PAIR_CAMPAIGNS), default=list(PAIR_CAMPAIGNS),
                        help="--pairs: the campaigns (default both)")
    args = parser.parse_args()
    if args.tables:
        stored = [r for f in args.tables for r in json.loads(f.read_text())["rows"]]
        if stored and "pair" in stored[0]:
            print(pairs_tables(stored))
            return
        if stored and "covered" in stored[0]:
            print(coverage_tables(stored))
            return
        if stored and "case" in stored[0]:
            forms = {(r["noise"], r["seed"], r["case"]): r for r in stored}  # a case run twice counts once
            print(forms_tables(list(forms.values())))
            return
        rows = {(r["noise"], r["seed"], r["valve"], tuple(r["hidden"])): r
                for r in stored}  # a case run twice counts once
        print(tables(list(rows.values())))
        return
    if args.coverage:
        args.noise, args.out = args.noise or [0.01], args.out or COVERAGE_OUT
        run_coverage(args)
        return
    if args.pairs:
        args.noise, args.out = args.noise or [0.01], args.out or PAIRS_OUT
        run_pairs(args)
        return
    if args.forms is not None:
        args.noise, args.out = args.noise or [0.005], args.out or FORMS_OUT
        run_forms(args)
        return
    args.noise, args.out = args.noise or [0.005, 0.02, 0.05], args.out or OUT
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
    """The README's summary (rates per noise level) and detail (effect × noise) tables. A cell: ✓ the hidden
    effect named, ≈ another form of its family, ✗ neither (the named effects in brackets)."""
    noises = sorted({r["noise"] for r in rows})
    lines = ["| noise σ (of range) | identified | its family named | false alarms | median gap after (σ) | "
             "mean time per case |", "|---|---:|---:|---:|---:|---:|"]

    def in_family(r: dict) -> bool:  # identified, or as many effects named, of the hidden ones' families
        kin = {EFFECTS[e].family_id for e in r["named"]}
        return r["identified"] or (len(r["named"]) == len(r["hidden"]) and
                                   {EFFECTS[e].family_id for e in r["hidden"]} <= kin)

    for n in noises:
        hidden = [r for r in rows if r["noise"] == n and r["hidden"]]
        null = [r for r in rows if r["noise"] == n and not r["hidden"]]
        alarms = sum(1 for r in null if r["named"])
        lines.append(f"| {n * 100:g} % | {sum(r['identified'] for r in hidden)}/{len(hidden)} | "
                     f"{sum(in_family(r) for r in hidden)}/{len(hidden)} | "
                     f"{alarms}/{len(null)} | {np.median([r['gap_after'] for r in rows if r['noise'] == n]):.2f} | "
                     f"{np.mean([r['seconds'] for r in rows if r['noise'] == n]):.0f} s |")
    lines += ["", "| hidden effect | " + " | ".join(f"{n * 100:g} %" for n in noises) + " |",
              "|---|" + "---|" * len(noises)]
    for effect in HIDDEN_EFFECT_CASES:
        cells = []
        for n in noises:
            found = [r for r in rows if r["noise"] == n and list(r["hidden"]) == [effect]]
            cells.append(" ".join("✓" if r["identified"] else
                                  f"{'≈' if in_family(r) else '✗'} ({', '.join(r['named']) or 'none'})"
                                  for r in found))
        lines.append(f"| {effect} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# --- the independent-form batch ---------------------------------------------------------------------------
OUTCOMES = ("agrees", "explained", "partly explained", "unexplained")


def outcome(rec) -> str:
    """`rec.outcome` when the library gives it, else read from the verdict and the named effects."""
    given = getattr(rec, "outcome", None)
    if given:
        return str(given)
    if not rec.final.effects:
        return "agrees" if "within the noise" in rec.verdict else "unexplained"
    return "partly explained" if rec.final.regions else "explained"


def families(rec) -> list[str]:
    """The named effect families (`rec.named_families()` when the library gives it, else the effect ids)."""
    named = getattr(rec, "named_families", None)
    return list(named()) if callable(named) else list(rec.final.effects)


def classify(case: hf.Case, result: str, named: set[str], twins: set[str]) -> str:
    """The README class of one case's result (see the module text)."""
    if case.control:
        return "false alarm" if named else ("quiet" if result == "agrees" else "noise misread")
    if result == "agrees":
        return "missed"
    if not case.in_library:
        fair = result == "explained" and named <= case.accept
        return "honest" if result in ("unexplained", "partly explained") or fair else "overclaimed"
    want = case.families
    if named and want <= named | twins | case.accept and named <= want | twins | case.accept:
        return "identified"
    return "misnamed" if result == "explained" else result


def run_case(case: hf.Case, level: float, seed: int) -> dict:
    """Generate one case's data and reconcile it; the result row of the JSON file."""
    t0 = time.perf_counter()
    design, data, hidden = hf.case_data(case, level, seed, CACHE)
    generated = time.perf_counter() - t0
    cache = hf.cache_folder(CACHE, case.campaign)
    t0 = time.perf_counter()
    rec = run_reconcile(design, data, reconcile_settings(design), cache_dir=cache)
    seconds = time.perf_counter() - t0
    named = families(rec)
    twins = {a for r in rec.rounds for a in r.alternatives}
    result = outcome(rec)
    return {"case": case.name, "group": case.group, "campaign": case.campaign, "noise_kind": case.noise,
            "noise": level, "seed": seed, "hidden": hidden, "hidden_families": sorted(case.families),
            "effects": list(rec.final.effects), "named": named, "values": rec.final.values, "outcome": result,
            "class": classify(case, result, set(named), twins), "gap_before": rec.baseline.gap,
            "gap_after": rec.final.gap, "verdict": rec.verdict, "seconds": seconds, "generate_seconds": generated}


def selected_cases(groups: list[str], texts: list[str] | None) -> list[hf.Case]:
    """The batch's cases in `groups` (all when empty) whose names contain any of `texts` (all when None)."""
    return [c for c in hf.CASES if (not groups or c.group in groups)
            and (texts is None or any(t in c.name for t in texts))]


def run_forms(args: argparse.Namespace) -> None:
    cases = selected_cases(args.forms, args.cases)
    if not cases:
        raise SystemExit("no case matches the given groups and --cases")
    runs = [(c, level, seed) for seed in range(args.seeds) for level in args.noise for c in cases]
    t0 = time.perf_counter()
    for name in dict.fromkeys(c.campaign for c in cases):  # each campaign's tables once, before the workers
        first = next(c for c in cases if c.campaign == name)
        hf.case_data(first, args.noise[0], 0, CACHE)
    for c in cases:
        if "eddy_fine" in c.hidden:
            hf.case_data(c, args.noise[0], 0, CACHE)
    print(f"tables ready in {time.perf_counter() - t0:.0f} s; {len(runs)} cases", flush=True)
    rows = Parallel(n_jobs=args.jobs, verbose=10)(delayed(run_case)(*r) for r in runs)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "wall_seconds": time.perf_counter() - t0, "jobs": args.jobs},
                              indent=1, default=float))
    print(forms_tables(rows))


CLASSES = ("identified", "partly explained", "unexplained", "misnamed", "missed", "honest", "overclaimed",
           "false alarm", "quiet", "noise misread")


def forms_tables(rows: list[dict]) -> str:
    """The README tables of the independent batch: classes per group with times, then every case."""
    present = [c for c in CLASSES if any(r["class"] == c for r in rows)]
    lines = ["| campaign group | cases | " + " | ".join(present) + " | median s | worst s |",
             "|---|---:|" + "---:|" * len(present) + "---:|---:|"]
    for group in hf.GROUPS:
        mine = [r for r in rows if r["group"] == group]
        if not mine:
            continue
        counts = " | ".join(str(sum(r["class"] == c for r in mine)) for c in present)
        seconds = [r["seconds"] for r in mine]
        lines.append(f"| {group} | {len(mine)} | {counts} | {np.median(seconds):.0f} | {max(seconds):.0f} |")
    lines += ["", "| case | noise | hidden | named | outcome | class | gap before → after (σ) | s |",
              "|---|---|---|---|---|---|---:|---:|"]
    for r in sorted(rows, key=lambda r: (list(hf.GROUPS).index(r["group"]), r["case"], r["noise"], r["seed"])):
        hidden = ", ".join(r["hidden"]) or "–"
        lines.append(f"| {r['case']} | {r['noise_kind']} {r['noise'] * 100:g} % | {hidden} | "
                     f"{', '.join(r['named']) or '–'} | {r['outcome']} | {r['class']} | "
                     f"{r['gap_before']:.2f} → {r['gap_after']:.2f} | {r['seconds']:.0f} |")
    return "\n".join(lines)


# --- the coverage batch -------------------------------------------------------------------------------------
def coverage_case(source: str, name: str, level: float, seed: int) -> list[dict]:
    """One coverage case (`source` "library" or "forms", effect `name`): a row per hidden parameter, with the
    fitted value, the 95 % interval and whether it holds the truth (None: the effect was not named)."""
    if source == "library":
        which, kinds = HIDDEN_EFFECT_CASES[name]
        design = case_design(which)
        rng = np.random.default_rng(5000 + seed)
        hidden = draw_strength(name, rng)
        data = synthesise(design, campaign(design, kinds, flows=12), {name: hidden}, level, rng, CACHE)
        effect, keys, cache = name, {k: k for k in hidden}, CACHE
    else:
        case = next(c for c in hf.CASES if c.hidden == (name,))
        design, data, drawn = hf.case_data(case, level, seed, CACHE)
        effect, keys = COVERAGE_FORMS[name]
        hidden, cache = drawn[name], hf.cache_folder(CACHE, case.campaign)
    t0 = time.process_time()
    settings = replace(reconcile_settings(design), candidates=(effect,))  # that form alone, not its family
    rec = run_reconcile(design, data, settings, cache_dir=cache)
    seconds = time.process_time() - t0
    rows = []
    for k, p in keys.items():
        key = f"{effect}.{p}"
        named = key in rec.final.intervals
        lo, hi = rec.final.intervals[key] if named else (None, None)
        rows.append({"source": source, "case": name, "effect": effect, "parameter": p, "noise": level, "seed": seed,
                     "true": hidden[k], "value": rec.final.values.get(key), "ci95": [lo, hi],
                     "covered": (lo <= hidden[k] <= hi) if named else None, "gap_after": rec.final.gap,
                     "cpu_seconds": seconds})
    return rows


def run_coverage(args: argparse.Namespace) -> None:
    runs = [("library", e, n, s) for n in args.noise for e in COVERAGE_EFFECTS for s in range(args.seeds)]
    runs += [("forms", e, n, s) for n in args.noise for e in COVERAGE_FORMS for s in range(args.seeds)]
    for source, name in dict.fromkeys((r[0], r[1]) for r in runs):  # tables once, before the workers
        coverage_case(source, name, args.noise[0], 0)
    t0 = time.perf_counter()
    rows = [r for part in Parallel(n_jobs=args.jobs, verbose=5)(delayed(coverage_case)(*r) for r in runs)
            for r in part]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "wall_seconds": time.perf_counter() - t0}, indent=1, default=float))
    print(coverage_tables(rows))


def coverage_tables(rows: list[dict]) -> str:
    """The README's coverage table: per effect parameter, cases, named, covered by the 95 % interval."""
    lines = ["| source | effect | parameter | noise | named | covered (of named) | median half-width / value |",
             "|---|---|---|---|---:|---:|---:|"]
    keys = dict.fromkeys((r["source"], r["case"], r["parameter"], r["noise"]) for r in rows)
    for source, case, parameter, noise in keys:
        mine = [r for r in rows if (r["source"], r["case"], r["parameter"], r["noise"]) == (source, case, parameter,
                                                                                           noise)]
        named = [r for r in mine if r["covered"] is not None]
        width = [abs(r["ci95"][1] - r["ci95"][0]) / 2 / abs(r["value"]) for r in named if r["value"]]
        label = case if source == "library" else f"{case} → {mine[0]['effect']}"
        lines.append(f"| {source} | {label} | {parameter} | {noise * 100:g} % | {len(named)}/{len(mine)} | "
                     f"{sum(r['covered'] for r in named)}/{len(named)} | "
                     f"{np.median(width) if width else float('nan'):.2g} |")
    named = [r for r in rows if r["covered"] is not None]
    lines.append(f"| **all** | | | | {len(named)}/{len(rows)} | {sum(r['covered'] for r in named)}/{len(named)} "
                 f"({sum(r['covered'] for r in named) / max(len(named), 1):.1%}) | |")
    return "\n".join(lines)


# --- the pair batch ------------------------------------------------------------------------------------------
PAIR_CAMPAIGNS = {"one_file": False, "off_state_apart": True}  # name: the off state in a file of its own


def pair_case(pair: tuple[str, str], level: float, seed: int, campaign_name: str = "one_file") -> dict:
    """Two ΔP–flow effects hidden together on the original valve's 12-point sweeps; the result row."""
    design = case_design(HIDDEN_EFFECT_CASES[pair[0]][0])
    rng = np.random.default_rng(7000 + 31 * seed + 7 * PAIR_EFFECTS.index(pair[0]) + PAIR_EFFECTS.index(pair[1]))
    hidden = {e: draw_strength(e, rng) for e in pair}
    sweeps = campaign(design, STATIC_KINDS, flows=12, off_state_file=PAIR_CAMPAIGNS[campaign_name])
    data = synthesise(design, sweeps, hidden, level, rng, CACHE)
    t0 = time.process_time()
    rec = run_reconcile(design, data, reconcile_settings(design), cache_dir=CACHE)
    seconds = time.process_time() - t0
    named = families(rec)
    twins = {a for r in rec.rounds for a in r.alternatives}
    both = set(pair) <= set(named) | twins and len(named) == len(pair)
    alike = [sorted({EFFECTS[e].family_id for e in m}) for m in rec.equivalents]
    truth = fit_model(design, data, pair, {f"{e}.{k}": v for e in pair for k, v in hidden[e].items()}, CACHE)
    practical = any(np.max(np.abs(t.prediction - b.prediction)) >= max(PRACTICAL_NOISE * s,
                                                                       PRACTICAL_SIGNAL * np.ptp(observed(m)))
                    for t, b, s, m in zip(truth.datasets, rec.baseline.datasets, rec.noise, data, strict=True))
    return {"pair": list(pair), "campaign": campaign_name, "noise": level, "seed": seed, "hidden": hidden,
            "named": named,
            "effects": list(rec.final.effects), "values": rec.final.values, "identified": both,
            "reported": both or sorted(pair) in alike, "equivalents": alike,
            "truth_delta_bic": rec.final.bic - truth.bic, "truth_practical": bool(practical),
            "outcome": outcome(rec), "gap_before": rec.baseline.gap,
            "gap_after": rec.final.gap, "verdict": rec.verdict, "cpu_seconds": seconds}


def run_pairs(args: argparse.Namespace) -> None:
    pairs = list(itertools.combinations(PAIR_EFFECTS, 2))
    runs = [(p, n, s, c) for c in args.campaigns for n in args.noise for p in pairs for s in range(args.seeds)]
    pair_case(pairs[0], args.noise[0], 0)  # the tables once, before the workers
    t0 = time.perf_counter()
    rows = Parallel(n_jobs=args.jobs, verbose=5)(delayed(pair_case)(*r) for r in runs)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "wall_seconds": time.perf_counter() - t0}, indent=1, default=float))
    print(pairs_tables(rows))


def pairs_tables(rows: list[dict]) -> str:
    """The README's pair table: per pair and noise, both named, the outcomes and the median CPU time."""
    lines = ["| campaign | hidden pair | noise | both named | named or reported equivalent | missed though the data "
             f"tell: the truth fits better by ΔBIC > {INDISTINGUISHABLE:g} and matters | outcomes | median gap after "
             "(σ) | median CPU s |", "|---|---|---|---:|---:|---:|---|---:|---:|"]

    def counts(mine: list[dict]) -> str:
        told = [r for r in mine if not r["reported"] and r["truth_delta_bic"] > INDISTINGUISHABLE
                and r["truth_practical"]]
        return (f"{sum(r['identified'] for r in mine)}/{len(mine)} | {sum(r['reported'] for r in mine)}/{len(mine)} | "
                f"{len(told)}")

    def key(r: dict) -> tuple:
        return r.get("campaign", "one_file"), tuple(r["pair"]), r["noise"]

    for name in dict.fromkeys(key(r)[0] for r in rows):
        for _, pair, noise in dict.fromkeys(key(r) for r in rows if key(r)[0] == name):
            mine = [r for r in rows if key(r) == (name, pair, noise)]
            outcomes = ", ".join(f"{o} {sum(r['outcome'] == o for r in mine)}" for o in
                                 dict.fromkeys(r["outcome"] for r in mine))
            lines.append(f"| {name} | {' + '.join(pair)} | {noise * 100:g} % | {counts(mine)} | "
                         f"{outcomes} | {np.median([r['gap_after'] for r in mine]):.2f} | "
                         f"{np.median([r['cpu_seconds'] for r in mine]):.0f} |")
        lines.append(f"| {name} | **all** | | {counts([r for r in rows if key(r)[0] == name])} | | | |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
