"""One grammar of figure columns: the names made by the evaluator, the optimiser and the ride read back alike."""

from __future__ import annotations

from mrvalve.evaluation.figures import (
    parse_column,
    renamed_column,
    requirement_column,
    ride_column,
    state_column,
    step_column,
    strut_column,
)
from mrvalve.studies.optimise.coils import renamed_column as optimiser_renamed


def test_made_names_parse_back():
    assert parse_column(step_column("small", "current_t95_ms")).where == "small"
    req = parse_column(requirement_column(3, "response_t95", "margin"))
    assert (req.scope, req.where, req.quantity, req.part) == ("requirement", "3", "response_t95", "margin")
    ride = parse_column(ride_column("D", "soft_0", "stop_contacts"))
    assert (ride.scope, ride.where, ride.quantity, ride.unit) == ("ride", "D.soft_0", "stop_contacts", "count")
    assert parse_column(strut_column("blocking_force", "lock")).where == "lock"
    assert parse_column(state_column("all", "blocking_dp", "bar")).unit == "bar"


def test_renaming_touches_only_states_and_steps():
    coils, states = {"large": "small", "small": "small"}, {"large": "small", "all": "small"}
    assert optimiser_renamed("step_large.current_t95_ms", coils, states) == "step_small.current_t95_ms"
    assert optimiser_renamed("step_all.field_t63_ms", coils, states) == "step_small.field_t63_ms"
    assert optimiser_renamed("all.blocking_dp_bar", coils, states) == "small.blocking_dp_bar"
    for kept in ("score", "gap_mm", "req0.response_t95.value", "ride.D.soft_0.stop_contacts",
                 "strut.lock.blocking_force"):
        assert optimiser_renamed(kept, coils, {"ride": "x", "strut": "x", "req0": "x"}) == kept
    assert renamed_column("step_large.current_t95_ms") == "step_large.current_t95_ms"
