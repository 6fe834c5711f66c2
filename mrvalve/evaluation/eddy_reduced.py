"""A reduced eddy-current response: a Foster network fitted to one current step of the transient solver.

Physics
-------
For a current-driven coil the fields and eddy currents depend on its
ampere-turns u = N·i only, not on its resistance, supply or wire. The
transient solver (magnetics/transient.py) is run once per geometry and
stepped coil with an ideal current step to the design's operating
ampere-turns (the other coils open: behind their flyback diodes they carry
no current, ≤ 4e-5 of the driven one's in the solver). The coil's flux per
turn φ = λ/N and the gap field (mean |H| over the active segments) are
fitted on one fixed set of real poles (the diffusion modes, POLES_PER_DECADE
per decade from TAU_MIN to FIT_DURATION/4),

    y(t) = y∞·(1 − Σ_j a_j·e^(−t/τ_j)),

by least squares on the run's samples: for the flux a_j ≥ 0 (a driving-point
response) and y∞ free; for the field a_j of either sign (it starts with a
diffusion delay) and y∞ the static field at the step's current. In state
form, with one low-pass state per pole, τ_j·ż_j = u − z_j,

    y = g·((1 − Σa_j)·u + Σ a_j·z_j),   g = y∞/u_fit   (per ampere-turn).

A voltage-driven coil then obeys e = R·i + N·dφ/dt with u = N·i: a linear
ODE in (i, z_1…z_n), solved in closed form (eigen-decomposition), for any
turns, loop resistance and supply voltage. The gap |H| follows from the same
states; its profile (for the pressure) is the table's at the current whose
static field equals it. A fit is kept by `fit_key` (grid, σ, materials, the
winding's place per turn, the stepped coil and — unless every material is
linear — the ampere-turns), in memory and optionally on disk (`FitStore`).

Where it approximates
---------------------
Saturation makes the normalised response depend on the amplitude: on the
thesis' dual-coil valve the small coil's field t95 after a current step is
681 / 614 / 513 ms at ½×, 1× and 2× its operating ampere-turns. The fit is
therefore made at the stepped coil's operating ampere-turns and is reused
only at the same ampere-turns (rounded to AMPERE_TURN_DIGITS) unless every
material is linear; the voltage-driven current then rises to its final value
through lower ampere-turns, which the fit does not see. On that valve the
small coil's current is at 63 % after 28 µs and the reduced times are within
2 % of the solver's; the large coil's current takes 63 ms, while the field
rises, and its reduced times are off by up to 19 % (current t63) and 9 %
(field t95). `ReducedStep.deficit`, the mean shortfall of the current below
its steady value during the field's rise (0.07 and 0.21 there), tells the two
apart: above MAX_DEFICIT `reduced_step` returns None and the caller runs the
solver. Steps of several coils at once are not reduced either (saturation
couples the coils).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.optimize import nnls

from ..base.errors import MrvalveError
from ..base.risetime import LEVELS, first_crossing
from ..design.model import Design
from ..io.store import KeyedStore, key_of, savez
from ..magnetics.transient import TransientModel, TransientResult

FIT_DURATION = 4.0  # s of the fitting run: its slowest pole, FIT_DURATION / 4, has decayed to 2 % by its end
FIT_FIRST_STEP = 1e-7  # s: resolves the leakage-inductance rise of the voltage-driven current (from a few µs)
FIT_FAST_RATIO = 1.25  # step growth up to FIT_KNEE ...
FIT_KNEE = 0.01  # s
FIT_SLOW_RATIO = 1.08  # ... and after it, where the field's 63 % / 95 % times lie (110 steps in all over 4 s)
FIT_NEWTON_TOLERANCE = 1e-6  # ‖∇Φ‖/‖b‖ per step: the fitted times as at the solver's 1e-8, ~40 % fewer Newton
POLES_PER_DECADE = 4
TAU_MIN = 1e-7  # s, fastest pole (the fitting run's first step)
FIT_RTOL = 0.01  # largest deviation of a fitted normalised step response from the run's (error when above)
SAMPLES = 1500  # output samples of a reduced step (geometric in t, plus t = 0)
RIDGE = 1e-4  # of the signed (field) fit, relative to the weighted samples
MAX_DEFICIT = 0.1  # largest `ReducedStep.deficit` of a saturating valve's reduced step (module text)
AMPERE_TURN_DIGITS = 4  # significant digits of the fitting ampere-turns in the cache key


@dataclass(frozen=True)
class Foster:
    """One output's normalised current-step response 1 − Σ a_j e^(−t/τ_j) and its steady gain (per A-turn)."""

    gain: float  # output per ampere-turn at steady state (Wb for flux per turn, A/m per A-turn for |H|)
    residues: np.ndarray  # a_j ≥ 0, on `EddyFit.taus`
    error: float  # largest |fit − run| of the normalised response

    def step(self, taus: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The normalised step response on `t` (s)."""
        return 1.0 - np.exp(-np.asarray(t)[:, None] / taus[None, :]) @ self.residues


@dataclass(frozen=True)
class EddyFit:
    """The reduced model of one geometry for a current step on `coil` at `ampere_turns` (A-turn)."""

    coil: str
    ampere_turns: float
    taus: np.ndarray  # s, shared poles
    flux: Foster  # flux per turn of the stepped coil (Wb per A-turn)
    field: Foster  # gap active-mean |H| (A/m per A-turn)
    key: str  # geometry key (see `fit_key`)


@dataclass(frozen=True)
class ReducedStep:
    """A voltage step of one coil through the reduced model (arrays on `t`, s)."""

    t: np.ndarray
    current: np.ndarray  # A
    flux_linkage: np.ndarray  # Wb-turn
    gap_h: np.ndarray  # A/m, active-segment mean, normalised to the table's steady value
    steady_current: float  # A, V/R
    progress: np.ndarray  # normalised field progress (0 → 1)

    @property
    def deficit(self) -> float:
        """The mean shortfall 1 − i/i∞ of the current while the field rises (weighted by its progress).

        The fit is made at the steady ampere-turns; the larger this, the more of
        the field's rise happens at lower ones (see MAX_DEFICIT).
        """
        rise = np.diff(np.clip(self.progress, 0.0, 1.0))
        short = 1.0 - 0.5 * (self.current[1:] + self.current[:-1]) / self.steady_current
        return float(np.sum(rise * short))


def poles(duration: float = FIT_DURATION) -> np.ndarray:
    """The fixed pole grid τ_j (s): POLES_PER_DECADE per decade from TAU_MIN to duration/4."""
    n = int(math.floor(math.log10(duration / 4 / TAU_MIN) * POLES_PER_DECADE)) + 1
    return TAU_MIN * 10.0 ** (np.arange(n) / POLES_PER_DECADE)


def fit_key(model: TransientModel, coil: str, ampere_turns: float | None) -> str:
    """Key of a fit: the model's grid, σ, materials and winding layout, the stepped coil and (when some
    material saturates) its ampere-turns to AMPERE_TURN_DIGITS. Turns, wire and supply are not in it."""
    fd = model.fd
    h = hashlib.sha256()
    for a in (fd.grid.r, fd.grid.z, model.conductivity, fd.cells.index, fd.region_index):
        h.update(np.ascontiguousarray(a).tobytes())
    k = _coil_index(model, coil)
    turns = fd.geometry.coils[k].turns
    h.update(np.ascontiguousarray(model.loads[:, k] / turns).tobytes())  # the winding's place, per turn
    h.update(json.dumps([_material_key(m) for m in fd.cells.materials]).encode())
    amp = "linear" if ampere_turns is None else f"{ampere_turns:.{AMPERE_TURN_DIGITS}g}"
    h.update(f"{coil}|{amp}|{FIT_DURATION}|{FIT_SLOW_RATIO}|{FIT_KNEE}|{POLES_PER_DECADE}".encode())
    return key_of(h.hexdigest())


def _material_key(material) -> list:
    return [material.name, material.mu_r, repr(material.bh_points)]


def is_linear(material) -> bool:
    """Whether a material's reluctivity is constant (no B–H curve)."""
    return material.bh_points is None


