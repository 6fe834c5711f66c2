"""Reconciliation: find where the model and the measurements disagree, name the missing effect, add it.

1. The baseline model (the config as given, with any `reconcile.free`
   parameters fitted) predicts every measurement; each measurement's noise σ
   is estimated from the data (residuals.py), and regions where the residual
   is systematic are reported.
2. Every applicable effect of the library (effects.py) is added in turn and
   its parameters are fitted, jointly with those already in the model, by
   bounded least squares on the residuals weighted by 1/σ.
3. Candidates are ranked by the Bayesian information criterion with each
   measurement's σ profiled out, BIC = Σ n_d·ln(RSS_d/n_d) + k·ln N. The best
   is named only when it lowers the BIC by at least `significance` (10 by
   default: "very strong" evidence on Kass & Raftery's scale, a likelihood
   ratio of e⁵ ≈ 150 after the penalty); candidates within 2 of it are
   reported as indistinguishable on these data.
4. This repeats, with the named effects kept in and refitted, for up to
   `max_effects` effects or until no candidate is significant.

Confidence intervals (95 %) come from the Jacobian at the optimum, scaled by
the reduced χ², in each parameter's fitting space (log for scale-like
parameters), so they are asymmetric where the parameter is fitted in log.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from ..design import Design
from ..errors import ConfigError, MrvalveError
from ..evaluation.spec import eval_spec
from ..io.config import design_from_dict
from ..io.keypath import get_key, set_key
from ..io.yamlsource import Section, Source
from .effects import EFFECTS, STEPS, Parameter
from .forward import Forward
from .measured import Measurement
from .residuals import Gap, Region, abscissa, gap, measurement_noise, observed, systematic_regions

SIGNIFICANCE = 10.0  # ΔBIC needed to name an effect
INDISTINGUISHABLE = 2.0  # ΔBIC within which two candidates fit equally well
AT_NOISE = 1.3  # normalised RMS below which (with no systematic region) the model is "within the noise"
FAILED_RESIDUAL = 1e3  # whitened residual of a point the model could not predict
CI_Z = 1.959964  # two-sided 95 %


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
    """How to reconcile: free baseline parameters, ΔBIC to name an effect, candidate effect ids, most effects."""

    free: tuple[FreeParameter, ...] = ()
    significance: float = SIGNIFICANCE
    candidates: tuple[str, ...] = tuple(EFFECTS)
    max_effects: int = 3


def reconcile_settings(design: Design, max_effects: int | None = None,
                       candidates: Sequence[str] | None = None) -> Settings:
    """The config's `reconcile:` section (free parameters, significance, candidate ids), validated."""
    sec = Section(design.raw, "", Source(design.source)).mapping("reconcile", {})
    sec.reject_unknown(("free", "significance", "effects", "max_effects"))
    free = []
    sub = sec.mapping("free", {})
    for key in sub.key_names():
        bounds = sub.numbers(key, length=2)
        if not bounds[0] < bounds[1]:
            raise sub.error("must be [lower, upper] with lower < upper (config units)", key)
        try:
            eval_spec(design_from_dict(set_key(design.raw, key, bounds[0])))
        except ConfigError as exc:
            raise sub.error(f"cannot be fitted: {exc.key}: {exc.message}", key) from None
        except MrvalveError as exc:
            raise sub.error(f"is not a key path of this config: {exc}", key) from None
        free.append(FreeParameter(key, bounds[0], bounds[1]))
    from_config = candidates is None and sec.has("effects")
    ids = tuple(candidates) if candidates is not None else (
        tuple(sec.child("effects").data or ()) if from_config else tuple(EFFECTS))
    unknown = [i for i in ids if i not in EFFECTS]
    if unknown:
        message = f"unknown effect {', '.join(map(repr, unknown))} (known: {', '.join(EFFECTS)})"
        raise sec.error(message, "effects") if from_config else MrvalveError(message)
    return Settings(
        free=tuple(free),
        significance=sec.number("significance", SIGNIFICANCE, positive=True),
        candidates=ids,
        max_effects=max_effects if max_effects is not None else sec.integer("max_effects", 3, positive=True),
    )


# -- results ------------------------------------------------------------------------------
@dataclass(frozen=True)
class DatasetFit:
    """One measurement under one model."""

    label: str
    kind: str
    prediction: np.ndarray  # SI, at the measured points
    gap: Gap
    regions: tuple[Region, ...]


