"""Model selection beyond one effect at a time: joint screening of pairs (whose changes cancel, so neither alone
explains the data), backward elimination of named effects the later ones made unnecessary, and the other
explanations the data cannot tell from the named ones.

Two effects whose changes partly cancel (shear thinning lowers the off-state
drop at high flow, minor losses raise it) each fit poorly alone: one sticks
at its zero bound, the other takes a compromise value, and the greedy search
names neither or the wrong one. After a round's single candidates, unless
the best of them brings the model within the noise, this module screens
pairs jointly (the pair's own significance test guards against false alarms:
under white noise a pair of two one-parameter effects reaches ΔBIC 10 by
chance with p ≈ 2e-4):

1. One form per family (the best ranked form, else the library's first) of
   every cheap candidate (no field solutions, no eddy-current runs).
2. A linear pre-screen: each form's whitened changes from the current model,
   at its screened fit (when that switched it on) and at the middle and the
   quarters of its range (so a form whose shape moves with its parameters,
   a shear thinning's onset and index, brings each shape). A pair is worth a
   joint fit when the residual's best combination of the two forms' changes
   beats that of either form alone by PAIR_PRESCREEN in χ². The combination's
   weights lie in [0, 1]: a form reaches no further than its own probes, so
   two near-parallel changes (a yield-stress scale and a pressure-sensor gain)
   cannot cancel to a third shape with weights of ±50 that no fit reaches.
   The best MAX_PAIR_FITS pairs, and the best single's best partners, are
   fitted.
3. A pair is named together when it beats each member alone and the best
   single candidate by the significance in BIC, and moves the prediction by a
   practical amount: each is needed, given the other.

Pairs are where different physics look alike: shear thinning with minor
losses and a field loss with flow (with or without minor losses) can fit a
short sweep equally well. `equivalents` lists every fitted model of other
families whose curves lie within the tie separation of the final model's, so
the report says what these data cannot tell apart.

Greedy naming can also leave an early effect that a later one made
unnecessary (a field loss pinned at its switched-off bound once shear
thinning is in): `pruned` drops, one at a time, a named effect that no
longer lowers the BIC by the significance given the others. Before that,
`reformed` chooses each named family's form again in the complete model.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Protocol

import numpy as np
from scipy.optimize import least_squares

from ..base.errors import MrvalveError
from .effects import EFFECTS, FAMILIES
from .noise import HUBER
from .residuals import robust_residuals
from .results import Candidate, ModelFit, OverBudgetError, Round, Size

MAX_PAIR_FITS = 4  # pairs fitted jointly per round, by their linear pre-screen score …
BEST_PARTNERS = 2  # … and the best single candidate's best partners
PAIR_PRESCREEN = 10.0  # χ² (the fit's Huber loss) a pair's changes together must remove beyond its better member's
PROBES = (0.5, 0.25, 0.75)  # where on their fitting ranges a candidate's changes are probed


class SearchFitter(Protocol):
    """What model selection needs of the search's fitter (`fit._Fitter`)."""

    data: list[np.ndarray]
    sigma: list[float]

    def over(self) -> bool: ...
    def expensive(self, effects: tuple[str, ...]) -> bool: ...
    def reference_for(self, current: ModelFit, effect_id: str) -> ModelFit | None: ...
    def touched(self, effects: tuple[str, ...]) -> list[int]: ...
    def predict(self, effects: tuple[str, ...], values: dict[str, float],
                which: Sequence[int]) -> dict[int, np.ndarray]: ...
    def fit(self, effects: tuple[str, ...], start: dict[str, float] | None = None,
            held: frozenset[str] = frozenset(), local: bool = False) -> ModelFit: ...
    def size(self, current: ModelFit, fit: ModelFit) -> Size: ...
    def separation(self, a: ModelFit, b: ModelFit) -> float: ...


def with_pairs(fitter: SearchFitter, round_: Round, significance: float, room: int) -> Round:
    """`round_`, or a round that names two effects together (`Round.partner`) when a joint fit of a pair beats
    every single candidate and each member alone by `significance` (ΔBIC); `room`: effects the model may still
    take. The tried pairs are recorded in `Round.pairs`."""
    current = round_.before
    best = round_.named_candidate()
    if room < 2 or (best is not None and best.fit.at_noise):
        return round_
    representatives = _representatives(fitter, current, round_.candidates)
    try:
        tried = [_joint(fitter, current, a, b) for a, b in _prescreened(fitter, current, representatives, best)]
    except OverBudgetError:
        return round_
    tried = sorted((p for p in tried if p is not None), key=lambda p: -p.delta_bic)
    singles = {c.id: c for c in round_.candidates}
    floor = -math.inf if best is None else best.delta_bic
    for pair in tried:
        alone = max(current.bic - singles[m].fit.bic for m in (pair.id, pair.partner))  # each needed
        if (pair.ranked and pair.size.practical and pair.delta_bic >= floor + significance
                and pair.delta_bic >= alone + significance and pair.delta_bic >= significance):
            return replace(round_, chosen=pair.id, partner=pair.partner, pairs=tuple(tried), alternatives=(),
                           forms=(), form_ties=())
    return replace(round_, pairs=tuple(tried))


