"""What reconciliation found, as a JSON-ready summary, a Markdown report and the updated config."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import yaml

from ..io.files import atomic_write_text
from .effects import EFFECTS
from .fit import PRACTICAL_NOISE, PRACTICAL_SIGNAL, TIE_SEPARATION, ModelFit, Reconciliation
from .measured import Measurement
from .noise import observed
from .records import describe
from .residuals import Gap
from .results import Candidate, Round, round_of


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _gap(g: Gap, m: Measurement) -> dict:
    """`g` in `m`'s display unit."""
    scale = m.scale
    return {"rms": _num(g.rms * scale), "max": _num(g.max_abs * scale), "unit": m.unit,
            "normalised_rms": _num(g.normalised), "runs_z": _num(g.runs_z)}


def _parameters(fit: ModelFit, effect_id: str) -> dict:
    """Value, 95 % interval and unit of each parameter of `effect_id` in `fit` (a model that holds it)."""
    out = {}
    for p in EFFECTS[effect_id].parameters:
        key = f"{effect_id}.{p.name}"
        lo, hi = fit.intervals[key]
        out[p.name] = {"value": _num(fit.values[key]), "ci95": [_num(lo), _num(hi)], "unit": p.unit}
    return out


def _chosen(r: Round) -> Candidate:
    chosen = r.named_candidate()
    assert chosen is not None, "a round that named nothing"
    return chosen


def _effects(rec: Reconciliation) -> list[dict]:
    """The named effects (those of the final model), with the round that chose each."""
    out = []
    for effect_id in rec.final.effects:
        r = round_of(rec.rounds, effect_id)
        chosen = _chosen(r)
        lead = EFFECTS[effect_id].family_id == chosen.family
        out.append({
            "id": effect_id,
            "meaning": EFFECTS[effect_id].meaning,
            "parameters": _parameters(rec.final, effect_id),
            "delta_bic": _num(chosen.delta_bic),
            "gap_before": _num(r.before.gap),
            "gap_after": _num(chosen.fit.gap),
            "indistinguishable_from": list(r.alternatives),
            "family": EFFECTS[effect_id].family_id,
            "form": EFFECTS[effect_id].form or None,
            "forms": [{"id": i, "delta_bic": _num(d)} for i, d in r.forms] if lead else [],
            "forms_tied": list(r.form_ties) if lead else [],
            "named_with": next((e for e in rec.final.effects if r.partner and e != effect_id
                                and round_of(rec.rounds, e) is r), None),
        })
    return out


def _rejected(rec: Reconciliation) -> list[dict]:
    """Effects the search chose in a round but the verdict did not name (they explain too little of the gap),
    with the parameters of their own fit."""
    out = []
    for r in rec.rounds:
        for effect_id in r.named:
            if EFFECTS[effect_id].family_id in rec.named_families():  # named, perhaps in another form
                continue
            chosen = _chosen(r)
            out.append({"id": effect_id, "meaning": EFFECTS[effect_id].meaning,
                        "parameters": _parameters(chosen.fit, effect_id), "delta_bic": _num(chosen.delta_bic),
                        "gap_before": _num(r.before.gap), "gap_after": _num(chosen.fit.gap)})
    return out


