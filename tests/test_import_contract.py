"""The import contract of the packages, read from the source (every import statement, also those
inside functions):

- ``margio`` (file formats, tables' contract, threads) imports neither ``bie`` nor ``hmc``;
- ``bie`` (the boundary-integral solver) and ``hmc`` (the model) do not import each other: what
  they share is a file format in margio;
- no package, workflow script or benchmark imports ``tests``, and no package or workflow script
  imports ``benchmarks`` or puts a folder on ``sys.path``;
- a test imports a benchmark script only where it tests that script (``tests/**/test_*_script.py``);
- inside a package the modules keep their order (:data:`BELOW`): what a module builds on never
  imports it back (the tables below the model, the estimators below the observables below the
  B-run statistics, the slit's Chebyshev tools below everything of the slit).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK_MODULES = {p.stem for p in (ROOT / "benchmarks").glob("*.py")} | {"benchmarks"}
PACKAGES = ("margio", "bie", "hmc")
FORBIDDEN = {"margio": {"bie", "hmc"}, "bie": {"hmc"}, "hmc": {"bie"}}
#: module -> the modules of its package it must not import (dotted from the package root)
BELOW = {
    "hmc.tables": {"hmc.model", "hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
    "hmc.model": {"hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
    "hmc.timeseries": {"hmc.observables", "hmc.suspension_runs", "hmc.tables", "hmc.model",
                       "hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
    "hmc.observables": {"hmc.suspension_runs", "hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
    "hmc.suspension_runs": {"hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
    "bie.slit.chebyshev": {"bie"},
    "bie.slit.grid_stokes": {"bie.slit.green", "bie.slit.remainder_table", "bie.scenes", "bie.solver"},
    "bie.slit.green": {"bie.slit.remainder_table", "bie.scenes", "bie.solver"},
}


def imported(path: Path) -> set[str]:
    """Top-level names of the modules a file imports (absolute imports only; relative ones stay
    inside their package)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def imported_modules(path: Path, root: Path = ROOT) -> set[str]:
    """Dotted names of every module a file imports, relative imports resolved against its package
    (``from . import x`` as ``pkg.x``; ``from .a import b`` as ``pkg.a``)."""
    pkg = list(path.relative_to(root).with_suffix("").parts[:-1])
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module.split(".") if node.module else []
            if node.level:
                base = pkg[:len(pkg) - node.level + 1] + base
            prefix = ".".join(base)
            if node.module:
                names.add(prefix)
            else:
                names |= {f"{prefix}.{a.name}" for a in node.names}
    return names


def files(*folders):
    return sorted(p for f in folders for p in (ROOT / f).rglob("*.py"))


@pytest.mark.parametrize("package", PACKAGES)
def test_the_packages_keep_their_layers(package):
    bad = {str(p.relative_to(ROOT)): sorted(imported(p) & (FORBIDDEN[package] | {"tests"} | BENCHMARK_MODULES))
           for p in files(package)}
    assert {k: v for k, v in bad.items() if v} == {}
    on_path = [str(p.relative_to(ROOT)) for p in files(package) if "sys.path" in p.read_text()]
    assert on_path == []


def test_workflow_scripts_and_benchmarks_import_no_tests():
    bad = {str(p.relative_to(ROOT)): sorted(imported(p) & {"tests"}) for p in files("workflow", "benchmarks")}
    assert {k: v for k, v in bad.items() if v} == {}
    scripts = {str(p.relative_to(ROOT)): sorted(imported(p) & BENCHMARK_MODULES) for p in files("workflow")}
    assert {k: v for k, v in scripts.items() if v} == {}


def test_only_the_tests_of_a_benchmark_script_import_it():
    bad = {str(p.relative_to(ROOT)): sorted(imported(p) & BENCHMARK_MODULES) for p in files("tests")
           if not p.name.endswith("_script.py")}
    assert {k: v for k, v in bad.items() if v} == {}


@pytest.mark.parametrize("module", sorted(BELOW))
def test_the_modules_keep_their_order(module):
    path = ROOT / (module.replace(".", "/") + ".py")
    got = imported_modules(path)
    bad = sorted(m for m in got for b in BELOW[module] if m == b or m.startswith(b + ".")
                 if not (b == "bie" and m.startswith("bie.slit.chebyshev")))
    assert bad == []


def test_the_order_check_resolves_relative_imports(tmp_path):
    f = tmp_path / "hmc" / "probe.py"
    f.parent.mkdir()
    f.write_text("from . import model as m\nfrom .sampler import replica\nfrom ..bie.slit import green\n")
    assert imported_modules(f, tmp_path) == {"hmc.model", "hmc.sampler", "bie.slit"}


def test_the_contract_sees_a_forbidden_import(tmp_path):
    """The reader catches an import inside a function as well as one at the top."""
    f = tmp_path / "m.py"
    f.write_text("import os\n\ndef g():\n    from hmc.tables import load_tables\n    import tests.hmc\n")
    assert imported(f) == {"os", "hmc", "tests"}
