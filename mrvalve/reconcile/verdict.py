"""The outcome of a reconciliation: what the named effects explain, what they leave, and how to say it.

After the search, the final model's residuals are tested again (the
systematic-region analysis of residuals.py, |z| > 4 with the noise's
effective sample size):

* **agrees** — nothing was named and the baseline is within the noise: no
  systematic region of practical size, and a gap above AT_NOISE only without a
  shape (random residual signs: the noise is larger or more correlated than
  its estimate, common on short sweeps);
* **unexplained** — no candidate brings the gap down to the noise: nothing
  was named, or the named effects remove less than EXPLAINED_SHARE of the
  excess misfit (gap² − 1). The best of a bad lot is then reported as tried,
  never named as found, and the final model stays the baseline;
* **partly explained** — effects were named but systematic regions remain,
  a measurement that the named effects cannot change (a coil current under
  a fluid effect) stays off, or the overall gap stays above AT_NOISE σ with
  residual signs that run in long stretches (runs test z < RUNS_Z: a shape;
  a gap above the noise with random signs is an underestimated σ, common on
  short sweeps): the notes say where, how large, which way;
* **explained** — effects were named and nothing systematic is left.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .effects import EFFECTS
from .measured import Measurement
from .noise import observed
from .records import describe
from .residuals import Region
from .results import AT_NOISE, PRACTICAL_NOISE, PRACTICAL_SIGNAL, ModelFit, Round, round_of

EXPLAINED_SHARE = 0.5  # of the excess misfit gap² − 1 that named effects must remove
SHOWN_REGIONS = 3  # regions quoted per note
RUNS_Z = -2.5  # runs-test z below which a measurement's residual signs cluster (a shape, not noise)


def explained_share(before: ModelFit, after: ModelFit, which: Sequence[int] | None = None) -> float:
    """Fraction of the excess misfit gap² − 1 of `before` that `after` removes over the measurements `which`
    (default all); 1 when `before` is at the noise there."""
    which = range(len(before.datasets)) if which is None else which
    g_before, g_after = _gap2(before, which), _gap2(after, which)
    excess = g_before - 1.0
    return 1.0 if excess <= 0.0 else (g_before - g_after) / excess


def _gap2(fit: ModelFit, which: Sequence[int]) -> float:
    n = sum(fit.datasets[k].gap.n for k in which)
    return sum(fit.datasets[k].gap.n * fit.datasets[k].gap.normalised**2 for k in which) / max(n, 1)


def mattering(fit: ModelFit, measurements: Sequence[Measurement]) -> tuple[tuple[Region, ...], ...]:
    """Per measurement, the systematic regions of `fit` that matter: their mean residual is at least
    PRACTICAL_NOISE σ and PRACTICAL_SIGNAL of the signal's range (the size a named effect must reach). Smaller
    ones are real but negligible, like a sensor zero error of a fraction of σ."""
    out = []
    for m, d in zip(measurements, fit.datasets, strict=True):
        y = observed(m)
        span = float(np.ptp(y)) or float(np.max(np.abs(y))) or 1.0
        keep = []
        for r in d.regions:
            mean = abs(float(np.mean(d.prediction[list(r.rows)] - y[list(r.rows)])))
            if mean >= PRACTICAL_NOISE * d.gap.noise and mean >= PRACTICAL_SIGNAL * span:
                keep.append(r)
        out.append(tuple(keep))
    return tuple(out)


def judge(baseline: ModelFit, final: ModelFit, rounds: Sequence[Round], measurements: Sequence[Measurement],
          stopped: str = "") -> tuple[str, str, tuple[str, ...], ModelFit]:
    """(outcome, verdict sentence, notes, final model) of a search that ended at `final`."""
    prefix = f"{stopped}; " if stopped else ""
    if not final.effects:
        if not any(mattering(baseline, measurements)) and not (baseline.gap > AT_NOISE and _shaped(baseline)):
            small = f"; {len(baseline.regions)} small systematic deviations (below {PRACTICAL_NOISE:g} σ or " \
                    f"{PRACTICAL_SIGNAL:.0%} of the signal)" if baseline.regions else ""
            above = ("; the scatter exceeds the estimated σ but has no shape: the noise is larger or more "
                     "correlated than its estimate") if baseline.gap > AT_NOISE else ""
            return "agrees", (f"{prefix}the model agrees with the data within the noise (gap {baseline.gap:.2f} σ"
                              f"{small}{above}): no effect is missing"), (), baseline
        return "unexplained", prefix + _unexplained(baseline, rounds), _left(baseline, (), measurements), baseline
    touched = set().union(*(EFFECTS[e].touches for e in final.effects))
    share = explained_share(baseline, final, [k for k, m in enumerate(measurements) if m.kind in touched])
    if share < EXPLAINED_SHARE:
        tried = ", ".join(final.effects)
        text = (f"{prefix}unexplained: no candidate brings the gap down to the noise; the best, {tried}, takes it "
                f"only from {baseline.gap:.2f} σ to {final.gap:.2f} σ ({share:.0%} of the excess) and is not "
                "named as found")
        return "unexplained", text, _left(baseline, (), measurements), baseline
    named = _named(rounds, final)
    notes = _left(final, final.effects, measurements)
    shaped = _shaped(final)
    if final.gap > AT_NOISE and shaped:
        notes += (f"the gap stays at {final.gap:.2f} σ, above the noise ({AT_NOISE:g} σ), and the residual signs of "
                  f"{', '.join(shaped)} run in long stretches: a shape the named effects do not follow is spread "
                  "over the data (see the smoothed residuals in the plots)",)
    text = f"missing: {named}; the gap shrank from {baseline.gap:.2f} σ to {final.gap:.2f} σ"
    if notes:
        left = sum(len(r) for r in mattering(final, measurements))
        return "partly explained", f"{prefix}partly explained: {text}; {left} systematic regions remain (see the " \
                                   "notes)", notes, final
    return "explained", f"{prefix}{text}", (), final


def _shaped(fit: ModelFit) -> list[str]:
    """The measurements whose residual is above the noise (AT_NOISE, or what σ's uncertainty lets noise reach:
    `Gap.spread`) with signs that run in long stretches (a shape)."""
    return [d.label for d in fit.datasets if d.gap.normalised > max(AT_NOISE, d.gap.spread)
            and d.gap.runs_z < RUNS_Z]


def _unexplained(baseline: ModelFit, rounds: Sequence[Round]) -> str:
    text = (f"unexplained: no effect in the library explains the gap (gap {baseline.gap:.2f} σ, "
            f"{len(baseline.regions)} systematic regions)")
    tried = [c for r in rounds[:1] for c in r.candidates if c.fit is not None]
    ranked = [c for c in tried if c.ranked]
    if ranked:
        best = ranked[0]
        text += f"; the best candidate, {best.id}, reaches {best.fit.gap:.2f} σ (ΔBIC {best.delta_bic:.1f})"
    elif tried:
        text += (f"; none of the {len(tried)} candidates improves on the baseline: each is worse by BIC or stuck "
                 "at the bound of its range where it changes nothing")
    return text


def _named(rounds: Sequence[Round], final: ModelFit) -> str:
    """The final model's effects as the verdict names them: each with its form, its ties and the other families
    indistinguishable from it in the round that named its family, and the partner it was fitted together with."""
    out = []
    for effect_id in final.effects:
        family = EFFECTS[effect_id].family_id
        r = round_of(rounds, effect_id)
        lead = r.chosen is not None and EFFECTS[r.chosen].family_id == family
        form = f" ({EFFECTS[effect_id].form} form)" if lead and r.forms and EFFECTS[effect_id].form else ""
        if lead and r.form_ties and EFFECTS[effect_id].form and effect_id == r.chosen:
            ties = ", ".join(EFFECTS[t].form or t for t in r.form_ties)
            form = f" ({EFFECTS[effect_id].form} form; these data cannot tell it from the {ties} form)"
        alt = f" (indistinguishable here from {', '.join(r.alternatives)})" if lead and r.alternatives else ""
        partner = [e for e in final.effects if r.partner and e != effect_id and round_of(rounds, e) is r]
        if partner and not lead:
            continue  # named with its partner, below or above
        together = f" and {partner[0]}, fitted together (neither explains the data alone)" if partner else ""
        out.append(f"{effect_id}{form}{alt}{together}")
    return ", ".join(out)


def _left(fit: ModelFit, effects: Sequence[str], measurements: Sequence[Measurement]) -> tuple[str, ...]:
    """One note per measurement that stays systematically off under `fit`, saying whether `effects` could
    change it at all."""
    touched = set().union(*(EFFECTS[e].touches for e in effects)) if effects else set()
    notes = []
    for m, regions in zip(measurements, mattering(fit, measurements), strict=True):
        if not regions:
            continue
        where = "; ".join(r.describe() for r in _largest(regions))
        if effects and m.kind not in touched:
            notes.append(f"{', '.join(effects)} cannot change {m.label} ({describe(m)}), which stays off: {where}")
        else:
            notes.append(f"still systematic: {where}")
    return tuple(notes)


def _largest(regions: Sequence[Region]) -> list[Region]:
    return sorted(regions, key=lambda r: -abs(r.z))[:SHOWN_REGIONS]