def all_linear(model: TransientModel) -> bool:
    """Whether every material of the model has a constant permeability (then the fit holds at any amplitude)."""
    return all(is_linear(m) for m in model.fd.cells.materials)


def fit_times(duration: float = FIT_DURATION) -> np.ndarray:
    """Sample times (s) of the fitting run: steps from FIT_FIRST_STEP growing by FIT_FAST_RATIO up to
    FIT_KNEE, then by FIT_SLOW_RATIO, the whole sequence scaled to end on `duration`."""
    t, h = [0.0], FIT_FIRST_STEP
    while t[-1] < duration:
        t.append(t[-1] + h)
        h *= FIT_FAST_RATIO if t[-1] < FIT_KNEE else FIT_SLOW_RATIO
    return np.array(t) * (duration / t[-1])


def fit_eddy(model: TransientModel, coil: str, ampere_turns: float, *, times: np.ndarray | None = None) -> EddyFit:
    """Fit the reduced model from one current step of `coil` to `ampere_turns` (A-turn), other coils open.

    `times` (s) are the run's samples, default `fit_times()`.
    """
    k = _coil_index(model, coil)
    turns = model.fd.geometry.coils[k].turns
    t = fit_times() if times is None else np.asarray(times, dtype=float)
    newton = replace(model.fd.settings.newton, tolerance=FIT_NEWTON_TOLERANCE)
    run = model.step({}, float(t[-1]), currents={coil: ampere_turns / turns}, idle="open", times=t, newton=newton)
    return fit_run(run, model, coil, ampere_turns, key=fit_key(model, coil, None if all_linear(model)
                                                                 else ampere_turns))