def summary(rec: Reconciliation) -> dict:
    """Everything a user or a script needs: data, baseline disagreement, named effects, before/after gaps."""
    effects = _effects(rec)
    free = {f.key: {"value": _num(rec.final.values[f.key]),
                    "ci95": [_num(v) for v in rec.final.intervals[f.key]]} for f in rec.settings.free}
    return {
        "valve": rec.valve,
        "outcome": rec.outcome,
        "verdict": rec.verdict,
        "notes": list(rec.notes),
        "stopped": rec.stopped or None,
        "seconds": _num(rec.seconds),
        "effects": effects,
        "equivalent_explanations": [list(m) for m in rec.equivalents],
        "not_named": _rejected(rec),
        "negligible": _negligible(rec),
        "free_parameters": free,
        "gap_before": _num(rec.baseline.gap),
        "gap_after": _num(rec.final.gap),
        "measurements": [
            {"file": m.label, "kind": m.kind, "what": describe(m), "noise": _num(s * m.scale),
             "unit": m.unit, "noise_assumed": n.assumed if n is not None else None, "noise_rho": _num(n.rho)
             if n is not None else None, "before": _gap(b.gap, m), "after": _gap(a.gap, m)}
            for m, s, n, b, a in zip(rec.measurements, rec.noise, rec.noise_models or [None] * len(rec.noise),
                                     rec.baseline.datasets, rec.final.datasets, strict=True)
        ],
        "regions_before": [r.describe() for r in rec.baseline.regions],
        "region_gaps": _region_gaps(rec),
        "regions_after": [r.describe() for r in rec.final.regions],
        "rounds": [
            {"candidates": [{"id": c.id, "delta_bic": _num(c.delta_bic),
                             "gap": _num(c.fit.gap) if c.fit else None,
                             "parameters": {k.split(".", 1)[1]: _num(v) for k, v in c.fit.values.items()
                                            if k.startswith(c.id + ".")} if c.fit else {},
                             "note": c.note, "off": c.off or None, "ranked": c.ranked,
                             "change_sigma": _num(c.size.sigmas) if c.size else None,
                             "change_of_signal": _num(c.size.signal) if c.size else None} for c in r.candidates],
             "pairs": [{"ids": [c.id, c.partner], "delta_bic": _num(c.delta_bic), "gap": _num(c.fit.gap),
                        "parameters": {k: _num(v) for k, v in c.fit.values.items()
                                       if k.split(".", 1)[0] in (c.id, c.partner)}} for c in r.pairs],
             "chosen": r.chosen, "partner": r.partner,
             "named": any(EFFECTS[e].family_id in rec.named_families() for e in r.named),
             "negligible": list(r.negligible)}
            for r in rec.rounds
        ],
        "not_applicable": dict(rec.skipped),
        "diagnosis": [{"measurement": f.measurement, "pattern": f.pattern, "could_be": list(f.causes),
                       "check_unit_of": f.unit_check or None, "text": f.describe()} for f in rec.findings],
        "significance_delta_bic": rec.settings.significance,
    }


def _negligible(rec: Reconciliation) -> list[dict]:
    """Candidates significant by ΔBIC but too small to matter (PRACTICAL_NOISE σ and PRACTICAL_SIGNAL of the
    signal), with their size and fitted values: a sensor zero error reads as what it is."""
    out = []
    for r in rec.rounds:
        for c in r.candidates:
            if c.id in r.negligible and c.fit is not None and c.size is not None:
                values = {k.split(".", 1)[1]: _num(v) for k, v in c.fit.values.items() if k.startswith(c.id + ".")}
                out.append({"id": c.id, "delta_bic": _num(c.delta_bic), "parameters": values,
                            "change_sigma": _num(c.size.sigmas), "change_of_signal": _num(c.size.signal),
                            "where": c.size.where})
    return out


def _region_gaps(rec: Reconciliation) -> list[dict]:
    """RMS and max |model − data| over each of the baseline's systematic regions, before and after."""
    out = []
    labels = [m.label for m in rec.measurements]
    for r in rec.baseline.regions:
        k = labels.index(r.measurement)
        m, rows = rec.measurements[k], list(r.rows)
        unit, scale = m.unit, m.scale
        y = observed(m)[rows]
        entry = {"region": r.describe(), "unit": unit}
        for name, fit in (("before", rec.baseline), ("after", rec.final)):
            res = (fit.datasets[k].prediction[rows] - y) * scale
            entry[name] = {"rms": _num(np.sqrt(np.mean(res**2))), "max": _num(np.max(np.abs(res)))}
        out.append(entry)
    return out


