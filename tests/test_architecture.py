"""The package's import rules: layers import only downwards, no module imports itself back, studies and
reconcile stay apart, and the command line starts without the heavy libraries.

Layers, lowest first (a module may import its own layer and those below it):
base (units, errors, version, threads, risetime, hermite, exports) → io (files, stores, CSV and YAML readers,
key paths) → materials (magnetic materials, wires), geometry → magnetics → design (Design, its parser, solve)
→ tables → hydraulics → evaluation → system → case → studies | reconcile → plots → cli.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
import shipped

PACKAGE = shipped.ROOT / "mrvalve"
LAYERS = {
    "base": 0,
    "io": 1,
    "materials": 2, "geometry": 2,
    "magnetics": 3,
    "design": 4,
    "tables": 5,
    "hydraulics": 6,
    "evaluation": 7,
    "system": 8,
    "case": 9,
    "studies": 10, "reconcile": 10,
    "plots": 11,
    "cli": 12, "__main__": 12,
}
APART = {("studies", "reconcile"), ("reconcile", "studies")}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The mrvalve modules `path` imports, at any depth of the file (lazy imports inside functions count)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "mrvalve":
                continue
            for alias in node.names:
                candidate = f"{module}.{alias.name}"
                out.add(candidate if _exists(candidate) else module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "mrvalve")
    return out - {name}


def _exists(module: str) -> bool:
    rel = Path(*module.split(".")[1:])
    return (PACKAGE / rel).with_suffix(".py").exists() or (PACKAGE / rel / "__init__.py").exists()


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


GRAPH = {_module_name(p): _imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def test_every_module_has_a_layer():
    assert {_layer(m) for m in GRAPH} - {"__init__"} <= set(LAYERS)


@pytest.mark.parametrize("module", sorted(m for m in GRAPH if _layer(m) != "__init__"))
def test_imports_go_down_the_layers(module):
    mine = _layer(module)
    wrong = []
    for target in sorted(GRAPH[module]):
        theirs = _layer(target)
        if theirs == mine:
            continue
        if theirs == "__init__" or LAYERS[theirs] > LAYERS[mine] or (mine, theirs) in APART:
            wrong.append(f"{module} ({mine}) imports {target} ({theirs})")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycles():
    """Tarjan's strongly connected components over the module graph: every one must be a single module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH.get(v, ()):
            if w not in GRAPH:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_the_command_line_starts_without_heavy_libraries():
    """`mrvalve --help` imports neither scipy nor matplotlib nor pandas (they load inside the commands)."""
    code = ("import sys; from mrvalve.cli import app; "
            "print(' '.join(m for m in ('scipy', 'matplotlib', 'pandas', 'dask', 'pymoo', 'shapely') "
            "if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert loaded == []


def test_the_public_api_names_exist():
    """Every name in `mrvalve.__all__` loads from the module the package says defines it."""
    import mrvalve

    assert sorted(mrvalve.__all__) == sorted(["__version__", *mrvalve._WHERE])
    for name in mrvalve.__all__:
        assert getattr(mrvalve, name) is not None, name


def test_no_public_name_is_shadowed_by_a_subpackage():
    """A top-level name is never also a subpackage: once `mrvalve.reconcile.measured` is imported, the
    attribute `mrvalve.reconcile` is the subpackage, so a function of that name would turn into a module
    (`from mrvalve import reconcile` then called a module)."""
    import pkgutil

    import mrvalve

    for package in [mrvalve, *_subpackages()]:
        modules = {m.name for m in pkgutil.iter_modules(package.__path__)}
        assert not modules & set(package.__all__), (package.__name__, modules & set(package.__all__))
    code = ("import mrvalve.reconcile.measured, mrvalve; "
            "from mrvalve import run_reconcile; print(callable(run_reconcile))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "True"


def _subpackages() -> list:
    import importlib

    inits = sorted(PACKAGE.rglob("__init__.py"))
    return [importlib.import_module(_module_name(p)) for p in inits if p.parent != PACKAGE]


def test_every_subpackage_says_what_it_exports():
    """Each subpackage has a docstring and an `__all__` whose every name loads (lazily where the package
    keeps a `_WHERE` map, which must then list exactly the names of `__all__`)."""
    for package in _subpackages():
        assert package.__doc__, package.__name__
        assert package.__all__, package.__name__
        if hasattr(package, "_WHERE"):
            assert sorted(package.__all__) == sorted(package._WHERE), package.__name__
        for name in package.__all__:
            assert getattr(package, name) is not None, f"{package.__name__}.{name}"


def _modules_using(predicate) -> set[str]:
    """The package modules whose syntax tree has a node for which `predicate(node)` holds."""
    return {_module_name(p) for p in sorted(PACKAGE.rglob("*.py"))
            if any(predicate(node) for node in ast.walk(ast.parse(p.read_text())))}


def test_one_home_for_csv_files_and_for_saving_figures():
    """The `csv` module is used in io/ only (io/csvtable.py: one reader, one writer), and `savefig` is called in
    the one save path, `plots.figure.finish_figure` (one dpi, one layout)."""
    def imports_csv(node) -> bool:
        return (isinstance(node, ast.Import) and any(a.name == "csv" for a in node.names)) or (
            isinstance(node, ast.ImportFrom) and node.module == "csv")

    def saves_figure(node) -> bool:
        return isinstance(node, ast.Attribute) and node.attr == "savefig"

    assert {m for m in _modules_using(imports_csv) if not m.startswith("mrvalve.io.")} == set()
    assert _modules_using(saves_figure) == {"mrvalve.plots.figure"}


RAW_READERS = {  # the modules that may read a config as written (`Design.raw`, `ModelFit.raw`), and why
    "mrvalve.design.parser": "the parsing edge: the config → Design",
    "mrvalve.case": "the parsing edge: a config → its typed specs",
    "mrvalve.evaluation.spec": "the parsing edge: the evaluator's sections",
    "mrvalve.system.spec": "the parsing edge: strut: and vehicle:",
    "mrvalve.system.ridespec": "the parsing edge: ride:",
    "mrvalve.tables.grid": "the parsing edge: tables: (the current grid)",
    "mrvalve.studies.sweep": "a sweep varies the config by key path, then parses each point",
    "mrvalve.studies.optimise.search": "the optimiser varies the config by key path",
    "mrvalve.studies.optimise.study": "the optimiser varies the config by key path",
    "mrvalve.tables.build": "a table file keeps the config it was built from",
    "mrvalve.reconcile.fit": "reconcile: and its free key paths, parsed at the run's start",
    "mrvalve.reconcile.effects": "the reconciled-config writer (the effects as config keys)",
    "mrvalve.reconcile.report": "the reconciled-config writer",
    "mrvalve.reconcile.synthetic": "the test bench's linear-steel valve (a material change, parsed)",
    "mrvalve.plots.reconcile": "the reconciled config's model drawn on a dense grid",
}


def test_the_raw_config_is_read_only_at_the_edges():
    """Compute code takes specs: `.raw` is read only where a config is parsed, varied or written
    (RAW_READERS says why, module by module)."""
    def reads_raw(node) -> bool:
        return isinstance(node, ast.Attribute) and node.attr == "raw" and isinstance(node.ctx, ast.Load)

    readers = _modules_using(reads_raw)
    assert readers <= set(RAW_READERS), sorted(readers - set(RAW_READERS))
    assert set(RAW_READERS) <= set(GRAPH), sorted(set(RAW_READERS) - set(GRAPH))