@dataclass(frozen=True)
class ModelFit:
    """A model (the baseline plus `effects`) fitted to all measurements."""

    effects: tuple[str, ...]
    values: dict[str, float]  # "<effect>.<parameter>" or the free key path → value (config units)
    intervals: dict[str, tuple[float, float]]  # same keys → 95 % confidence interval
    raw: dict  # the config of this model
    datasets: tuple[DatasetFit, ...]
    bic: float
    parameters: int

    @property
    def gap(self) -> float:
        """RMS of the noise-normalised residuals over all points (≈ 1 at the noise level)."""
        n = sum(d.gap.n for d in self.datasets)
        return math.sqrt(sum(d.gap.n * d.gap.normalised**2 for d in self.datasets) / n)

    @property
    def regions(self) -> tuple[Region, ...]:
        """The systematic regions of every measurement."""
        return tuple(r for d in self.datasets for r in d.regions)

    @property
    def at_noise(self) -> bool:
        """Whether the model is within the noise: gap ≤ AT_NOISE σ and no systematic region."""
        return self.gap <= AT_NOISE and not self.regions


@dataclass(frozen=True)
class Candidate:
    """One effect tried on top of the current model."""

    id: str
    fit: ModelFit | None
    delta_bic: float  # BIC(current) − BIC(with it); > 0 is better
    note: str = ""  # why it was skipped


@dataclass(frozen=True)
class Round:
    """One round of trying every remaining effect, and the one named (if any)."""

    before: ModelFit
    candidates: tuple[Candidate, ...]  # best first
    chosen: str | None
    alternatives: tuple[str, ...]  # within INDISTINGUISHABLE of the chosen one


@dataclass(frozen=True)
class Reconciliation:
    """The whole run: data, noise σ, baseline, rounds, the final model and the verdict."""

    valve: str
    measurements: tuple[Measurement, ...]
    noise: tuple[float, ...]  # σ per measurement (SI)
    settings: Settings
    baseline: ModelFit
    rounds: tuple[Round, ...]
    final: ModelFit
    verdict: str
    skipped: dict[str, str] = field(default_factory=dict)  # effect id → why it does not apply


# -- the workflow ------------------------------------------------------------------------------
Progress = Callable[[str], None]


def reconcile(design: Design, measurements: Sequence[Measurement], settings: Settings | None = None,
              cache_dir=None, progress: Progress | None = None) -> Reconciliation:
    """Run the whole reconciliation of `design` against `measurements` (see the module text)."""
    settings = reconcile_settings(design) if settings is None else settings
    forward = Forward(design, measurements, cache_dir)
    fitter = _Fitter(forward, design, settings.free)
    baseline = fitter.fit(())
    skipped = _skipped(design, measurements, settings)
    rounds: list[Round] = []
    current = baseline
    while len(current.effects) < settings.max_effects:
        candidates = []
        for effect_id in settings.candidates:
            if effect_id in current.effects or effect_id in skipped:
                continue
            if progress:
                progress(effect_id)
            candidates.append(_try(fitter, current, effect_id))
        candidates.sort(key=lambda c: -c.delta_bic)
        best = candidates[0] if candidates else None
        chosen = best.id if best is not None and best.delta_bic >= settings.significance else None
        if chosen is not None and current.values:  # screened with the earlier parameters held: now refit all
            best = _polished(fitter, current, best)
            candidates[0] = best
        alternatives = tuple(c.id for c in candidates[1:] if chosen and c.delta_bic >= best.delta_bic
                             - INDISTINGUISHABLE)
        rounds.append(Round(current, tuple(candidates), chosen, alternatives))
        if chosen is None:
            break
        current = best.fit
    return Reconciliation(design.name, tuple(measurements), fitter.noise, settings, baseline, tuple(rounds),
                          current, _verdict(baseline, current, rounds), skipped)


def _skipped(design: Design, measurements: Sequence[Measurement], settings: Settings) -> dict[str, str]:
    kinds = {m.kind for m in measurements}
    out = {}
    for effect_id in settings.candidates:
        e = EFFECTS[effect_id]
        reason = e.applies(design)
        if reason is None and not e.touches & kinds:
            reason = f"no measurement of a kind it changes ({', '.join(sorted(e.touches))})"
        if reason is not None:
            out[effect_id] = reason
    return out


