"""Workflow runs (slow): the downstream half on synthetic tables, and the whole smoke preset."""
from __future__ import annotations

import copy
import csv
import io
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from .conftest import ROOT, load_preset

pytestmark = pytest.mark.slow


def test_downstream_on_synthetic_tables(project):
    """hmc, master and fig2-4 from tables a fixture writes (docs/design.md "Tables" format):
    v_m ∝ 1/y² − 1/(H − y)², smooth Δ with Δsf > Δss, Δff > Δfs (hmc.synthetic.synthetic_tables)."""
    from hmc.synthetic import synthetic_tables

    synthetic_tables(project.path / "synth")
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["tables"]["external"] = "synth"
    cfg["hmc"].update(replicas=1, strain=1000)
    name = project.write_config("synth.yaml", cfg)
    counts = project.job_counts("results/fig2.pdf", "results/fig3.pdf", "results/fig4.pdf", "--configfile", name)
    assert not {"shape", "migrate", "collide", "collision_table", "migration_table"} & set(counts)
    project.snakemake("-c2", "results/fig2.pdf", "results/fig3.pdf", "results/fig4.pdf", "--configfile", name)
    assert project.job_counts("results/fig2.pdf", "results/fig3.pdf", "results/fig4.pdf", "--configfile", name) == {}
    fig2 = (project.path / "results" / "fig2.csv").read_text()
    assert "HMC" in fig2 and "master" in fig2
    rows = list(csv.DictReader(io.StringIO(fig2)))
    assert list(rows[0])[-3:] == ["err", "reliable", "burn_in_fraction"]
    # the point keeps its replica's flag (1000 strain at N_p = 40: shorter than 40 tau_int unless
    # tau_int < 25 strain) and burn-in, and the figure's rows show them
    p = json.loads((project.path / "results/hmc/phi04/A/xf0.5.json").read_text())
    assert p["error_reliable"] is False and 0 <= p["burn_in_fraction"] <= 0.5
    drawn = [r for r in rows if (r["method"], r["system"], r["quantity"], r["xf"]) == ("HMC", "phi04", "dhat", "0.5")]
    assert drawn and all(r["reliable"] == "false" for r in drawn)
    assert all(float(r["burn_in_fraction"]) == pytest.approx(p["burn_in_fraction"]) for r in drawn)


def test_smoke_preset_end_to_end(project):
    cfg = "workflow/config/smoke.yaml"
    project.snakemake("-c2", "all", "--configfile", cfg, timeout=1200)
    r = subprocess.run([sys.executable, str(ROOT / "workflow/scripts/check_outputs.py"), "--configfile",
                        str(ROOT / cfg)], cwd=project.path, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert project.job_counts("all", "--configfile", cfg) == {}
    for log in ("logs/fig2.log", "logs/collide/sf/d1.log", "logs/hmc/phi04/A/xf0.5/r0.log"):
        assert (project.path / log).stat().st_size > 0


def test_killed_run_resumes_after_unlock(project):
    """kill -9 of the whole run (Snakemake and its job, as a power cut would) mid-job: the plain rerun
    stops on the stale lock and names --unlock; after `snakemake --unlock` the same command reruns
    the job and finishes."""
    from hmc.synthetic import synthetic_tables

    (project.path / "profiles").symlink_to(ROOT / "profiles")
    synthetic_tables(project.path / "synth")
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["tables"]["external"] = "synth"
    cfg["hmc"]["strain"] = 50000  # seconds: long enough to be killed while it runs
    name = project.write_config("synth.yaml", cfg)
    out = project.path / "results/hmc/phi04/A/xf0/r0.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "snakemake", "-c1", str(out.relative_to(project.path)), "--configfile", name]
    run = subprocess.Popen(cmd, cwd=project.path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           start_new_session=True)
    log = project.path / "logs/hmc/phi04/A/xf0/r0.log"
    t0 = time.time()
    while not (log.exists() and "python -m hmc run" in log.read_text()) and time.time() - t0 < 120:
        time.sleep(0.2)
    assert run.poll() is None and log.exists(), "the job did not start"
    os.killpg(run.pid, signal.SIGKILL)
    run.wait()
    assert not out.exists()
    r = project.snakemake("-c1", out.relative_to(project.path), "--configfile", name, check=False)
    assert r.returncode != 0 and "--unlock" in r.stdout + r.stderr
    project.snakemake("--unlock", "--configfile", name)
    r = project.snakemake("-c1", out.relative_to(project.path), "--configfile", name)
    assert out.exists() and "Using workflow specific profile profiles/default" in r.stdout + r.stderr
    assert json.loads(out.read_text())["strain"] == 50000