def fit_run(run: TransientResult, model: TransientModel, coil: str, ampere_turns: float, key: str = "") -> EddyFit:
    """The Foster fit of a current-step run (see the module text)."""
    k = _coil_index(model, coil)
    turns = model.fd.geometry.coils[k].turns
    taus = poles(float(run.t[-1]))
    flux = _fit(run.t, run.flux_linkage[:, k] / turns, taus, ampere_turns)
    field = _fit(run.t, run.gap_h_active, taus, ampere_turns, signed=True, final=run.steady_gap_h)
    return EddyFit(coil, float(ampere_turns), taus, flux, field, key)


def _fit(t: np.ndarray, y: np.ndarray, taus: np.ndarray, amplitude: float, signed: bool = False,
         final: float | None = None) -> Foster:
    """Least squares of y(t) = c0 − Σ c_j e^(−t/τ_j) on the samples t > 0, each weighted by its share of log t.

    c0 is `final` when given (the static value the run settles to), else fitted too.
    c_j ≥ 0 (NNLS) unless `signed`: a coil's own flux is a driving-point response (positive
    residues), the gap field behind the steel is not (it starts with a diffusion delay).
    """
    sel = t > 0
    ts, ys = t[sel], y[sel]
    scale = float(np.max(np.abs(ys)))
    if scale == 0.0:
        return Foster(0.0, np.zeros(len(taus)), 0.0)
    w = np.sqrt(np.gradient(np.log(ts)))
    decay = np.exp(-ts[:, None] / taus[None, :])
    pinned = final is not None
    basis = (-decay if pinned else np.column_stack([np.ones_like(ts), -decay])) * w[:, None]
    target = ((ys - final) if pinned else ys) / scale * w
    if signed:  # ridge-regularised, so the ill-conditioned exponential basis gives no huge cancelling pairs
        ridge = RIDGE * np.eye(basis.shape[1])
        if not pinned:
            ridge[0, 0] = 0.0
        coef = np.linalg.lstsq(np.vstack([basis, ridge]), np.concatenate([target, np.zeros(len(ridge))]),
                               rcond=None)[0]
    else:
        coef, _ = nnls(basis, target)
    if pinned:
        coef = np.concatenate([[final / scale], coef])
    final = coef[0]
    if final <= 0.0:
        raise MrvalveError("the eddy-current fit found no steady response")
    residues = coef[1:] / final
    error = float(np.max(np.abs(1.0 - np.exp(-ts[:, None] / taus[None, :]) @ residues - ys / scale / final)))
    if error > FIT_RTOL:
        raise MrvalveError(f"the reduced eddy-current model fits its run only within {error:.2%}")
    return Foster(float(final * scale / amplitude), residues, error)


def voltage_step(fit: EddyFit, turns: int, resistance: float, voltage: float, duration: float) -> ReducedStep:
    """The coil's voltage step through the fitted network: e = R·i + N·dφ/dt, closed form.

    `resistance` (Ω) is the whole loop, `voltage` (V) the supply, `duration` (s) the run.
    """
    taus, a = fit.taus, fit.flux.residues
    g = fit.flux.gain  # Wb per A-turn
    leak = max(1.0 - float(a.sum()), 1e-9)
    l0 = turns * turns * g * leak  # H, instantaneous (leakage) inductance
    n = len(taus)
    system = np.zeros((n + 1, n + 1))
    # L0·di/dt = e − R·i − N·g·Σ a_j (N·i − z_j)/τ_j
    system[0, 0] = (-resistance - turns * turns * g * float(np.sum(a / taus))) / l0
    system[0, 1:] = turns * g * a / taus / l0
    system[1:, 0] = turns / taus
    system[1:, 1:] = np.diag(-1.0 / taus)
    i_end = voltage / resistance
    x_end = np.concatenate([[i_end], np.full(n, turns * i_end)])
    t = np.concatenate([[0.0], np.geomspace(min(1e-8, TAU_MIN / 100), duration, SAMPLES)])
    x = x_end[None, :] + _exp_apply(system, t, -x_end)
    i, z = x[:, 0], x[:, 1:]
    u = turns * i
    phi = g * (leak * u + z @ a)
    b = fit.field.residues
    progress = ((1.0 - b.sum()) * u + z @ b) / (turns * i_end)
    return ReducedStep(t, i, turns * phi, progress * fit.field.gain * turns * i_end, i_end, progress)


