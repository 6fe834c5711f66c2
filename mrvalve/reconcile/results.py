"""The results of fitting models to measurements: per dataset, per model, per candidate effect and per round."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .effects import EFFECTS
from .residuals import Gap, Region

AT_NOISE = 1.3  # normalised RMS below which (with no systematic region) the model is "within the noise"
PRACTICAL_NOISE = 1.0  # a named effect moves some prediction by at least this many σ …
PRACTICAL_SIGNAL = 0.01  # … and by at least this fraction of that signal's range


class OverBudgetError(Exception):
    """A fit stopped because the search's time budget ran out (caught by the search, never shown)."""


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
    raw: dict  # the config of this model (mm), as the reconciled config writes it (effects.config_of)
    datasets: tuple[DatasetFit, ...]
    bic: float
    parameters: int

    @property
    def gap(self) -> float:
        """RMS of the noise-normalised (robust) residuals over all points (≈ 1 at the noise level)."""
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
class Size:
    """How much a candidate moves the prediction: its largest change in σ and in fractions of the signal's
    range (each at the measurement where it is largest), and whether that is practically significant."""

    sigmas: float
    signal: float
    where: str  # the measurement of the largest change in σ
    practical: bool


@dataclass(frozen=True)
class Candidate:
    """One effect tried on top of the current model."""

    id: str
    fit: ModelFit | None
    delta_bic: float  # BIC(current) − BIC(with it); > 0 is better
    note: str = ""  # why it was skipped
    size: Size | None = None
    off: str = ""  # why it cannot count: stuck at a bound where it changes nothing that matters ("" if not)
    partner: str = ""  # the effect fitted jointly with this one (selection.py), "" for a single candidate

    @property
    def ranked(self) -> bool:
        """Whether it may be called the best of its round: fitted, not stuck at its bound, better than the
        model it was added to (ΔBIC > 0)."""
        return self.fit is not None and not self.off and self.delta_bic > 0.0

    @property
    def family(self) -> str:
        """The effect family of this candidate."""
        return EFFECTS[self.id].family_id


@dataclass(frozen=True)
class Round:
    """One round of trying every remaining effect, and the one named (if any)."""

    before: ModelFit
    candidates: tuple[Candidate, ...]  # best first
    chosen: str | None
    alternatives: tuple[str, ...]  # other families within INDISTINGUISHABLE of the chosen one
    negligible: tuple[str, ...] = ()  # significant by ΔBIC but below the practical size
    forms: tuple[tuple[str, float], ...] = ()  # (form id, ΔBIC) of the chosen family's forms, best first
    form_ties: tuple[str, ...] = ()  # other forms of the chosen family these data cannot tell from it
    partner: str | None = None  # named together with `chosen`: a pair neither of which explains the data alone
    pairs: tuple[Candidate, ...] = ()  # the pairs fitted jointly (selection.py), best first

    @property
    def named(self) -> tuple[str, ...]:
        """The effects this round named: none, the chosen one, or the chosen one and its partner."""
        return tuple(e for e in (self.chosen, self.partner) if e)

    def named_candidate(self) -> Candidate | None:
        """The candidate whose fit this round ends on: the chosen single, or the chosen pair."""
        if self.chosen is None:
            return None
        pool = self.pairs if self.partner else self.candidates
        return next(c for c in pool if c.id == self.chosen and c.partner == (self.partner or ""))


def round_of(rounds: Sequence[Round], effect_id: str) -> Round:
    """The round that named `effect_id`'s family (the final model may hold another form of it: `reformed`)."""
    family = EFFECTS[effect_id].family_id
    return next(r for r in rounds if family in {EFFECTS[e].family_id for e in r.named})