def _try(fitter: _Fitter, current: ModelFit, effect_id: str) -> Candidate:
    """The current model plus one effect, only the new effect's parameters fitted (screening)."""
    try:
        fit = fitter.fit(current.effects + (effect_id,), current.values, held=frozenset(current.values))
    except MrvalveError as exc:
        return Candidate(effect_id, None, -math.inf, f"could not be fitted: {exc}")
    fit = replace(fit, intervals={**fit.intervals, **current.intervals})  # held: as fitted before
    return Candidate(effect_id, fit, current.bic - fit.bic)


def _polished(fitter: _Fitter, current: ModelFit, screened: Candidate) -> Candidate:
    """The chosen candidate with every parameter of the model refitted together."""
    try:
        fit = fitter.fit(screened.fit.effects, screened.fit.values)
    except MrvalveError:
        return screened
    return screened if fit.bic > screened.fit.bic else Candidate(screened.id, fit, current.bic - fit.bic)


def _verdict(baseline: ModelFit, final: ModelFit, rounds: list[Round]) -> str:
    if not final.effects:
        if baseline.at_noise:
            return f"the model agrees with the data within the noise (gap {baseline.gap:.2f} σ): no effect is missing"
        return (f"no effect in the library explains the gap significantly (gap {baseline.gap:.2f} σ, "
                f"{len(baseline.regions)} systematic regions)")
    named = []
    for r in rounds:
        if r.chosen:
            alt = f" (indistinguishable here from {', '.join(r.alternatives)})" if r.alternatives else ""
            named.append(f"{r.chosen}{alt}")
    text = f"missing: {', '.join(named)}; the gap shrank from {baseline.gap:.2f} σ to {final.gap:.2f} σ"
    if final.regions:
        text += f"; {len(final.regions)} systematic regions remain"
    return text


