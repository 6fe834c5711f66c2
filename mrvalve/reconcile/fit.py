"""Reconciliation: find where the model and the measurements disagree, name the missing effect, add it.

1. The baseline model (the config as given, with any `reconcile.free`
   parameters fitted) predicts every measurement. Each measurement's noise
   (σ, its lag-1 autocorrelation and what was assumed) is estimated from the
   data alone (residuals.py), and regions where the residual is systematic
   are reported.
2. Every applicable effect of the library (effects.py) is added in turn and
   its parameters are fitted, jointly with those already in the model, by
   bounded least squares on the residuals weighted by 1/σ with Huber's robust
   loss (so outliers and heavy tails do not drive the fit). Parameters are
   fitted on the unit box of their bounds (log for scale-like ones) with
   absolute finite-difference steps, so a parameter that starts on a bound
   still sees its gradient.
3. Candidates are ranked by the Bayesian information criterion with each
   measurement's σ profiled out and its points counted at their effective
   number n/(variance inflation of correlated noise),
   BIC = Σ n_eff,d·ln(RSS_d/n_d) + k·ln N_eff. The best is named only when
   it lowers the BIC by at least `significance` (10 by default: "very strong"
   evidence on Kass & Raftery's scale) *and* matters: it moves the prediction
   of some measurement, at some point, by at least PRACTICAL_NOISE σ and
   PRACTICAL_SIGNAL of that signal's range. Significant but negligible
   candidates (a sensor zero error of a fraction of σ) are reported as what
   they are, not named. Forms of one family (effects.py) compete by the same
   BIC, so a form's extra parameter enters only when the data pay for it;
   candidates of other families within 2 of the best are reported as
   indistinguishable on these data.
4. This repeats, with the named effects kept in and refitted, for up to
   `max_effects` effects, until no candidate is significant, or until the
   time budget is spent (the verdict then says it stopped). Each round also
   screens pairs of cheap candidates jointly, for effects whose changes
   cancel so neither alone is significant; after the search each named
   family's form is chosen again and effects the others made unnecessary are
   dropped (selection.py).
5. What is left is tested again (verdict.py): the outcome is "explained",
   "partly explained" (systematic regions remain, or a measurement the named
   effects cannot change stays off), "unexplained" (no candidate brings the
   gap down to the noise: none is named as found) or "agrees" (the baseline
   is within the noise).

Confidence intervals (95 %) come from the Jacobian at the optimum, scaled by
the reduced χ² and the noise's variance inflation, in each parameter's
fitting space (log for scale-like parameters), so they are asymmetric where
the parameter is fitted in log.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import stats
from scipy.optimize import least_squares

from ..base.errors import ConfigError, MrvalveError
from ..design.model import Design
from ..io.keypath import get_key, set_key
from ..io.yamlsource import Section, Source
from .diagnosis import Finding, diagnose, unit_slips
from .eddy import NODES_PER_DECADE
from .effects import EFFECTS, FAMILIES, FREE_KEY, STEPS, Base, Parameter, base_of, config_of, valve_of
from .effects import sensor_readings as effects_sensor_readings
from .forward import Forward, Valve, build, is_transient, with_lumped
from .measured import Measurement
from .noise import HUBER, Noise, abscissa, noise_model, observed, series_correlation
from .residuals import gap, robust_residuals, systematic_regions
from .results import (
    PRACTICAL_NOISE,
    PRACTICAL_SIGNAL,
    Candidate,
    DatasetFit,
    ModelFit,
    OverBudgetError,
    Round,
    Size,
)
from .selection import equivalents, pruned, reformed, with_pairs
from .unitbox import INSIDE, Residuals, UnitBox, on_bound, starts_inside

SIGNIFICANCE = 10.0  # ΔBIC needed to name an effect
INDISTINGUISHABLE = 2.0  # ΔBIC within which two candidates fit equally well
TIE_SEPARATION = 2 * 1.96  # σ-distance of two fitted curves below which noise picks the wrong one > 2.5 % of the time
FAILED_RESIDUAL = 1e3  # whitened residual of a point the model could not predict
CI_P = 0.05  # two-sided: 95 % intervals
MAX_FORWARD_CACHE = 256  # predictions kept per fitter, by config
SCREENED = "screened on the lumped model's change on top of the eddy-current run"
SEARCH_SHARE = 0.9  # of the time budget for the search; the rest for the tests and files after it
CONFIRMED = "screened on the lumped model's change, confirmed with full eddy-current runs"
SIGMA = "eddy_currents.sigma_MS_m"  # the eddy-current effect's steel σ, as a fit names it


@dataclass(frozen=True)
class FreeParameter:
    """A baseline number the config marks uncertain: a key path (config units) and its bounds."""

    key: str
    lower: float
    upper: float

    def parameter(self, raw: dict) -> Parameter:
        """The fitted `Parameter`, starting at the value in `raw` (clipped to the bounds) or mid-range."""
        value = get_key(raw, self.key)
        initial = min(max(float(value), self.lower), self.upper) if value is not None else 0.5 * (
            self.lower + self.upper)
        return Parameter(self.key, "", self.lower, self.upper, initial, log=self.lower > 0)


@dataclass(frozen=True)
class Settings:
    """How to reconcile: free baseline parameters, ΔBIC to name an effect, candidate effect ids, most effects,
    and a wall-time budget (s, None: none)."""

    free: tuple[FreeParameter, ...] = ()
    significance: float = SIGNIFICANCE
    candidates: tuple[str, ...] = tuple(EFFECTS)
    max_effects: int = 3
    time_budget: float | None = None


def expand_families(ids: Sequence[str]) -> tuple[str, ...]:
    """Effect ids with every family name replaced by all of its forms (library order), duplicates dropped.

    A family is named after its first form, so `shear_thinning` means the whole shear-thinning family.
    """
    out: list[str] = []
    for i in ids:
        forms = FAMILIES.get(i, (i,))
        out += [f for f in forms if f not in out]
    return tuple(out)


def _unknown(ids: Sequence[str]) -> list[str]:
    return [i for i in ids if i not in EFFECTS and i not in FAMILIES]


def reconcile_settings(design: Design, max_effects: int | None = None,
                       candidates: Sequence[str] | None = None, time_budget: float | None = None) -> Settings:
    """The config's `reconcile:` section (free parameters, significance, candidate ids or families, most effects,
    time budget in s), validated; arguments given here override it."""
    sec = Section(design.raw, "", Source(design.source)).mapping("reconcile", {})
    sec.reject_unknown((FREE_KEY, "significance", "effects", "max_effects", "time_budget_s"))
    free = []
    sub = sec.mapping(FREE_KEY, {})
    for key in sub.key_names():
        bounds = sub.numbers(key, length=2)
        if not bounds[0] < bounds[1]:
            raise sub.error("must be [lower, upper] with lower < upper (config units)", key)
        try:
            build(set_key(design.raw, key, bounds[0]))
        except ConfigError as exc:
            raise sub.error(f"cannot be fitted: {exc.key}: {exc.message}", key) from None
        except MrvalveError as exc:
            raise sub.error(f"is not a key path of this config: {exc}", key) from None
        free.append(FreeParameter(key, bounds[0], bounds[1]))
    from_config = candidates is None and sec.has("effects")
    ids = tuple(candidates) if candidates is not None else (
        tuple(sec.child("effects").data or ()) if from_config else tuple(EFFECTS))
    unknown = _unknown(ids)
    if unknown:
        families = sorted(f for f, forms in FAMILIES.items() if len(forms) > 1)
        message = (f"unknown effect {', '.join(map(repr, unknown))} (known: {', '.join(EFFECTS)}; families: "
                   f"{', '.join(families) or 'none'})")
        raise sec.error(message, "effects") if from_config else MrvalveError(message)
    if max_effects is not None and max_effects < 1:
        raise MrvalveError(f"the most effects to name (--max-effects) must be at least 1 (got {max_effects}): "
                           "with no effect allowed there is nothing to search, and no verdict on what is missing")
    if time_budget is not None and not time_budget > 0:
        raise MrvalveError(f"the time budget must be positive seconds (got {time_budget:g})")
    return Settings(
        free=tuple(free),
        significance=sec.number("significance", SIGNIFICANCE, positive=True),
        candidates=expand_families(ids),
        max_effects=max_effects if max_effects is not None else sec.integer("max_effects", 3, positive=True),
        time_budget=time_budget if time_budget is not None else sec.number("time_budget_s", None, positive=True),
    )


# -- results ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Reconciliation:
    """The whole run: data, noise, baseline, rounds, the final model, the outcome and the verdict."""

    valve: str
    measurements: tuple[Measurement, ...]
    noise: tuple[float, ...]  # σ per measurement (SI)
    settings: Settings
    baseline: ModelFit
    rounds: tuple[Round, ...]
    final: ModelFit
    verdict: str
    skipped: dict[str, str] = field(default_factory=dict)  # effect id → why it does not apply
    outcome: str = ""  # "agrees", "explained", "partly explained" or "unexplained"
    notes: tuple[str, ...] = ()  # what the named effects leave unexplained, and why
    noise_models: tuple[Noise, ...] = ()  # per measurement: σ, ρ and what was assumed
    stopped: str = ""  # why the search stopped early ("" when it ran to the end)
    seconds: float = math.nan  # wall time of the search
    findings: tuple[Finding, ...] = ()  # what the residual looks like in physical terms (diagnosis.py)
    equivalents: tuple[tuple[str, ...], ...] = ()  # other fitted models these data cannot tell from the final one

    def named_families(self) -> tuple[str, ...]:
        """The families of the named effects, in the order named."""
        return tuple(EFFECTS[e].family_id for e in self.final.effects)


# -- the workflow ------------------------------------------------------------------------------
Progress = Callable[[str], None]


def run_reconcile(design: Design, measurements: Sequence[Measurement], settings: Settings | None = None,
              cache_dir=None, progress: Progress | None = None) -> Reconciliation:
    """Run the whole reconciliation of `design` against `measurements` (see the module text)."""
    from .verdict import judge

    started = time.monotonic()
    settings = reconcile_settings(design) if settings is None else settings
    say = progress or (lambda text: None)
    forward = Forward(design, measurements, cache_dir)
    fitter = _Fitter(forward, base_of(design), settings.free)
    say("fitting the baseline")
    baseline = fitter.fit(())
    if settings.time_budget is not None:  # the search ends in time for the tests and files after it
        fitter.deadline = started + SEARCH_SHARE * settings.time_budget
    skipped = _skipped(fitter.base.valve, measurements, settings)
    rounds, current, stopped = _search(fitter, baseline, settings, skipped, say)
    current, swapped = reformed(fitter, current)
    current, dropped = pruned(fitter, current, settings.significance)
    say("testing what is left")
    outcome, verdict, notes, final = judge(baseline, current, rounds, forward.measurements, stopped)
    notes += tuple(f"form chosen again in the complete model: {s}" for s in swapped)
    notes += tuple(f"dropped after the search: {d}" for d in dropped)
    conductance = {c.name: 1.0 / (c.resistance + c.source_resistance) for c in design.geometry.coils
                   if c.resistance + c.source_resistance > 0}
    findings, verdict = _diagnosis(baseline, final, outcome, verdict, forward.measurements, fitter.noise,
                                   conductance)
    alike = equivalents(fitter, final, rounds, TIE_SEPARATION)
    if alike:
        verdict += "; these data cannot tell it from " + " or ".join(" + ".join(m) for m in alike)
    return Reconciliation(design.name, tuple(measurements), tuple(n.sigma for n in fitter.noise), settings,
                          baseline, tuple(rounds), final, verdict, skipped, outcome, notes, fitter.noise, stopped,
                          time.monotonic() - started, findings, alike)


def _search(fitter: _Fitter, baseline: ModelFit, settings: Settings, skipped: dict[str, str],
            say: Progress) -> tuple[list[Round], ModelFit, str]:
    """(rounds, the model they end on, why the search stopped early or ""): round after round, every remaining
    candidate alone and then the promising pairs (selection.py), naming the best while it is significant."""
    rounds: list[Round] = []
    current, stopped = baseline, ""
    while len(current.effects) < settings.max_effects:
        named = {EFFECTS[e].family_id for e in current.effects}
        pool = [e for e in settings.candidates if e not in skipped and EFFECTS[e].family_id not in named]
        if not pool:
            break
        candidates = []
        for i, effect_id in enumerate(pool, start=1):
            say(f"round {len(rounds) + 1}: fitting {effect_id} ({i}/{len(pool)})")
            tried = _try(fitter, current, effect_id) if not fitter.over() else None
            if tried is None:
                stopped = (f"stopped at the time budget of {settings.time_budget:g} s in round {len(rounds) + 1}, "
                           f"after {i - 1} of {len(pool)} candidates")
                break
            candidates.append(tried)
        round_ = _round(fitter, current, candidates, settings.significance)
        if not stopped:
            say(f"round {len(rounds) + 1}: screening pairs")
            round_ = with_pairs(fitter, round_, settings.significance, settings.max_effects - len(current.effects))
        rounds.append(round_)
        if not stopped and fitter.over():
            stopped = (f"stopped at the time budget of {settings.time_budget:g} s in round {len(rounds)}, before its "
                       "best candidate was confirmed")
        chosen = round_.named_candidate()
        if chosen is not None:
            current = chosen.fit
        if chosen is None or stopped:
            break
    return rounds, current, stopped


def fit_model(design: Design, measurements: Sequence[Measurement], effects: Sequence[str],
              start: dict[str, float] | None = None, cache_dir=None) -> ModelFit:
    """The baseline plus `effects` fitted to `measurements`, from `start` ("<effect>.<parameter>" → value, config
    units; default each parameter's initial value) and the search's usual starts: one given model, no search."""
    forward = Forward(design, measurements, cache_dir)
    return _Fitter(forward, base_of(design), reconcile_settings(design).free).fit(tuple(effects), start)


def _diagnosis(baseline: ModelFit, final: ModelFit, outcome: str, verdict: str,
               measurements: Sequence[Measurement], noise: Sequence[Noise],
               conductance: dict[str, float]) -> tuple[tuple[Finding, ...], str]:
    """(findings, verdict): what the final model's residual looks like unless it is explained or agrees, and
    any unit slip on the baseline (named in the verdict too); `conductance`: coil → 1/R of its circuit (S)."""
    slips = unit_slips(diagnose(measurements, [d.prediction for d in baseline.datasets], noise, conductance))
    findings = () if outcome in ("agrees", "explained") else diagnose(
        measurements, [d.prediction for d in final.datasets], noise, conductance)
    findings = slips + tuple(f for f in findings if f not in slips)
    if slips:
        verdict += "; a unit slip is likely: " + "; ".join(f.describe() for f in slips)
    return findings, verdict


def _round(fitter: _Fitter, current: ModelFit, candidates: list[Candidate], significance: float) -> Round:
    """Rank `candidates`, name the best one that is both significant and practically large (refitted with every
    parameter), and record its forms, indistinguishable other families and negligible ones."""
    candidates = sorted(candidates, key=lambda c: (not c.ranked, -c.delta_bic))  # stuck or worse ones last
    eligible = [c for c in candidates if c.delta_bic >= significance and c.size is not None and c.size.practical]
    chosen_ids = {c.id for c in eligible}
    negligible = tuple(c.id for c in candidates if c.delta_bic >= significance and c.id not in chosen_ids
                       and c.fit is not None)
    if not eligible:
        return Round(current, tuple(candidates), None, (), negligible)
    while True:
        best = eligible[0]
        if best.note == SCREENED:  # on the lumped model's change: confirm with full eddy-current runs
            best = _confirmed(fitter, current, best)
            candidates = [best if c.id == best.id else c for c in candidates]
            if not (best.delta_bic >= significance and best.size is not None and best.size.practical):
                eligible = eligible[1:]
                if not eligible:
                    return Round(current, tuple(candidates), None, (), negligible)
                continue
        elif current.values:  # screened with the earlier parameters held: now refit all
            best = _polished(fitter, current, best)
            candidates = [best if c.id == best.id else c for c in candidates]
        break
    forms = tuple((c.id, c.delta_bic) for c in candidates if c.family == best.family)
    ties = tuple(c.id for c in candidates if c.family == best.family and c.id != best.id and c.fit is not None
                 and c.ranked and fitter.separation(best.fit, c.fit) < TIE_SEPARATION)
    alternatives = tuple(c.id for c in eligible[1:] if c.family != best.family
                         and c.delta_bic >= best.delta_bic - INDISTINGUISHABLE)
    alternatives = tuple(dict.fromkeys(EFFECTS[a].family_id if len(FAMILIES[EFFECTS[a].family_id]) > 1 else a
                                       for a in alternatives))
    return Round(current, tuple(candidates), best.id, alternatives, negligible, forms if len(forms) > 1 else (),
                 ties)


def _skipped(valve: Valve, measurements: Sequence[Measurement], settings: Settings) -> dict[str, str]:
    kinds = {m.kind for m in measurements}
    out = {}
    for effect_id in settings.candidates:
        e = EFFECTS[effect_id]
        reason = e.applies(valve)
        if reason is None and not e.touches & kinds:
            reason = f"no measurement of a kind it changes ({', '.join(sorted(e.touches))})"
        if reason is not None:
            out[effect_id] = reason
    return out


def _try(fitter: _Fitter, current: ModelFit, effect_id: str) -> Candidate | None:
    """The current model plus one effect, only the new effect's parameters fitted (screening).

    On top of an eddy-current model, an effect that leaves the field alone is screened on the lumped model's
    change added to the current model's eddy-current prediction (no new solver runs); `_round` confirms the
    chosen one with full runs.
    """
    reference = fitter.reference_for(current, effect_id)
    effects = current.effects + (effect_id,)
    held = frozenset(current.values)
    try:
        fit = fitter.fit(effects, current.values, held=held, reference=reference)
        off = fitter.stuck(current, fit, effect_id)
        if off and fitter.expensive(effects):  # one start only: screen again from the middle of its range
            again = fitter.fit(effects, {**current.values, **EFFECTS[effect_id].at(0.5)}, held=held,
                               reference=reference)
            fit = again if again.bic < fit.bic else fit
            off = fitter.stuck(current, fit, effect_id)
        if held and not reference and not fitter.expensive(effects):  # cheap: refit the named effects with it
            joint = fitter.fit(effects, fit.values, local=True)
            if joint.bic < fit.bic:
                fit, held = joint, frozenset()
                off = fitter.stuck(current, fit, effect_id)
    except MrvalveError as exc:
        return Candidate(effect_id, None, -math.inf, f"could not be fitted: {exc}")
    except OverBudgetError:
        return None
    if held:
        fit = replace(fit, intervals={**fit.intervals, **current.intervals})  # held: as fitted before
    return Candidate(effect_id, fit, current.bic - fit.bic, SCREENED if reference else "",
                     size=fitter.size(current, fit), off=off)


def _confirmed(fitter: _Fitter, current: ModelFit, screened: Candidate) -> Candidate:
    """`screened` evaluated with full eddy-current runs at its screened values (intervals as screened)."""
    if fitter.over():
        return Candidate(screened.id, None, -math.inf, "not confirmed: the time budget ran out")
    try:
        fit = fitter.fit(screened.fit.effects, screened.fit.values, held=frozenset(screened.fit.values))
    except MrvalveError as exc:
        return Candidate(screened.id, None, -math.inf, f"could not be confirmed: {exc}")
    except OverBudgetError:
        return Candidate(screened.id, None, -math.inf, "not confirmed: the time budget ran out")
    fit = replace(fit, intervals=screened.fit.intervals)
    return Candidate(screened.id, fit, current.bic - fit.bic, CONFIRMED, size=fitter.size(current, fit))


def _polished(fitter: _Fitter, current: ModelFit, screened: Candidate) -> Candidate:
    """The chosen candidate with every parameter of the model refitted together."""
    try:
        fit = fitter.fit(screened.fit.effects, screened.fit.values)
    except (MrvalveError, OverBudgetError):
        return screened
    if fit.bic > screened.fit.bic:
        return screened
    return Candidate(screened.id, fit, current.bic - fit.bic, size=fitter.size(current, fit))


# -- fitting -------------------------------------------------------------------------------------
class _Fitter:
    """Fits a model (a tuple of effect ids) to the measurements; caches valves and predictions by the physics of
    the model (free values and the values of its effects that are not sensor-side)."""

    def __init__(self, forward: Forward, base: Base, free: tuple[FreeParameter, ...]):
        self.forward = forward
        self.base = base
        self.design = base.design
        self.free = free
        self.data = [observed(m) for m in forward.measurements]
        self.noise = tuple(noise_model(m) for m in forward.measurements)
        self.sigma = [n.sigma for n in self.noise]
        self.order = [np.argsort(abscissa(m), kind="stable") for m in forward.measurements]
        self.signal = [float(np.ptp(y)) or float(np.max(np.abs(y))) or 1.0 for y in self.data]
        self._cache: dict[tuple, dict[int, np.ndarray]] = {}
        self._valves: dict[tuple, Valve] = {}
        self._reference: ModelFit | None = None
        self.deadline: float | None = None  # time.monotonic() after which a fit stops (OverBudgetError)
        forward.interrupt = self._interrupt  # a prediction's eddy-current runs stop at the deadline too

    def _interrupt(self) -> None:
        if self.over():
            raise OverBudgetError

    def over(self) -> bool:
        """Whether the search's deadline has passed."""
        return self.deadline is not None and time.monotonic() > self.deadline

    def parameters(self, effects: tuple[str, ...]) -> list[tuple[str, Parameter]]:
        out = [(f.key, f.parameter(self.base.raw)) for f in self.free]
        for effect_id in effects:
            out.extend((f"{effect_id}.{p.name}", p) for p in EFFECTS[effect_id].parameters)
        return out

    def configured(self, effects: tuple[str, ...], values: dict[str, float]) -> dict:
        """The config (mm) of the model: the reconciled config's keys (`config_of`)."""
        return config_of(self.base, self._switched(effects, values), self._free(values))

    def valve(self, effects: tuple[str, ...], values: dict[str, float]) -> Valve:
        """The built valve of the model (`valve_of`), cached by `_key`."""
        key = self._key(effects, values)
        if key not in self._valves:
            if len(self._valves) >= MAX_FORWARD_CACHE:
                self._valves.clear()
            self._valves[key] = valve_of(self.base, self._switched(effects, values), self._free(values))
        return self._valves[key]

    def _switched(self, effects: tuple[str, ...], values: dict[str, float]) -> dict[str, dict[str, float]]:
        return {e: _own(EFFECTS[e], e, values) for e in effects}

    def _free(self, values: dict[str, float]) -> dict[str, float]:
        return {f.key: values[f.key] for f in self.free}

    def _key(self, effects: tuple[str, ...], values: dict[str, float]) -> tuple:
        """What the valve of a model depends on: the free values and the values of its non-sensor effects."""
        physics = tuple((e, tuple(_own(EFFECTS[e], e, values).values())) for e in effects
                        if EFFECTS[e].observe is None)
        return tuple(values[f.key] for f in self.free), physics

    def touched(self, effects: tuple[str, ...]) -> list[int]:
        if self.free or not effects:
            return list(range(len(self.data))) if self.free else []
        kinds = set().union(*(EFFECTS[e].touches for e in effects))
        return [k for k, m in enumerate(self.forward.measurements) if m.kind in kinds]

    def predict(self, effects: tuple[str, ...], values: dict[str, float],
                which: Sequence[int]) -> dict[int, np.ndarray]:
        """Model values (SI) of the measurements `which`: the forward model of the configured effects, then the
        sensor-side effects on the readings they touch."""
        return sensor_readings(effects, values, self.forward.measurements,
                               self._forward(effects, values, tuple(which)))

    def reference_for(self, current: ModelFit, effect_id: str) -> ModelFit | None:
        """`current` when it is an eddy-current model and `effect_id` leaves the field alone, so that the
        candidate can be screened on the lumped model's change (see `_try`); else None."""
        e = EFFECTS[effect_id]
        transient = is_transient(self.valve(current.effects, current.values).spec)
        return current if transient and not e.magnetic and effect_id != "eddy_currents" else None

    def _forward(self, effects: tuple[str, ...], values: dict[str, float],
                 which: tuple[int, ...]) -> dict[int, np.ndarray]:
        """The forward model's predictions of the model; with a reference model set (`fit(reference=…)`), its
        eddy-current prediction plus the lumped model's change from it to this model."""
        if self._reference is None:
            return self._plain(effects, values, which)
        ref = self._reference
        true = self._plain(ref.effects, ref.values, which)
        lumped = self._plain(ref.effects, ref.values, which, lumped=True)
        now = self._plain(effects, values, which, lumped=True)
        return {k: now[k] + true[k] - lumped[k] for k in which}

    def _plain(self, effects: tuple[str, ...], values: dict[str, float], which: tuple[int, ...],
               lumped: bool = False) -> dict[int, np.ndarray]:
        """The forward model's predictions of the model (with the lumped step response when `lumped`), cached."""
        key = (self._key(effects, values), lumped, which)
        if key not in self._cache:
            valve = self.valve(effects, values)
            if lumped:
                valve = replace(valve, spec=with_lumped(valve.spec, self.base.design.source))
            if len(self._cache) >= MAX_FORWARD_CACHE:
                self._cache.clear()
            self._cache[key] = self.forward.predict(valve, which)
        return self._cache[key]

    def fit(self, effects: tuple[str, ...], start: dict[str, float] | None = None,
            held: frozenset[str] = frozenset(), reference: ModelFit | None = None, local: bool = False) -> ModelFit:
        """Fit the parameters of `effects` (and the free ones), starting from `start`; `held` ones stay there.
        With `reference`, predictions are the reference's plus the lumped model's change (see `_forward`);
        `local`: from `start` alone (no other starts, no scan), to polish a fit already close."""
        self._reference = reference
        try:
            return self._fit(effects, start, held, local)
        finally:
            self._reference = None

    def _fit(self, effects: tuple[str, ...], start: dict[str, float] | None, held: frozenset[str],
             local: bool = False) -> ModelFit:
        start = start or {}
        every = self.parameters(effects)
        params = [(name, p) for name, p in every if name not in held]
        touched = self.touched(effects)
        held_values = {name: start[name] for name in held if name in start}
        box = UnitBox(params)
        u0 = box.unit([start.get(name, p.initial) for name, p in params])
        if params:
            u, jac, cost, fun = self._least_squares(effects, params, touched, u0, held_values, box, local)
        else:
            u, jac, cost, fun = u0, np.zeros((0, 0)), math.nan, np.zeros(0)
        values = {**held_values, **box.values(u)}
        values = {name: values[name] for name, _ in every}
        everything = list(range(len(self.data)))
        predictions = dict(self.predict((), {}, everything)) if len(touched) < len(self.data) else {}
        if touched:
            predictions.update(self.predict(effects, values, touched))
        intervals = self._intervals(params, box, u, jac, cost, touched, fun)
        intervals = {name: intervals.get(name, (values[name], values[name])) for name, _ in every}
        return self._model(effects, values, intervals, self.configured(effects, values), predictions)

    def _whitened(self, effects, box, touched, held_values) -> Callable[[np.ndarray], np.ndarray]:
        sizes = sum(len(self.data[k]) for k in touched)

        def whitened(u: np.ndarray) -> np.ndarray:
            if self.over():
                raise OverBudgetError
            values = {**held_values, **box.values(u)}
            try:
                pred = self.predict(effects, values, touched)
            except MrvalveError:
                return np.full(sizes, FAILED_RESIDUAL)
            r = np.concatenate([(pred[k] - self.data[k]) / self.sigma[k] for k in touched])
            return np.where(np.isfinite(r), r, FAILED_RESIDUAL)  # a prediction the model could not make

        return whitened

    def _least_squares(self, effects, params, touched, u0, held_values, box, local=False):
        whitened = Residuals(self._whitened(effects, box, touched, held_values))
        eddy = self._reference is None and self._eddy(effects, touched)
        expensive = self.expensive(effects)

        def cost(u: np.ndarray) -> float:
            return float(np.sum(robust_residuals(whitened(u)) ** 2))

        # the eddy-current σ alone is fitted: every σ it tries is the reduced model's (see Forward.sweeping); not
        # under a time budget, where the first σ's single direct run is the smaller step to stop after
        sweeping = eddy and [name for name, _ in params] == [SIGMA] and self.deadline is None
        self.forward.sweeping = sweeping
        try:
            if sweeping and not local:
                u0 = self._lattice_start(effects, params, box, u0, held_values, cost)
            return self._solve(whitened, cost, u0, eddy, expensive, local)
        finally:
            self.forward.sweeping = False

    def _lattice_start(self, effects, params, box, u0, held_values, cost) -> np.ndarray:
        """The start of a fit of the eddy-current σ alone: from the reduced model's lattice node nearest `u0`, the
        node of least misfit found walking downhill (the misfit is monotone on either side of its minimum), each
        node one solver run per step; the fit then starts among nodes it has, instead of making the four-node
        stencils of the σ it passes on its way there. `u0` when the valve has no conductor."""
        sigma0 = box.values(u0)[SIGMA]
        ratio = self.forward.eddy_scale(self.valve(effects, {**held_values, SIGMA: sigma0})) / sigma0
        if not (ratio > 0.0 and math.isfinite(ratio)):
            return u0
        p = params[0][1]

        def unit(k: int) -> np.ndarray | None:  # node k on the unit box, None beyond the bounds (or within INSIDE)
            sigma = 10.0 ** (k / NODES_PER_DECADE) / ratio
            u = box.unit([sigma])
            return u if p.lower <= sigma <= p.upper and INSIDE <= u[0] <= 1.0 - INSIDE else None

        misfit: dict[int, float] = {}

        def at(k: int) -> float:
            if k not in misfit:
                u = unit(k)
                misfit[k] = math.inf if u is None else cost(u)
            return misfit[k]

        best = first = round(math.log10(ratio * sigma0) * NODES_PER_DECADE)
        if not math.isfinite(at(first)):
            return u0
        for step in (1, -1):
            while at(best + step) < at(best):
                best += step
            if best != first:
                break
        return unit(best)

    def _solve(self, whitened, cost, u0, eddy, expensive, local):
        starts = starts_inside(u0, expensive or local)
        if len(u0) == 1 and not eddy and not local:  # a coarse scan first: one-parameter effects are often far
            # from their initial guess (each eddy-current σ costs solver runs; its misfit is monotone on either side)
            grid = starts + [np.array([u]) for u in np.linspace(INSIDE, 1.0 - INSIDE, 4 if expensive else 7)]
            starts = [min(grid, key=cost)]  # ties keep the given start
        best = None
        for start in starts:
            res = least_squares(whitened, start, jac=whitened.jacobian, bounds=(0.0, 1.0), x_scale="jac",
                                loss="huber", f_scale=HUBER, max_nfev=(12 if expensive else 30) * len(u0),
                                xtol=1e-6, ftol=1e-8)
            if best is None or res.cost < best.cost:
                best = res
        return best.x, best.jac, float(best.cost), np.asarray(best.fun)

    def separation(self, a: ModelFit, b: ModelFit) -> float:
        """How far apart two fits of the same points are, ‖(p_a − p_b)/σ‖. Were `a` true, the misfit of `b`
        would exceed a's by the square of it on average, with a standard deviation of twice it; below
        TIE_SEPARATION the noise alone picks `b` in more than 2.5 % of records: the data cannot tell them apart."""
        return math.sqrt(sum(float(np.sum(((fa.prediction - fb.prediction) / s) ** 2))
                             for fa, fb, s in zip(a.datasets, b.datasets, self.sigma, strict=True)))

    def expensive(self, effects: tuple[str, ...]) -> bool:
        """Whether a fit of `effects` needs field solutions or eddy-current runs per prediction (one start)."""
        eddy = self._reference is None and self._eddy(effects, self.touched(effects))
        return eddy or any(EFFECTS[e].magnetic or EFFECTS[e].costly for e in effects)

    def stuck(self, current: ModelFit, fit: ModelFit, effect_id: str) -> str:
        """Why `effect_id` in `fit` does not count (a parameter on a bound of its range while the prediction moves
        by less than PRACTICAL_NOISE σ from `current`: switched off), or ""."""
        at = [f"{p.name} = {fit.values[f'{effect_id}.{p.name}']:.3g}" for p in EFFECTS[effect_id].parameters
              if on_bound(p, fit.values[f"{effect_id}.{p.name}"])]
        if not at or self.size(current, fit).sigmas >= PRACTICAL_NOISE:
            return ""
        return f"stuck at the bound of its range ({', '.join(at)}), where it changes nothing that matters"

    def _eddy(self, effects, touched) -> bool:
        """True when a prediction needs eddy-current runs (a step under the transient response)."""
        kinds = {self.forward.measurements[k].kind for k in touched}
        transient = "eddy_currents" in effects or is_transient(self.base.valve.spec)
        return bool(kinds & STEPS) and transient

    def _intervals(self, params, box, u, jac, cost, touched, whitened) -> dict[str, tuple[float, float]]:
        """95 % intervals from the Jacobian of the whitened residuals, each measurement's rows deflated by its
        variance inflation (`_inflation`), scaled by the reduced χ², with the Student-t quantile of the points'
        effective number less the parameters (the reduced χ², not σ, sets the scale: σ's dof does not enter)."""
        if not params:
            return {}
        sizes = [len(self.data[k]) for k in touched]
        n = sum(sizes)
        parts = np.split(np.asarray(whitened), np.cumsum(sizes)[:-1]) if len(whitened) == n else [None] * len(sizes)
        inflations = [self._inflation(k, r) for k, r in zip(touched, parts, strict=True)]
        n_eff = sum(size / f for size, f in zip(sizes, inflations, strict=True))
        scale = 2.0 * cost / max(n - len(params), 1)
        quantile = float(stats.t.isf(CI_P / 2, max(n_eff - len(params), 1.0)))
        rows = np.repeat(1.0 / np.sqrt(inflations), sizes)[:, None]  # each point's information / its inflation
        cov = np.linalg.pinv((jac * rows).T @ (jac * rows)) * scale
        out = {}
        for j, (name, _) in enumerate(params):
            sd = math.sqrt(max(cov[j, j], 0.0))
            out[name] = (box.value(j, max(u[j] - quantile * sd, 0.0)), box.value(j, min(u[j] + quantile * sd, 1.0)))
        return out

    def _inflation(self, k: int, whitened: np.ndarray | None) -> float:
        """Variance inflation of a mean of measurement `k`'s residuals: the noise's, or, where the fitted model
        leaves residuals that run together along x (a model-form misfit), (1 + r)/(1 − r) of their lag-1
        correlation r along each series, whichever is larger."""
        noise = self.noise[k].inflation
        if whitened is None:
            return noise
        r = series_correlation(self.forward.measurements[k], whitened)
        return max(noise, (1.0 + r) / (1.0 - r))

    def size(self, current: ModelFit, fit: ModelFit) -> Size:
        """How far `fit` moves the predictions from `current` (see `Size`)."""
        best = (0.0, 0.0, "")
        practical = False
        for k, (a, b) in enumerate(zip(current.datasets, fit.datasets, strict=True)):
            change = float(np.max(np.abs(b.prediction - a.prediction)))
            sigmas, signal = change / self.sigma[k], change / self.signal[k]
            practical |= sigmas >= PRACTICAL_NOISE and signal >= PRACTICAL_SIGNAL
            if sigmas > best[0]:
                best = (sigmas, signal, a.label)
        return Size(*best, practical)

    def _model(self, effects, values, intervals, raw, predictions) -> ModelFit:
        coil_names = tuple(c.name for c in self.design.geometry.coils)
        datasets = []
        n_eff, bic = 0.0, 0.0
        for k, m in enumerate(self.forward.measurements):
            pred = predictions[k]
            residual = pred - self.data[k]
            noise = self.noise[k]
            n = len(residual)
            pseudo = robust_residuals(residual / noise.sigma) * noise.sigma
            rss = max(float(np.sum(pseudo**2)), (1e-12 * noise.sigma) ** 2 * n)
            bic += n / noise.inflation * math.log(rss / n)
            n_eff += n / noise.inflation
            regions = tuple(systematic_regions(m, pred, noise, coil_names))
            datasets.append(DatasetFit(m.label, m.kind, pred, gap(residual, noise, self.order[k]), regions))
        k_params = len(values)
        return ModelFit(effects, values, intervals, raw, tuple(datasets), bic + k_params * math.log(n_eff),
                        k_params)


def sensor_readings(effects: Sequence[str], values: dict[str, float], measurements: Sequence[Measurement],
                    predictions: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """`predictions` (SI, by measurement index) as the rig's sensors read them, for a model of `effects` at
    `values` ("<effect>.<parameter>" → value): see `effects.sensor_readings`."""
    return effects_sensor_readings({e: _own(EFFECTS[e], e, values) for e in effects}, measurements, predictions)


def _own(effect, effect_id: str, values: dict[str, float]) -> dict[str, float]:
    return {p.name: values[f"{effect_id}.{p.name}"] for p in effect.parameters}