def _representatives(fitter: SearchFitter, current: ModelFit, candidates: Sequence[Candidate]) -> list[Candidate]:
    """One fitted candidate per family of the cheap ones: the best ranked form, else the family's first form."""
    out: dict[str, Candidate] = {}
    for c in candidates:  # best first
        cheap = fitter.reference_for(current, c.id) is None and not fitter.expensive(current.effects + (c.id,))
        if c.fit is None or not cheap:
            continue
        held = out.get(c.family)
        if held is None or (not held.ranked and not c.ranked and FAMILIES[c.family].index(c.id)
                            < FAMILIES[c.family].index(held.id)):
            out[c.family] = c
    return list(out.values())


def _prescreened(fitter: SearchFitter, current: ModelFit, reps: Sequence[Candidate],
                 best: Candidate | None) -> list[tuple[Candidate, Candidate]]:
    """The pairs worth a joint fit (see the module text), best score first."""
    residual = np.concatenate([(y - d.prediction) / s for y, d, s in
                               zip(fitter.data, current.datasets, fitter.sigma, strict=True)])
    change = {c.id: _changes(fitter, current, c) for c in reps}
    gain = {c.id: _reached(change[c.id], residual) for c in reps}
    scored = []
    for a, b in itertools.combinations(reps, 2):
        joint = _reached(np.column_stack([change[a.id], change[b.id]]), residual)
        score = joint - max(gain[a.id], gain[b.id])
        if score >= PAIR_PRESCREEN:
            scored.append((score, a, b))
    scored.sort(key=lambda s: -s[0])
    chosen = [(a, b) for _, a, b in scored[:MAX_PAIR_FITS]]
    if best is not None:
        chosen += [(a, b) for _, a, b in scored if best.id in (a.id, b.id)][:BEST_PARTNERS]
    unique = {(a.id, b.id): (a, b) for a, b in chosen}
    return list(unique.values())


def _changes(fitter: SearchFitter, current: ModelFit, c: Candidate) -> np.ndarray:
    """The whitened changes of every prediction from `current` that candidate `c` makes, one column each: at its
    screened fit when that switched it on, and at the middle and the quarters of its range (an offset's middle
    changes nothing; a shear thinning's change has another shape at each)."""
    probes = [_moved(fitter, current, c.id, {**current.values, **EFFECTS[c.id].at(u)}) for u in PROBES]
    if c.ranked:
        probes.insert(0, _moved(fitter, current, c.id, c.fit.values))
    return np.column_stack(probes)


def _moved(fitter: SearchFitter, current: ModelFit, effect_id: str, values: dict[str, float]) -> np.ndarray:
    effects = current.effects + (effect_id,)
    touched = set(fitter.touched(effects))
    try:
        moved = fitter.predict(effects, values, sorted(touched))
    except MrvalveError:
        moved = {}
    parts = []
    for k, (d, s) in enumerate(zip(current.datasets, fitter.sigma, strict=True)):
        parts.append((moved[k] - d.prediction) / s if k in moved else np.zeros(len(d.prediction)))
    return np.concatenate(parts)


def _reached(columns: np.ndarray, residual: np.ndarray) -> float:
    """How much of the residual's misfit (the fit's Huber loss, χ² units) a combination of `columns`, each
    weighted within [0, 1], removes."""
    if not np.any(columns):
        return 0.0
    start = np.full(columns.shape[1], 0.5)  # convex: any start inside; on a bound the solver hardly leaves it
    best = least_squares(lambda w: columns @ w - residual, start, jac=lambda w: columns, bounds=(0.0, 1.0),
                         loss="huber", f_scale=HUBER)
    return float(np.sum(robust_residuals(residual) ** 2)) - 2.0 * float(best.cost)  # both: twice the loss


