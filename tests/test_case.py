"""The config parsed once into a `Case`, and the step model chosen once from its response section."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest
import shipped
import yaml

from mrvalve.base.errors import ConfigError, MrvalveError
from mrvalve.case import case_from_dict, load_case
from mrvalve.design.parser import load_design
from mrvalve.evaluation.gap import gap_annulus
from mrvalve.evaluation.spec import ResponseSpec, eval_spec
from mrvalve.evaluation.stepmodel import LumpedSteps, ReducedSteps, TransientSteps, named_step_model, step_model
from mrvalve.system.spec import system_spec
from mrvalve.tables.grid import current_axes


def test_a_case_holds_the_specs_its_parsers_give():
    design = load_design(shipped.MR4S4)
    case = load_case(shipped.MR4S4)
    spec = eval_spec(design)
    assert case.evaluation.states == spec.states and case.evaluation.requirements == spec.requirements
    np.testing.assert_array_equal(case.evaluation.hydraulics.flows, spec.hydraulics.flows)
    assert [a.tolist() for a in case.axes] == [a.tolist() for a in current_axes(design)]
    assert case.system == system_spec(design)  # the config has a strut: section
    assert case.annulus == gap_annulus(design, case.evaluation.hydraulics.extra_length)
    assert isinstance(case.response, LumpedSteps) and case.probe == design.geometry.probes[0].name


def _mr4s4() -> dict:
    return yaml.safe_load(shipped.MR4S4.read_text())


def test_the_system_is_parsed_when_asked_or_when_the_config_has_its_sections():
    raw = {k: v for k, v in _mr4s4().items() if k not in ("strut", "vehicle", "ride")}
    assert case_from_dict(raw).system is None
    defaults = case_from_dict(raw, system=True).system
    assert defaults is not None and defaults.defaults == ("strut", "vehicle")
    assert load_case(shipped.MR4S4, system=False).system is None


def test_a_mistake_names_the_file_line_and_key(tmp_path):
    raw = copy.deepcopy(_mr4s4())
    raw["strut"]["large"]["polytropic_index"] = 1.6
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    with pytest.raises(ConfigError) as err:
        load_case(path)
    assert err.value.key == "strut.large.polytropic_index"
    assert str(err.value).startswith(f"{path}:")
    assert str(err.value).split(":")[1].isdigit()  # the line of the key


@pytest.mark.parametrize(("response", "kind"), [
    (ResponseSpec(), LumpedSteps),
    (ResponseSpec(model="transient"), TransientSteps),
    (ResponseSpec(model="transient", reduced=True), ReducedSteps),
])
def test_one_step_model_per_response_section(response, kind):
    model = step_model(response)
    assert type(model) is kind
    assert model.name == response.model and model.label
    assert model.eddy_currents == (response.model == "transient")
    assert model.steady_only == (response.model == "transient")


def test_the_command_line_name_overrides_the_config_and_keeps_reduced():
    reduced = ResponseSpec(model="transient", reduced=True)
    assert isinstance(named_step_model(None, reduced), ReducedSteps)
    assert isinstance(named_step_model("lumped", reduced), LumpedSteps)
    assert isinstance(named_step_model("transient", replace(reduced, model="lumped")), ReducedSteps)
    with pytest.raises(MrvalveError, match="unknown response model 'fast'"):
        named_step_model("fast", ResponseSpec())


def test_a_case_response_option_picks_the_step_model():
    assert isinstance(load_case(shipped.MR4S4, response="transient").response, TransientSteps)
    assert np.isfinite(load_case(shipped.MR4S4).annulus.gap)
