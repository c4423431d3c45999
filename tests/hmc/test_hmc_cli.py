"""``python -m hmc run|master``: output fields, one-line errors, exit code 2, no partial output."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from hmc import cli


def _run(args):
    return subprocess.run([sys.executable, "-m", "hmc", *args], capture_output=True, text=True)


def test_run_and_master_json(syn_dir, tmp_path):
    out = tmp_path / "run.json"
    rc = cli.main(["run", "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23",
                   "--confinement", "0.197", "--case", "A", "--np", "100", "--strain", "4e3", "--seed", "1",
                   "--out", str(out), "--nhat-csv", str(tmp_path / "n.csv")])
    assert rc == 0
    d = json.loads(out.read_text())
    for k in ("dhat", "dhat_err", "nhat", "collisions", "rejected", "wall_events", "burn_in", "wall_time_s"):
        assert k in d
    assert set(d["dhat"]) == {"s", "f"}
    assert (tmp_path / "n.csv").read_text().startswith("y,nhat_s,nhat_s_err,nhat_f,nhat_f_err")
    me = tmp_path / "me.json"
    assert cli.main(["master", "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23",
                     "--case", "B", "--cells", "64", "--out", str(me)]) == 0
    m = json.loads(me.read_text())
    assert m["converged"] and set(m["dhat"]) == {"s", "f"} and "nhat_binned" in m


def test_pure_suspension_needs_own_files_only(syn_dir, tmp_path):
    d = tmp_path / "f_only"
    d.mkdir()
    for f in ("migration_f.csv", "collision_ff.csv"):
        shutil.copy(syn_dir / f, d / f)
    out = tmp_path / "p.json"
    assert cli.main(["master", "--tables", str(d), "--xf", "1", "--n0", "0.026", "--xi", "0.23", "--cells", "32",
                     "--out", str(out)]) == 0
    assert json.loads(out.read_text())["species"] == ["f"]


@pytest.mark.parametrize("bad,needle", [
    (["--xf", "1.5"], "--xf"), (["--xf", "-0.1"], "--xf"), (["--n0", "0"], "--n0"), (["--xi", "2"], "--xi"),
    (["--np", "1"], "--np"), (["--tables", "/nonexistent/x"], "no such folder"),
    (["--strain", "-5"], "--strain"), (["--strain", "10"], "observations"), (["--obs-every", "0"], "obs_every"),
    (["--case", "D"], "--case"), (["--threads", "0"], "--threads"),
])
def test_bad_input_one_line_exit_2(syn_dir, tmp_path, bad, needle):
    args = {"--tables": str(syn_dir), "--xf": "0.5", "--n0": "0.026", "--xi": "0.23", "--np": "50",
            "--strain": "1e3"}
    for k, v in zip(bad[::2], bad[1::2]):
        args[k] = v
    out = tmp_path / "o.json"
    r = _run(["run", *[x for kv in args.items() for x in kv], "--out", str(out)])
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and needle in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_missing_table_one_line(syn_dir, tmp_path):
    d = tmp_path / "s_only"
    d.mkdir()
    for f in ("migration_s.csv", "collision_ss.csv"):
        shutil.copy(syn_dir / f, d / f)
    out = tmp_path / "o.json"
    r = _run(["master", "--tables", str(d), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--out", str(out)])
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "migration_f.csv" in r.stderr and "migration_table" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("cmd", ["run", "master"])
@pytest.mark.parametrize("threads", ["0", "3", "64"])
def test_threads_out_of_range_rejected_like_bie(syn_dir, tmp_path, cmd, threads):
    """Issue 10.5: --threads outside 1..NUMBA_NUM_THREADS is refused (one line, exit 2, no output),
    never clamped, exactly as ``python -m bie`` refuses it."""
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    out = tmp_path / "o.json"
    r = subprocess.run([sys.executable, "-m", "hmc", cmd, "--tables", str(syn_dir), "--xf", "0", "--n0", "0.026",
                        "--xi", "0.23", "--np", "20", *(["--strain", "400"] if cmd == "run" else []),
                        "--threads", threads, "--out", str(out)], capture_output=True, text=True, env=env)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "--threads must be in 1..2" in r.stderr
    assert not out.exists()
    b = subprocess.run([sys.executable, "-m", "bie", "shear", "--ca", "0.2", "--threads", threads, "--out",
                        str(tmp_path / "s.vtu")], capture_output=True, text=True, env=env)
    assert b.returncode == 2 and "--threads must be in 1..2" in b.stderr  # one rule for both packages