def _joint(fitter: SearchFitter, current: ModelFit, a: Candidate, b: Candidate) -> Candidate | None:
    """The current model plus `a` and `b`, their parameters fitted together from their screened values (or the
    middles of their ranges), the named ones held, then all refitted; the better-ranked member leads."""
    if fitter.over():
        raise OverBudgetError
    lead, partner = (a, b) if a.delta_bic >= b.delta_bic else (b, a)
    effects = current.effects + (lead.id, partner.id)
    start = {**current.values}
    for c in (lead, partner):
        start.update({k: v for k, v in c.fit.values.items() if k.startswith(c.id + ".")} if c.ranked
                     else EFFECTS[c.id].at(0.5))
    held = frozenset(current.values)
    try:
        fit = fitter.fit(effects, start, held=held)
        if held:
            joint = fitter.fit(effects, fit.values, local=True)
            fit = joint if joint.bic < fit.bic else replace(fit, intervals={**fit.intervals, **current.intervals})
    except MrvalveError:
        return None
    return Candidate(lead.id, fit, current.bic - fit.bic, f"fitted jointly with {partner.id}",
                     size=fitter.size(current, fit), partner=partner.id)


def equivalents(fitter: SearchFitter, final: ModelFit, rounds: Sequence[Round],
                separation: float) -> tuple[tuple[str, ...], ...]:
    """Other explanations these data cannot tell from `final`: every model the search fitted (single candidates
    and pairs, of every round) whose families are another set (not the named ones with one more or one fewer),
    each of its effects switched on (ranked), and whose predictions lie within `separation` σ of `final`'s over
    all points (`fit.TIE_SEPARATION`), best BIC first."""
    if not final.effects:
        return ()
    families = _families(final.effects)
    seen, out = {families}, []
    tried = [c for r in rounds for c in (*r.candidates, *r.pairs) if c.fit is not None and c.ranked]
    for c in sorted(tried, key=lambda c: c.fit.bic):
        mine = _families(c.fit.effects)
        nested = mine <= families or mine >= families  # the named ones with one more or one fewer: not another
        if nested or mine in seen or fitter.separation(final, c.fit) >= separation:
            continue
        seen.add(mine)
        out.append(c.fit.effects)
    return tuple(out)


def _families(effects: Sequence[str]) -> frozenset[str]:
    return frozenset(EFFECTS[e].family_id for e in effects)


def pruned(fitter: SearchFitter, current: ModelFit, significance: float) -> tuple[ModelFit, tuple[str, ...]]:
    """`current` without the named effects the later ones made unnecessary (backward elimination): while one,
    given the others (refitted), lowers the BIC by less than `significance`, the least needed is dropped; with
    why, per dropped effect. Models that need field solutions or eddy-current runs are kept as they are."""
    dropped: list[str] = []
    while len(current.effects) > 1 and not fitter.expensive(current.effects) and not fitter.over():
        weakest = None
        for effect_id in current.effects:
            rest = tuple(e for e in current.effects if e != effect_id)
            start = {k: v for k, v in current.values.items() if not k.startswith(effect_id + ".")}
            try:
                fit = fitter.fit(rest, start, local=True)
            except (MrvalveError, OverBudgetError):
                continue
            if fit.bic - current.bic < significance and (weakest is None or fit.bic < weakest[1].bic):
                weakest = (effect_id, fit)
        if weakest is None:
            break
        effect_id, fit = weakest
        dropped.append(f"{effect_id} (given the others it lowers the BIC by {fit.bic - current.bic:.1f}, under "
                       f"{significance:g})")
        current = fit
    return current, tuple(dropped)


def reformed(fitter: SearchFitter, current: ModelFit) -> tuple[ModelFit, tuple[str, ...]]:
    """`current` with each named effect's family form chosen again now that the model is complete: a form named
    early, when a one-parameter form paid best, may need another effect to make up for its shape (a thesis-law
    shear thinning plus an offset where the rational law fits alone). Each other form of a named family is fitted
    in its place, with the rest refitted; the best BIC is kept. Returns (model, "old → new" per swap). Models
    that need field solutions or eddy-current runs are kept as they are."""
    swaps: list[str] = []
    if len(current.effects) < 2 or fitter.expensive(current.effects):
        return current, ()
    for named in current.effects:
        best = current
        for form in FAMILIES[EFFECTS[named].family_id]:
            effects = tuple(form if e == named else e for e in current.effects)
            if form == named or fitter.expensive(effects) or fitter.over():
                continue
            start = {k: v for k, v in current.values.items() if not k.startswith(named + ".")}
            try:
                fit = fitter.fit(effects, {**start, **EFFECTS[form].at(0.5)})
            except (MrvalveError, OverBudgetError):
                continue
            best = fit if fit.bic < best.bic else best
        if best is not current:
            swaps.append(f"{named} → {next(e for e in best.effects if e not in current.effects)}")
            current = best
    return current, tuple(swaps)