def _exp_apply(system: np.ndarray, t: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """exp(system·t)·x0 for every t, by eigen-decomposition (the network's modes are real and decaying)."""
    values, vectors = np.linalg.eig(system)
    coeff = np.linalg.solve(vectors, x0)
    out = (np.exp(np.outer(t, values)) * coeff[None, :]) @ vectors.T
    if np.max(np.abs(out.imag)) > 1e-9 * max(np.max(np.abs(out.real)), 1e-300):
        raise MrvalveError("the reduced eddy-current network has oscillating modes")
    return out.real


def level_times(t: np.ndarray, progress: np.ndarray) -> tuple[float, float]:
    """(t63, t95) in s of a normalised progress signal."""
    return tuple(first_crossing(t, progress, level) for level in LEVELS[:2])


class FitStore:
    """Fits by key, in memory and (with a `folder`) as ``<key>.npz`` files; one instance per run or study."""

    def __init__(self, folder: str | Path | None = None):
        self.folder = None if folder is None else Path(folder)
        self.fits: dict[str, EddyFit] = {}
        self.made = 0  # fits computed by this store

    def get(self, model: TransientModel, coil: str, ampere_turns: float) -> EddyFit:
        """The fit for a current step of `coil` to `ampere_turns` (A-turn): kept, read or made."""
        key = fit_key(model, coil, None if all_linear(model) else ampere_turns)
        if key in self.fits:
            return self.fits[key]
        fit = self._load(key, coil)
        if fit is None:
            fit = fit_eddy(model, coil, ampere_turns)
            self.made += 1
            self._save(fit)
        self.fits[key] = fit
        return fit

    def _load(self, key: str, coil: str) -> EddyFit | None:
        if self.folder is None:
            return None

        def load(path: Path) -> EddyFit:
            with np.load(path) as d:
                return EddyFit(coil, float(d["ampere_turns"]), d["taus"],
                               Foster(float(d["flux_gain"]), d["flux_residues"], float(d["flux_error"])),
                               Foster(float(d["field_gain"]), d["field_residues"], float(d["field_error"])), key)

        return KeyedStore(self.folder, ".npz").read(key, load)

    def _save(self, fit: EddyFit) -> None:
        if self.folder is None:
            return
        KeyedStore(self.folder, ".npz").write(fit.key, lambda tmp: savez(
            tmp, ampere_turns=fit.ampere_turns, taus=fit.taus, flux_gain=fit.flux.gain,
            flux_residues=fit.flux.residues, flux_error=fit.flux.error, field_gain=fit.field.gain,
            field_residues=fit.field.residues, field_error=fit.field.error))


def reduced_step(store: FitStore, model: TransientModel, design: Design, voltages: Mapping[str, float],
                 duration: float) -> ReducedStep | None:
    """One coil's voltage step through the reduced model.

    None for a step of several coils, and for a saturating valve whose current
    rises through much lower ampere-turns than the fit's while the field moves
    (`ReducedStep.deficit` above MAX_DEFICIT): the caller runs the solver then.
    """
    if len(voltages) != 1:
        return None
    (coil, voltage), = voltages.items()
    c = design.geometry.coils[_coil_index(model, coil)]
    loop = c.resistance + c.source_resistance
    fit = store.get(model, coil, c.turns * voltage / loop)
    step = voltage_step(fit, c.turns, loop, float(voltage), duration)
    return step if all_linear(model) or step.deficit <= MAX_DEFICIT else None


def _coil_index(model: TransientModel, coil: str) -> int:
    names = [c.name for c in model.fd.geometry.coils]
    if coil not in names:
        raise MrvalveError(f"no coil named {coil!r} (coils: {', '.join(names)})")
    return names.index(coil)
