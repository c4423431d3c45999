"""The import contract of the packages, read from the source (every import statement, also those
inside functions):

- ``margio`` (file formats, tables' contract, threads) imports neither ``bie`` nor ``hmc``;
- ``bie`` (the boundary-integral solver) and ``hmc`` (the model) do not import each other: what
  they share is a file format in margio;
- no package, workflow script or benchmark imports ``tests``, and no package or workflow script
  imports ``benchmarks`` or puts a folder on ``sys.path``;
- no test imports a benchmark module or puts ``benchmarks/`` on ``sys.path`` (nor loads one by
  name through importlib or runpy): a test runs a benchmark as a subprocess
  (``python -m benchmarks ...``), and logic a test needs lives in the packages;
- inside a package the modules keep their order (:data:`BELOW`): what a module builds on never
  imports it back (the tables below the model, the estimators below the observables below the
  B-run statistics, the slit's Chebyshev tools below everything of the slit).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the names a benchmark module has on ``sys.path``: the package, or its files' own (with
#: ``benchmarks/`` on the path)
BENCHMARK_MODULES = {p.stem for p in (ROOT / "benchmarks").glob("*.py")
                     if not p.stem.startswith("__")} | {"benchmarks"}
#: calls that change the import path or load a module by name or by file
LOADERS = {"insert", "append", "extend", "addsitedir", "import_module", "__import__", "run_module",
           "run_path", "spec_from_file_location", "SourceFileLoader"}
PACKAGES = ("margio", "bie", "hmc")
FORBIDDEN = {"margio": {"bie", "hmc"}, "bie": {"hmc"}, "hmc": {"bie"}}
#: module -> the modules of its package it must not import (dotted from the package root)
BELOW = {
    "hmc.tables": {"hmc.model", "hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
    "hmc.model": {"hmc.sampler", "hmc.master", "hmc.calibrate", "hmc.cli"},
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


def benchmark_loads(path: Path) -> list[str]:
    """The calls of a file that put ``benchmarks/`` on ``sys.path`` or load a benchmark module by
    name or path (importlib, runpy, site), as source text."""
    text = path.read_text()
    found = []
    for node in ast.walk(ast.parse(text, str(path))):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            call = ast.get_source_segment(text, node) or ""
            if name in LOADERS and "benchmarks" in call and (
                    name not in ("insert", "append", "extend") or "sys.path" in call):
                found.append(call)
        elif isinstance(node, (ast.Assign, ast.AugAssign)):
            seg = ast.get_source_segment(text, node) or ""
            if "sys.path" in seg.split("=")[0] and "benchmarks" in seg:
                found.append(seg)
    return found


def test_no_test_imports_a_benchmark():
    bad = {str(p.relative_to(ROOT)): sorted(imported(p) & BENCHMARK_MODULES) for p in files("tests")}
    assert {k: v for k, v in bad.items() if v} == {}
    loads = {str(p.relative_to(ROOT)): benchmark_loads(p) for p in files("tests")}
    assert {k: v for k, v in loads.items() if v} == {}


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


def test_the_contract_sees_a_benchmark_on_the_path(tmp_path):
    """Putting benchmarks/ on sys.path, or loading a benchmark by name or file, is seen; a
    subprocess that runs one (``python -m benchmarks``) is not a load."""
    f = tmp_path / "test_x.py"
    f.write_text('import sys\nsys.path.insert(0, str(ROOT / "benchmarks"))\nimport bie_bench\n'
                 'import importlib, runpy\nimportlib.import_module("benchmarks.hmc_bench")\n'
                 'runpy.run_path("benchmarks/__main__.py")\nsys.path += ["benchmarks"]\n'
                 'sys.path.insert(0, "workflow/scripts")\n'
                 'subprocess.run([sys.executable, "-m", "benchmarks", "--help"])\n')
    assert imported(f) & BENCHMARK_MODULES == {"bie_bench"}
    assert sorted(benchmark_loads(f)) == sorted(['sys.path.insert(0, str(ROOT / "benchmarks"))',
                                                 'importlib.import_module("benchmarks.hmc_bench")',
                                                 'runpy.run_path("benchmarks/__main__.py")',
                                                 'sys.path += ["benchmarks"]'])
