"""The documentation is built and executed: the MkDocs site builds with zero warnings, every module's doctests
and the pages' examples pass, the README stays short with the fresh-machine commands first, and no page links
to a file that does not exist.

Each check is a function over its inputs (text, paths, modules) that returns what is wrong, so the tests at the
end can show that every check fails on a broken input.
"""

from __future__ import annotations

import doctest
import importlib
import importlib.util
import pkgutil
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_LIMIT = 12 * 1024  # bytes
FRESH_MACHINE = [
    "pip install -e . && mrvalve sweep configs/sweeps/dual_coil_gap_turns.yaml --jobs 2 --resume --plot",
    'pip install -e ".[test]" && python -m pytest -q',
]


def _have(*modules: str) -> bool:
    return all(importlib.util.find_spec(m) is not None for m in modules)


# --- the checks ------------------------------------------------------------------------------------------


def mkdocs_build(config: Path, site: Path) -> tuple[int, list[str]]:
    """Build the site with ``mkdocs build --strict`` into `site`; the exit code and every warning line."""
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(config), "--site-dir", str(site)],
        cwd=config.parent, capture_output=True, text=True, timeout=600,
    )
    lines = (run.stdout + run.stderr).splitlines()
    return run.returncode, [line for line in lines if "WARNING" in line or "ERROR" in line]


def readme_problems(text: str) -> list[str]:
    """What is wrong with the README: its size, and whether its first section holds exactly the two commands."""
    problems = []
    size = len(text.encode())
    if size > README_LIMIT:
        problems.append(f"README.md is {size} bytes, over {README_LIMIT}")
    sections = re.split(r"^## ", text, flags=re.M)
    if len(sections) < 2 or not sections[1].startswith("On a fresh machine\n"):
        return [*problems, "the first section of README.md is not 'On a fresh machine'"]
    blocks = re.findall(r"^```[a-z]*\n(.*?)^```", sections[1], flags=re.M | re.S)
    commands = [line.strip() for block in blocks for line in block.splitlines() if line.strip()]
    if commands != FRESH_MACHINE:
        problems.append(f"'On a fresh machine' holds {commands}, not exactly {FRESH_MACHINE}")
    return problems


_FENCE = re.compile(r"^(```|~~~).*?^\1", flags=re.M | re.S)
_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def broken_links(page: Path) -> list[str]:
    """The relative links (and images) of a markdown page whose target file does not exist."""
    text = _CODE.sub("", _FENCE.sub("", page.read_text(encoding="utf-8")))
    broken = []
    for target in _LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, flags=re.I) or target.startswith("#"):
            continue  # http:, https:, mailto: … and anchors within the page
        path = target.split("#", 1)[0].split("?", 1)[0]
        if path and not (page.parent / path).exists():
            broken.append(f"{page.relative_to(ROOT) if page.is_relative_to(ROOT) else page}: {target}")
    return broken


def doctest_failures(module_name: str) -> list[str]:
    """Run a module's doctests from the repository root; one line per failing example, naming the module."""
    module = importlib.import_module(module_name)
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    failures = []
    for test in finder.find(module, module_name):
        out: list[str] = []
        result = runner.run(test, out=out.append)
        if result.failed:
            failures.append(f"{test.name}: {result.failed} of {result.attempted} failed\n" + "".join(out))
    return failures


def page_doctest_failures(page: Path) -> list[str]:
    """Run the ``>>>`` examples of a markdown page as a doctest."""
    text = page.read_text(encoding="utf-8")
    test = doctest.DocTestParser().get_doctest(text, {}, str(page), str(page), 0)
    out: list[str] = []
    result = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS).run(test, out=out.append)
    return [f"{page}: {result.failed} of {result.attempted} failed\n" + "".join(out)] if result.failed else []


def _package_modules() -> list[str]:
    import mrvalve

    names = [m.name for m in pkgutil.walk_packages(mrvalve.__path__, "mrvalve.")]
    return ["mrvalve", *sorted(n for n in names if not n.endswith("__main__"))]  # __main__ runs the CLI


def _pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]


# --- the repository's documentation ---------------------------------------------------------------------


