"""The evaluator: a design and its lookup table → ΔP(Q), blocking, step responses, requirements and score.

>>> from mrvalve.design import load_design
>>> from mrvalve.evaluation import eval_spec
>>> [state.name for state in eval_spec(load_design("configs/dual_coil_051.yaml")).states]
['off', 'small', 'large', 'all']
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "Evaluation": "evaluate", "StateResult": "evaluate",
    "CoilStep": "stepmodel", "StepModel": "stepmodel", "step_model": "stepmodel",
    "EvalSpec": "spec", "eval_spec": "spec", "FluidSpec": "spec", "HydraulicsSpec": "spec", "ResponseSpec": "spec",
    "Requirement": "spec",
    "evaluation_summary": "report", "evaluation_text": "report",
    "check_requirements": "requirements", "score": "requirements",
    "StepResponse": "response", "step_response": "response",
    "simulate_step": "transient", "eddy_current_model": "transient",
    "gap_annulus": "gap",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "StepModel", "step_model",
    "check_requirements", "CoilStep", "eddy_current_model", "eval_spec", "EvalSpec", "Evaluation",
    "evaluation_summary", "evaluation_text", "FluidSpec", "gap_annulus", "HydraulicsSpec", "Requirement",
    "ResponseSpec", "score", "simulate_step", "StateResult", "step_response", "StepResponse",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .evaluate import Evaluation, StateResult
    from .gap import gap_annulus
    from .report import evaluation_summary, evaluation_text
    from .requirements import check_requirements, score
    from .response import StepResponse, step_response
    from .spec import EvalSpec, FluidSpec, HydraulicsSpec, Requirement, ResponseSpec, eval_spec
    from .stepmodel import CoilStep, StepModel, step_model
    from .transient import eddy_current_model, simulate_step
