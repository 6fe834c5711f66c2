"""The optimiser (`mrvalve optimise CONFIG --coils N`): search a template's design variables under the requirements.

`run_optimisation` returns a plain `OptimisationResult` and writes best.yaml,
report.md, report.json and history.csv; `mrvalve.plots.optimise` draws the
figures. One concept per module, each documenting its part of the semantics:

- `spec`: the ``optimise:`` section: variables (config units) and objectives;
- `coils`: the config for ``--coils N`` and each design's table current grid;
- `study`: the N-coil config with its spec, and the config of one design;
- `search`: differential evolution or NSGA-II, seeded and reproducible;
- `result`: the result, the best score so far and the Pareto set;
- `report`: the files of a run.

>>> from mrvalve.studies.optimise import DEFAULT_BUDGET
>>> DEFAULT_BUDGET  # design evaluations of a search unless --budget says otherwise
400
"""

from .coils import coils_for, table_currents
from .report import summary_text, write_outputs
from .result import OptimisationResult, ParetoMember, best_so_far, converged, dominates, pareto_set
from .search import DEFAULT_BUDGET, de_settings, nsga_population, run_optimisation
from .spec import Objective, OptimiseSpec, Variable, key_path_problem
from .study import Study, best_config, load_study

__all__ = [
    "DEFAULT_BUDGET", "Objective", "OptimisationResult", "OptimiseSpec", "ParetoMember", "Study", "Variable",
    "best_config", "best_so_far", "coils_for", "converged", "de_settings", "dominates", "key_path_problem",
    "load_study", "nsga_population", "pareto_set", "run_optimisation", "summary_text", "table_currents",
    "write_outputs",
]
