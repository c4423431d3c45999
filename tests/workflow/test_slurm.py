"""The cluster path for real (slow): the smoke preset through a local single-node SLURM
(workflow/cluster/local_slurm.sh) and the executor plugin, every job a SLURM job that sacct
lists as completed, the figures' data identical to a local run's; and a suspension segment
cancelled with scancel mid-run, which the profile's retry resubmits and which ends the chain as
the uncancelled chain ends.

Needs the packages slurm-wlm, slurmdbd, munge and mariadb-server and the plugin
(pip install -e ".[slurm]"); it starts the local SLURM (as root) when it is not up, and stops
it again after. Skipped, saying why, where SLURM cannot start."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time

import pytest

from margio.files import checkpoint_meta

from .conftest import ROOT, Project

pytestmark = pytest.mark.slow

SCRIPT = ROOT / "workflow" / "cluster" / "local_slurm.sh"
SMOKE = "workflow/config/smoke.yaml"
# all, and the smoke preset's two-segment suspension chain with its statistics
TARGETS = ("all", "results/suspension/phi04/xf0.5.json")
PROGRAMS = ("munged", "mariadbd", "slurmdbd", "slurmctld", "slurmd", "sbatch", "sacct")


def _script(*args, **kw):
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def slurm_profile(tmp_path_factory):
    """The local variant of workflow/profiles/slurm, with the local SLURM up."""
    missing = [p for p in PROGRAMS if not (shutil.which(p) or os.path.exists(f"/usr/sbin/{p}"))]
    if missing:
        pytest.skip(f"SLURM cannot start here: {', '.join(missing)} not installed "
                    "(apt-get install slurm-wlm slurmdbd munge mariadb-server)")
    try:
        import snakemake_executor_plugin_slurm  # noqa: F401
    except ImportError:
        pytest.skip("snakemake-executor-plugin-slurm is not installed (pip install -e '.[slurm]')")
    started = False
    if _script("status").returncode != 0:
        if os.geteuid() != 0:
            pytest.skip("the local SLURM is not up and starting it needs root: "
                        "sudo workflow/cluster/local_slurm.sh up")
        r = _script("up", timeout=300)
        if r.returncode != 0:
            pytest.skip(f"the local SLURM did not start: {r.stderr.strip() or r.stdout.strip()}")
        started = True
    r = _script("profile", str(tmp_path_factory.mktemp("profile")))
    assert r.returncode == 0, r.stderr
    yield r.stdout.strip()
    if started:
        r = _script("down", timeout=300)
        assert r.returncode == 0, r.stderr


def _sacct(ids):
    r = subprocess.run(["sacct", "-X", "-n", "-P", "-j", ",".join(ids),
                        "-o", "JobID,JobName,Account,Partition,State"], capture_output=True, text=True, check=True)
    return [line.split("|") for line in r.stdout.splitlines() if line]


def test_smoke_preset_through_slurm_equals_a_local_run(slurm_profile, tmp_path):
    (tmp_path / "cluster").mkdir()
    (tmp_path / "local").mkdir()
    cluster, local = Project(tmp_path / "cluster"), Project(tmp_path / "local")
    r = cluster.snakemake(*TARGETS, "--configfile", SMOKE, "--workflow-profile", slurm_profile, timeout=3000)
    out = r.stdout + r.stderr
    ids = re.findall(r"has been submitted with SLURM jobid (\d+)", out)
    total = int(re.search(r"^total\s+(\d+)$", out, re.M).group(1))
    # every job but the target rule `all` (no command: Snakemake runs it itself) is one SLURM job,
    # submitted once (no retry), that sacct lists as completed with the profile's account and partition
    assert len(ids) == len(set(ids)) == total - 1, out[-3000:]
    rows = _sacct(ids)
    assert sorted(row[0] for row in rows) == sorted(ids)
    assert {row[1] for row in rows} == {rows[0][1]}                      # the run's id as job name
    assert {(row[2], row[3], row[4]) for row in rows} == {("local", "local", "COMPLETED")}
    check = subprocess.run([sys.executable, str(ROOT / "workflow/scripts/check_outputs.py"), "--configfile",
                            str(ROOT / SMOKE)], cwd=cluster.path, capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr
    # the same targets run locally (one thread for the boundary-integral jobs, two through SLURM)
    local.snakemake("-c2", *TARGETS, "--configfile", SMOKE, timeout=1800)
    for n in (1, 2, 3, 4):
        a = (cluster.path / f"results/fig{n}.csv").read_bytes()
        assert a == (local.path / f"results/fig{n}.csv").read_bytes(), f"fig{n}.csv differs"
    a, b = (json.loads((p.path / TARGETS[1]).read_text()) for p in (cluster, local))
    for key in ("dhat", "dhat_err", "nhat"):
        assert a[key] == b[key], key
    seg = "results/suspension/phi04/xf0.5/s1/upto6.json"
    a, b = (json.loads((p.path / seg).read_text()) for p in (cluster, local))
    assert a["resumed"] and a["steps"] == b["steps"] and a["strain"] == b["strain"] == 6


def test_a_cancelled_segment_is_resubmitted_and_ends_as_the_uncancelled_chain(slurm_profile, tmp_path):
    (tmp_path / "cluster").mkdir()
    (tmp_path / "local").mkdir()
    cluster, local = Project(tmp_path / "cluster"), Project(tmp_path / "local")
    # two segments long enough to be cancelled in the middle of the second
    longer = {"suspension": {"strain": 40, "segment": 20}}
    over = [cluster.write_config("longer.yaml", longer), local.write_config("longer.yaml", longer)][0]
    target = "results/suspension/phi04/xf0.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "snakemake", target, "--configfile", SMOKE, over,
           "--workflow-profile", slurm_profile]
    proc = subprocess.Popen(cmd, cwd=cluster.path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    checkpoint = cluster.path / "results/suspension/phi04/xf0/s1/run/checkpoint.npz"
    cancelled, deadline = None, time.monotonic() + 1800
    while cancelled is None and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(2)
        try:
            strain = checkpoint_meta(checkpoint)["t"]
        except (OSError, KeyError, ValueError):
            continue
        if 22 <= strain <= 36:  # the second segment, before its end
            running = subprocess.run(["squeue", "-h", "-t", "RUNNING", "-o", "%i"], capture_output=True,
                                     text=True, check=True).stdout.split()
            if running:
                subprocess.run(["scancel", running[0]], check=True)
                cancelled = running[0]
    try:
        out, _ = proc.communicate(timeout=max(60, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("snakemake did not end after the scancel (the job's state was not recognised)")
    assert cancelled, "no segment was running while its checkpoint lay inside the second segment"
    assert proc.returncode == 0, out[-4000:]
    assert "Trying to restart job" in out, out[-4000:]
    states = dict(row[0:5:4] for row in _sacct([cancelled]))
    assert states[cancelled].startswith("CANCELLED")
    local.snakemake("-c2", target, "--configfile", SMOKE, over, timeout=1800)
    r = subprocess.run([sys.executable, str(ROOT / "workflow/cluster/compare_runs.py"), str(cluster.path),
                        str(local.path), "--run", "phi04/xf0/s1"], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    marker = json.loads((cluster.path / "results/suspension/phi04/xf0/s1/upto40.json").read_text())
    assert len(marker["sessions"]) >= 3  # the cancelled attempt and its resumption are both recorded
