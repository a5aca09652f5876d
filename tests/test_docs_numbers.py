"""The numbers the docs and the README state, made again by the commands that made them.

Each test reruns a cheap command (or reads the results file an expensive one wrote) and
checks the page holds exactly what it prints: a number changed by the code fails here
until the page is regenerated.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent


def _module(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_reproduction_table() -> None:
    """The README's table of the paper's six cases, continuous and sampled at 1 kHz."""
    from hybridnn.scenarios.paper import CASES, run_case
    from hybridnn.simulation.metrics import compute_metrics
    from hybridnn.studies.reproduce import modes_table

    continuous = [compute_metrics(run_case(name)) for name in CASES]
    sampled = [compute_metrics(run_case(name, mode="sampled")) for name in CASES]
    assert modes_table(continuous, sampled) in (ROOT / "README.md").read_text()


def test_singularity_study_table() -> None:
    """docs/any-arm.md's table is what ``python examples/singularity_study.py`` prints."""
    study = _module(ROOT / "examples" / "singularity_study.py")
    traj, rows = study.study()
    assert traj.meta["status"] == "ok"
    page = (ROOT / "docs" / "any-arm.md").read_text()
    missing = [row for row in rows if row not in page]
    assert missing == []


def test_speed_tables_match_the_benchmark_results() -> None:
    """README's and docs/benchmarks.md's speed numbers are benchmarks/results.json's."""
    bench = _module(ROOT / "benchmarks" / "run.py")
    result = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    assert bench.readme_table(result) in (ROOT / "README.md").read_text()
    page = (ROOT / "docs" / "benchmarks.md").read_text()
    missing = [line for line in bench.table(result).splitlines() if line and line not in page]
    assert missing == []


def test_docstrings_use_no_sphinx_roles() -> None:
    """The docstrings cross-reference in mkdocstrings' syntax, never ``:class:`` and kin."""
    import re

    role = re.compile(r":(class|meth|func|data|mod|attr|exc|obj):`")
    hits = [
        f"{path.relative_to(ROOT)}:{i}"
        for path in sorted((ROOT / "hybridnn").rglob("*.py"))
        for i, line in enumerate(path.read_text().splitlines(), start=1)
        if role.search(line)
    ]
    assert hits == []


def test_built_api_page_has_no_raw_reference(tmp_path) -> None:
    """The built site resolves every cross-reference: no raw role, no ``[name][id]`` left."""
    import re
    import subprocess
    import sys

    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(site)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    page = (site / "api" / "index.html").read_text()
    raw = re.findall(
        r":(?:class|meth|func|data|mod|attr):|\[<code>[^\]<]*</code>\]\[[\w.]*\]", page
    )
    assert raw == []
    assert page.count('class="autorefs autorefs-internal"') > 500  # the references are links


def test_tail_table_matches_its_results() -> None:
    """docs/benchmarks.md's tail table is benchmarks/tail.json's."""
    tail = _module(ROOT / "benchmarks" / "tail.py")
    result = json.loads((ROOT / "benchmarks" / "tail.json").read_text())
    assert tail.table(result) in (ROOT / "docs" / "benchmarks.md").read_text()


def test_the_core_table_is_its_benchmark_results() -> None:
    """docs/benchmarks.md's compiled-core table is benchmarks/core.json's."""
    bench = _module(ROOT / "benchmarks" / "core.py")
    rows = json.loads((ROOT / "benchmarks" / "core.json").read_text())
    assert bench.table(rows) in (ROOT / "docs" / "benchmarks.md").read_text()


def test_the_core_tail_table_is_its_benchmark_results() -> None:
    """docs/benchmarks.md's tail table of the compiled core is benchmarks/core.json's."""
    bench = _module(ROOT / "benchmarks" / "core.py")
    rows = json.loads((ROOT / "benchmarks" / "core.json").read_text())
    assert bench.tail_table(rows["tail"]) in (ROOT / "docs" / "benchmarks.md").read_text()