def reconciled_config(rec: Reconciliation, data_files: list[str]) -> dict:
    """The final model's config with a `reconciled:` record of what was fitted (values, 95 % intervals)."""
    raw = copy.deepcopy(rec.final.raw)
    info = summary(rec)
    raw["reconciled"] = {
        "data": list(data_files),
        "verdict": rec.verdict,
        "gap_before_sigma": info["gap_before"],
        "gap_after_sigma": info["gap_after"],
        "effects": [{"id": e["id"], "meaning": e["meaning"], "parameters": e["parameters"],
                     "delta_bic": e["delta_bic"]} for e in info["effects"]],
    }
    if info["free_parameters"]:
        raw["reconciled"]["free_parameters"] = info["free_parameters"]
    return raw


def write_config(raw: dict, path: str | Path) -> Path:
    """Write the config `raw` as YAML to `path`, with a header line saying where it came from."""
    text = "# written by mrvalve reconcile: the config with the named effects switched on\n"
    text += yaml.safe_dump(_plain(raw), sort_keys=False, allow_unicode=True, width=100)
    return atomic_write_text(Path(path), text)


def _plain(x):
    """numpy scalars → Python numbers, recursively (for yaml.safe_dump)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, str):
        return x.item()
    return x


def report_text(info: dict) -> str:
    """The summary as Markdown: verdict, data, disagreements, candidates, named effects, before/after table."""
    lines = [f"# Reconciliation of {info['valve']}", "", f"**Outcome:** {info['outcome']}", "",
             f"**Verdict:** {info['verdict']}", ""]
    lines += [f"- {n}" for n in info["notes"]] + ([""] if info["notes"] else [])
    if info["stopped"]:
        lines += [f"**Stopped early:** {info['stopped']}; the verdict is the best so far.", ""]
    lines += ["## Data", ""]
    lines += [f"- `{m['file']}`: {m['what']}; noise σ ≈ {m['noise']:.3g} {m['unit']}"
              + (f" ({m['noise_assumed']})" if m.get("noise_assumed") else "") for m in info["measurements"]]
    lines += ["", "## Where the baseline model disagrees", ""]
    lines += [f"- {r}" for r in info["regions_before"]] or ["- nowhere beyond the noise"]
    if info["region_gaps"]:
        lines += ["", "| region | unit | RMS before | max before | RMS after | max after |",
                  "|---|---|---:|---:|---:|---:|"]
        lines += [f"| {g['region']} | {g['unit']} | {g['before']['rms']:.4g} | {g['before']['max']:.4g} | "
                  f"{g['after']['rms']:.4g} | {g['after']['max']:.4g} |" for g in info["region_gaps"]]
    for k, r in enumerate(info["rounds"], start=1):
        lines += ["", f"## Round {k}: candidate effects (ΔBIC ≥ {info['significance_delta_bic']:g} to be named)", "",
                  "| effect | ΔBIC | gap (σ) | fitted |", "|---|---:|---:|---|"]
        for c in r["candidates"]:
            fitted = ", ".join(f"{n} = {v:.4g}" for n, v in c["parameters"].items()) or c["note"]
            fitted += f" ({c['off']})" if c["off"] else "" if c["ranked"] or not c["parameters"] else \
                " (worse than without it)"
            gap = f"{c['gap']:.2f}" if c["gap"] is not None else "–"
            dbic = f"{c['delta_bic']:.1f}" if c["delta_bic"] is not None else "–"
            mark = "" if c["id"] != r["chosen"] or r["partner"] else " **named**" if r["named"] else \
                " (best, not named)"
            lines.append(f"| {c['id']}{mark} | {dbic} | {gap} | {fitted} |")
        for c in r["pairs"]:
            fitted = ", ".join(f"{n} = {v:.4g}" for n, v in c["parameters"].items())
            chosen = r["partner"] and c["ids"] == [r["chosen"], r["partner"]]
            mark = "" if not chosen else " **named together**" if r["named"] else " (best, not named)"
            lines.append(f"| {' + '.join(c['ids'])} (jointly){mark} | {c['delta_bic']:.1f} | {c['gap']:.2f} | "
                         f"{fitted} |")
    if info["effects"]:
        lines += ["", "## Named effects", ""]
        for e in info["effects"]:
            params = "; ".join(f"{n} = {p['value']:.4g} {p['unit']} (95 % CI {p['ci95'][0]:.4g}…{p['ci95'][1]:.4g})"
                               for n, p in e["parameters"].items())
            alt = f" Indistinguishable on these data from: {', '.join(e['indistinguishable_from'])}." \
                if e["indistinguishable_from"] else ""
            forms = ""
            if e["forms"]:
                others = ", ".join(f"{f['id']} {f['delta_bic']:.1f}" for f in e["forms"] if f["id"] != e["id"])
                forms = f" Form: {e['form'] or e['id']} (ΔBIC of the family's other forms: {others})."
                if e.get("forms_tied"):
                    forms += (f" These data cannot tell it from {', '.join(e['forms_tied'])} (their fitted "
                              f"curves lie within {TIE_SEPARATION:.2f} σ of it over all points).")
            together = f" Fitted together with {e['named_with']}: neither alone explains the data." \
                if e.get("named_with") else ""
            lines.append(f"- **{e['id']}** — {e['meaning']}: {params}. ΔBIC {e['delta_bic']:.1f}; gap "
                         f"{e['gap_before']:.2f} σ → {e['gap_after']:.2f} σ.{forms}{alt}{together}")
    if info["not_named"]:
        lines += ["", "## Best candidates not named (they explain too little of the gap)", ""]
        for e in info["not_named"]:
            params = "; ".join(f"{n} = {p['value']:.4g} {p['unit']}" for n, p in e["parameters"].items())
            lines.append(f"- {e['id']} — {e['meaning']}: {params}. ΔBIC {e['delta_bic']:.1f}; gap "
                         f"{e['gap_before']:.2f} σ → {e['gap_after']:.2f} σ; not in the reconciled config")
    if info["negligible"]:
        lines += ["", f"## Significant but negligible (moves no prediction by {PRACTICAL_NOISE:g} σ and "
                      f"{PRACTICAL_SIGNAL:.0%} of the signal)", ""]
        for g in info["negligible"]:
            values = ", ".join(f"{k} = {v:.3g}" for k, v in g["parameters"].items())
            lines.append(f"- {g['id']} ({values}): ΔBIC {g['delta_bic']:.1f}, but it changes the prediction by at "
                         f"most {g['change_sigma']:.2g} σ ({g['change_of_signal']:.2%} of the signal, in "
                         f"`{g['where']}`): not named")
    if info["free_parameters"]:
        lines += ["", "## Free baseline parameters (reconcile.free)", ""]
        lines += [f"- `{key}` = {p['value']:.4g} (95 % CI {p['ci95'][0]:.4g}…{p['ci95'][1]:.4g})"
                  for key, p in info["free_parameters"].items()]
    lines += ["", "## Gap before and after", "", "| data | unit | RMS before | max before | RMS after | max after "
              "| RMS/σ before | RMS/σ after |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for m in info["measurements"]:
        b, a = m["before"], m["after"]
        lines.append(f"| {m['file']} | {b['unit']} | {b['rms']:.4g} | {b['max']:.4g} | {a['rms']:.4g} | "
                     f"{a['max']:.4g} | {b['normalised_rms']:.2f} | {a['normalised_rms']:.2f} |")
    lines.append(f"| **all** | | | | | | {info['gap_before']:.2f} | {info['gap_after']:.2f} |")
    if info["diagnosis"]:
        lines += ["", "## What the residual looks like", ""] + [f"- {f['text']}" for f in info["diagnosis"]]
    if info["regions_after"]:
        lines += ["", "## Still systematic after reconciliation", ""] + [f"- {r}" for r in info["regions_after"]]
    if info["not_applicable"]:
        lines += ["", "## Not tried", ""] + [f"- {k}: {v}" for k, v in info["not_applicable"].items()]
    return "\n".join(lines) + "\n"