# -- fitting -------------------------------------------------------------------------------------
class _Fitter:
    """Fits a model (a tuple of effect ids) to the measurements; caches the baseline predictions."""

    def __init__(self, forward: Forward, design: Design, free: tuple[FreeParameter, ...]):
        self.forward = forward
        self.design = design
        self.free = free
        self.data = [observed(m) for m in forward.measurements]
        self.noise = tuple(measurement_noise(m) for m in forward.measurements)
        self.order = [np.argsort(abscissa(m), kind="stable") for m in forward.measurements]
        self._fixed: dict[int, np.ndarray] | None = None

    def parameters(self, effects: tuple[str, ...]) -> list[tuple[str, Parameter]]:
        out = [(f.key, f.parameter(self.design.raw)) for f in self.free]
        for effect_id in effects:
            out.extend((f"{effect_id}.{p.name}", p) for p in EFFECTS[effect_id].parameters)
        return out

    def configured(self, effects: tuple[str, ...], values: dict[str, float]) -> dict:
        raw = copy.deepcopy(self.design.raw)
        for f in self.free:
            raw = set_key(raw, f.key, values[f.key])
        for effect_id in effects:
            e = EFFECTS[effect_id]
            raw = e.configured(raw, {p.name: values[f"{effect_id}.{p.name}"] for p in e.parameters}, self.design)
        raw.pop("reconcile", None)
        return raw

    def touched(self, effects: tuple[str, ...]) -> list[int]:
        if self.free:
            return list(range(len(self.data)))
        kinds = set().union(*(EFFECTS[e].touches for e in effects)) if effects else set()
        return [k for k, m in enumerate(self.forward.measurements) if m.kind in kinds]

    def fixed(self) -> dict[int, np.ndarray]:
        """Predictions of the unmodified config, for measurements a model's effects do not touch (which
        happens only without free parameters: those touch every measurement)."""
        if self._fixed is None:
            self._fixed = self.forward.predict(self.configured((), {}))
        return self._fixed

    def fit(self, effects: tuple[str, ...], start: dict[str, float] | None = None,
            held: frozenset[str] = frozenset()) -> ModelFit:
        """Fit the parameters of `effects` (and the free ones), starting from `start`; `held` ones stay there."""
        start = start or {}
        every = self.parameters(effects)
        params = [(name, p) for name, p in every if name not in held]
        touched = self.touched(effects)
        held_values = {name: start[name] for name in held if name in start}
        x0 = np.array([p.to_fit(start.get(name, p.initial)) for name, p in params])
        if params:
            x, jac, cost = self._least_squares(effects, params, touched, x0, held_values)
        else:
            x, jac, cost = x0, np.zeros((0, 0)), math.nan
        values = {**held_values, **{name: p.from_fit(u) for (name, p), u in zip(params, x, strict=True)}}
        values = {name: values[name] for name, _ in every}
        raw = self.configured(effects, values)
        predictions = dict(self.fixed()) if len(touched) < len(self.data) else {}
        if touched:
            predictions.update(self.forward.predict(raw, touched))
        intervals = _intervals(params, x, jac, cost, touched, self.data)
        intervals = {name: intervals.get(name, (values[name], values[name])) for name, _ in every}
        return self._model(effects, values, intervals, raw, predictions)

    def _least_squares(self, effects, params, touched, x0, held_values):
        lower = np.array([p.fit_bounds[0] for _, p in params])
        upper = np.array([p.fit_bounds[1] for _, p in params])
        sizes = [len(self.data[k]) for k in touched]

        def whitened(x: np.ndarray) -> np.ndarray:
            values = {**held_values, **{name: p.from_fit(u) for (name, p), u in zip(params, x, strict=True)}}
            try:
                pred = self.forward.predict(self.configured(effects, values), touched)
            except MrvalveError:
                return np.full(sum(sizes), FAILED_RESIDUAL)
            return np.concatenate([(pred[k] - self.data[k]) / self.noise[k] for k in touched])

        best = None
        expensive = self._expensive(effects, touched)
        starts = _starts(x0, lower, upper, expensive=expensive)
        if len(x0) == 1:  # a coarse scan first: one-parameter effects are often far from their initial guess
            grid = starts + [np.array([u]) for u in np.linspace(lower[0], upper[0], 4 if expensive else 7)]
            starts = [min(grid, key=lambda x: float(np.sum(whitened(x) ** 2)))]  # ties keep the given start
        for start in starts:
            res = least_squares(whitened, start, bounds=(lower, upper), x_scale="jac", diff_step=1e-4,
                                max_nfev=(12 if expensive else 30) * len(x0), xtol=1e-6, ftol=1e-8)
            if best is None or res.cost < best.cost:
                best = res
        return best.x, best.jac, float(best.cost)

    def _expensive(self, effects, touched) -> bool:
        """True when a prediction needs new field solutions (eddy-current runs or tables)."""
        kinds = {self.forward.measurements[k].kind for k in touched}
        transient = "eddy_currents" in effects or self.forward.base.raw.get("response", {}).get("model") == "transient"
        return bool(kinds & STEPS) and transient or any(EFFECTS[e].magnetic for e in effects)

    def _model(self, effects, values, intervals, raw, predictions) -> ModelFit:
        names = self.design.geometry.coils
        coil_names = tuple(c.name for c in names)
        datasets = []
        n_total, bic = 0, 0.0
        for k, m in enumerate(self.forward.measurements):
            pred = predictions[k]
            residual = pred - self.data[k]
            n = len(residual)
            rss = max(float(np.sum(residual**2)), (1e-12 * self.noise[k]) ** 2 * n)
            bic += n * math.log(rss / n)
            n_total += n
            regions = tuple(systematic_regions(m, pred, self.noise[k], coil_names))
            datasets.append(DatasetFit(m.label, m.kind, pred, gap(residual, self.noise[k], self.order[k]), regions))
        k_params = len(values)
        return ModelFit(effects, values, intervals, raw, tuple(datasets), bic + k_params * math.log(n_total),
                        k_params)


def _starts(x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, expensive: bool) -> list[np.ndarray]:
    """Starting points: the given one and, for cheap models, two more inside the bounds."""
    x0 = np.clip(x0, lower, upper)
    if expensive:
        return [x0]
    return [x0, lower + 0.2 * (upper - lower), lower + 0.8 * (upper - lower)]


def _intervals(params, x, jac, cost, touched, data) -> dict[str, tuple[float, float]]:
    """95 % intervals from the Jacobian of the whitened residuals, scaled by the reduced χ²."""
    out: dict[str, tuple[float, float]] = {}
    if not params:
        return out
    n = sum(len(data[k]) for k in touched)
    dof = max(n - len(params), 1)
    scale = 2.0 * cost / dof
    cov = np.linalg.pinv(jac.T @ jac) * scale
    for j, (name, p) in enumerate(params):
        sd = math.sqrt(max(cov[j, j], 0.0))
        lo, hi = p.fit_bounds
        a, b = max(x[j] - CI_Z * sd, lo), min(x[j] + CI_Z * sd, hi)
        out[name] = (p.from_fit(a), p.from_fit(b))
    return out
