"""Fixtures for the workflow tests: a scratch project (links to Snakefile, workflow/ and data/)
in which Snakemake runs without touching the checkout's results/, and helpers."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
PRESETS = ("fast", "paper", "smoke", "suspension")


def load_preset(name):
    return yaml.safe_load((ROOT / "workflow" / "config" / f"{name}.yaml").read_text())


class Project:
    """A scratch working directory that runs the checkout's workflow."""

    def __init__(self, path: Path):
        self.path = path
        (path / "Snakefile").symlink_to(ROOT / "Snakefile")
        (path / "workflow").symlink_to(ROOT / "workflow")
        (path / "data").symlink_to(ROOT / "data")  # the committed B runs and statistics

    def write_config(self, name, cfg) -> str:
        p = self.path / name
        p.write_text(yaml.safe_dump(cfg, sort_keys=False))
        return name

    def snakemake(self, *args, check=True, timeout=600, env=None):
        env = dict(os.environ, **(env or {}))
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        r = subprocess.run([sys.executable, "-m", "snakemake", *map(str, args)], cwd=self.path, env=env,
                           capture_output=True, text=True, timeout=timeout)
        if check and r.returncode != 0:
            raise AssertionError(f"snakemake {' '.join(map(str, args))} failed ({r.returncode}):\n"
                                 f"{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
        return r

    def job_counts(self, *args) -> dict:
        """{rule: count} of a dry run (empty when there is nothing to do)."""
        r = self.snakemake("-n", *args)
        out = r.stdout + r.stderr
        if "Nothing to be done" in out:
            return {}
        m = re.search(r"Job stats:\n.*?\n-+\s+-+\n(.*?)\ntotal", out, re.S)
        assert m, out[-3000:]
        return {line.split()[0]: int(line.split()[1]) for line in m.group(1).strip().splitlines()}

    def fake_complete(self, configfile):
        """Mark every job of `all` done without running it: create its outputs, then --touch
        (Snakemake records the jobs' parameters), so that later dry runs show what a change reruns."""
        r = self.snakemake("all", "--summary", "--configfile", configfile)
        for line in r.stdout.splitlines()[1:]:
            f = line.split("\t")[0]
            if not f:
                continue
            p = self.path / f
            if f.endswith("_snapshots"):
                p.mkdir(parents=True, exist_ok=True)
            else:
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_text("placeholder\n")
        self.snakemake("-c1", "all", "--touch", "--forceall", "--configfile", configfile)
        assert self.job_counts("all", "--configfile", configfile) == {}


@pytest.fixture
def project(tmp_path):
    return Project(tmp_path)


@pytest.fixture(scope="module")
def completed(tmp_path_factory):
    """A scratch project in which every job of the smoke preset is marked done (base.yaml)."""
    p = Project(tmp_path_factory.mktemp("completed"))
    p.fake_complete(p.write_config("base.yaml", load_preset("smoke")))
    return p


@pytest.fixture(scope="session")
def syn_tables_dir(tmp_path_factory):
    """Synthetic hmc tables (hmc.synthetic.synthetic_tables) for scripts that run the model."""
    from hmc import synthetic

    return synthetic.synthetic_tables(tmp_path_factory.mktemp("syn_tables"))