@pytest.mark.skipif(not _have("mkdocs", "mkdocstrings", "mkdocstrings_handlers.python"),
                    reason="mkdocs / mkdocstrings[python] not installed (pip install -e '.[docs]')")
def test_site_builds_strict_without_warnings(tmp_path):
    code, warnings = mkdocs_build(ROOT / "mkdocs.yml", tmp_path / "site")
    assert not warnings, "mkdocs build --strict warned:\n" + "\n".join(warnings)
    assert code == 0
    assert (tmp_path / "site" / "reference" / "evaluation" / "index.html").exists()


@pytest.mark.parametrize("module_name", _package_modules())
def test_module_doctests(module_name, monkeypatch):
    monkeypatch.chdir(ROOT)  # examples read configs/ and results/ relative to the repository
    try:
        importlib.import_module(module_name)
    except ImportError as error:  # an optional dependency (pyfemm, scikit-sparse, …) that is not installed
        pytest.skip(f"{module_name} needs {error.name or error}, not installed")
    failures = doctest_failures(module_name)
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("page", [p for p in _pages() if ">>> " in p.read_text(encoding="utf-8")],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_page_examples(page, monkeypatch):
    monkeypatch.chdir(ROOT)
    failures = page_doctest_failures(page)
    assert not failures, "\n".join(failures)


def test_readme_short_and_fresh_machine_commands_first():
    assert readme_problems((ROOT / "README.md").read_text(encoding="utf-8")) == []


def test_no_page_links_to_a_missing_file():
    broken = [b for page in _pages() for b in broken_links(page)]
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)


def test_no_path_outside_the_repository():
    pattern = re.compile(r"shared/seed|/work/|/tmp/")
    found = [f"{page.relative_to(ROOT)}:{n}" for page in _pages()
             for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1) if pattern.search(line)]
    assert not found, "paths outside the repository (cite the thesis by title, section, table):\n" + "\n".join(found)


# --- every check fails on a broken input ----------------------------------------------------------------


@pytest.mark.skipif(not _have("mkdocs"), reason="mkdocs not installed (pip install -e '.[docs]')")
def test_strict_build_fails_on_a_warning(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "index.md").write_text("# x\n\n[gone](missing.md)\n")
    (tmp_path / "mkdocs.yml").write_text("site_name: x\n")
    code, warnings = mkdocs_build(tmp_path / "mkdocs.yml", tmp_path / "site")
    assert code != 0 and any("missing.md" in w for w in warnings)


def test_readme_check_fails():
    good = "# t\n\n## On a fresh machine\n\n```bash\n" + "\n".join(FRESH_MACHINE) + "\n```\n\ntext\n\n## Next\n"
    assert readme_problems(good) == []
    assert readme_problems(good.replace("--resume ", "")), "a changed command"
    assert readme_problems(good.replace("```\n\ntext", "pip install x\n```\n\ntext")), "a third command"
    assert readme_problems(good.replace("## On a fresh machine", "## Intro\n\n## On a fresh machine")), "not first"
    assert readme_problems(good + "x" * README_LIMIT), "too long"


def test_link_check_fails(tmp_path):
    (tmp_path / "there.md").write_text("# here\n")
    page = tmp_path / "page.md"
    page.write_text(textwrap.dedent("""\
        [ok](there.md#here) [web](https://example.org) [anchor](#top) `[code](nothing.md)`
        ![figure](gone.png) [broken](sub/missing.md)
        ```
        [in a fence](fenced.md)
        ```
        """))
    assert [b.split(": ", 1)[1] for b in broken_links(page)] == ["gone.png", "sub/missing.md"]


def test_doctest_check_fails(tmp_path, monkeypatch):
    (tmp_path / "doc_broken_example.py").write_text('def f():\n    """\n    >>> 1 + 1\n    3\n    """\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    failures = doctest_failures("doc_broken_example")
    assert len(failures) == 1 and "doc_broken_example.f" in failures[0]
    page = tmp_path / "page.md"
    page.write_text("```pycon\n>>> 2 * 2\n5\n\n```\n")
    assert page_doctest_failures(page)
