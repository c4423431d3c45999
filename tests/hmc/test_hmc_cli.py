"""``python -m hmc run|master``: output fields, one-line errors, exit code 2, no partial output."""

import errno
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
    """--threads outside 1..NUMBA_NUM_THREADS is refused (one line, exit 2, no output),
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


# ---- every option range-checked, outputs checked first, nothing left on failure ----
_BAD_OPTIONS = [
    ("run", ["--xf", "0.5", "--np", "3"], "X_f = 0.6667"),            # 1 stiff + 2 floppy
    ("run", ["--xf", "0.01", "--np", "40"], "X_f = 0.025"),           # the old smoke preset
    ("run", ["--xf", "0.01", "--np", "20"], "N_f = 1"),               # round(0.2) = 0 floppy
    ("run", ["--np", "1000000000"], "--np must be in 2..100000"),     # MemoryError before
    ("run", ["--obs-every", "1e-9"], "observations > 1e+07"),         # MemoryError before
    ("run", ["--obs-every", "nan"], "--obs-every"),
    ("run", ["--burn-in", "-1"], "--burn-in"),
    ("run", ["--burn-in", "1000"], "--burn-in"),                      # nothing left to average
    ("run", ["--seed", "-1"], "--seed"),
    ("run", ["--replicas", "0"], "--replicas"),
    ("run", ["--delta-cut", "0"], "--delta-cut"),
    ("run", ["--delta-cut", "nan"], "--delta-cut"),
    ("run", ["--bins", "1"], "--bins"),
    ("master", ["--tol", "1"], "--tol"),                              # "converged" at the start state
    ("master", ["--tol", "0.01"], "--tol"),
    ("master", ["--tol", "1e-30"], "--tol"),
    ("master", ["--cells", "0"], "--cells"),
    ("master", ["--cells", "100000"], "GiB"),                         # ~1e3 GiB dense Jacobian
    ("master", ["--max-steps", "0"], "--max-steps"),
    ("master", ["--bins", "100000"], "--bins"),
    ("master", ["--delta-cut", "3"], "does not reach delta_cut"),     # the table ends at 2.5
]


@pytest.mark.parametrize("cmd,bad,needle", _BAD_OPTIONS)
def test_every_option_checked(syn_dir, tmp_path, cmd, bad, needle):
    args = {"--tables": str(syn_dir), "--xf": "0.5", "--n0": "0.026", "--xi": "0.23"}
    if cmd == "run":
        args.update({"--np": "50", "--strain": "1e3"})
    for k, v in zip(bad[::2], bad[1::2]):
        args[k] = v
    out, csv = tmp_path / "o.json", tmp_path / "n.csv"
    r = _run([cmd, *[x for kv in args.items() for x in kv], "--out", str(out), "--nhat-csv", str(csv)])
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("which", ["dir", "same", "input", "under_file"])
def test_output_paths_checked_before_the_run(syn_dir, tmp_path, which):
    (tmp_path / "d").mkdir()
    (tmp_path / "f").write_text("x")
    out, csv = {"dir": (tmp_path / "d", None), "same": (tmp_path / "o.json", tmp_path / "o.json"),
                "input": (tmp_path / "o.json", syn_dir / "migration_s.csv"),
                "under_file": (tmp_path / "f" / "o.json", None)}[which]
    before = sorted(p.name for p in tmp_path.iterdir())
    t0 = (syn_dir / "migration_s.csv").read_bytes()
    r = _run(["master", "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--cells", "64",
              "--out", str(out), *(["--nhat-csv", str(csv)] if csv else [])])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert "wall" not in r.stderr and sorted(p.name for p in tmp_path.iterdir()) == before
    assert (syn_dir / "migration_s.csv").read_bytes() == t0


def test_failed_run_leaves_neither_json_nor_csv(syn_dir, tmp_path):
    out, csv = tmp_path / "o.json", tmp_path / "n.csv"
    r = _run(["master", "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--cells", "64",
              "--max-steps", "1", "--out", str(out), "--nhat-csv", str(csv)])
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_debug_shows_traceback(syn_dir, tmp_path):
    r = _run(["master", "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--cells", "64",
              "--max-steps", "1", "--debug", "--out", str(tmp_path / "o.json")])
    assert r.returncode != 0 and "Traceback" in r.stderr and "NotConverged" in r.stderr


def test_json_records_table_checksums_and_refuses_edited_table(syn_dir, tmp_path):
    import hashlib

    from margio import tables as contract

    d = tmp_path / "t"
    shutil.copytree(syn_dir, d)
    x, v = contract.read(d / "collision_sf.csv", "collision")
    contract.write(d / "collision_sf.csv", "collision", x, v, provenance={"command": "test", "ca": [0.2, 0.5]})
    out = tmp_path / "me.json"
    base = ["master", "--tables", str(d), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--cells", "64"]
    assert cli.main([*base, "--out", str(out)]) == 0
    rec = json.loads(out.read_text())["tables_read"]
    assert set(rec) == {f"migration_{s}.csv" for s in "sf"} | {f"collision_{p}.csv" for p in ("ss", "ff", "sf", "fs")}
    for name, r in rec.items():
        assert r["sha256"] == hashlib.sha256((d / name).read_bytes()).hexdigest()
    assert rec["collision_sf.csv"]["made_by"]["command"] == "test" and rec["collision_ss.csv"]["made_by"] is None
    with open(d / "collision_sf.csv", "r+b") as fh:  # `truncate -s 60`
        fh.truncate(60)
    out2 = tmp_path / "me2.json"
    r = _run([*base, "--out", str(out2)])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "collision_sf.csv" in r.stderr, r.stderr
    assert not out2.exists()


def test_ctrl_c_stops_a_long_run_with_one_line_and_no_output(syn_dir, tmp_path):
    """SIGINT to `python -m hmc run` of 2e9 strain while its kernel runs: it stops between two
    kernel chunks (hmc.sampler.CHUNK_SECONDS) with exit 130, one line, and no JSON."""
    from hmc import sampler, tables as tb
    from hmc.model import suspension

    from ._signals import interrupt_while_running

    # compile (and cache) the kernel here, so the child is in it soon after it starts
    sampler.replica(suspension(tb.load_tables(syn_dir, 0.197), 0.5, 0.23), 0.026, 10, 50.0, 1, obs_every=1.0)
    out = tmp_path / "h.json"
    code, err, waited = interrupt_while_running(
        ["run", "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--confinement", "0.197",
         "--np", "100", "--strain", "2e9", "--obs-every", "1000", "--out", str(out)])
    assert code == 130, err
    *progress, last = err.strip().splitlines()
    assert "interrupted" in last and "nothing was written" in last, err
    assert all(x.startswith("python -m hmc run: ") and " % of 2e+09 strain" in x for x in progress), err
    assert not out.exists() and list(tmp_path.iterdir()) == []
    # a chunk is ~0.2 s: the stop took well under the 30 s allowed (the record, not the test)
    print(f"stopped {waited:.2f} s after SIGINT")


def test_ctrl_c_stops_the_replica_threads(syn_dir):
    """KeyboardInterrupt in the main thread of a threaded run sets the stop event; the worker
    replicas end at their next chunk with :class:`hmc.sampler.Stopped` (here raised by a stop
    set before the run: no replica computes past its first chunk)."""
    import threading

    from hmc import sampler, tables as tb
    from hmc.model import suspension

    m = suspension(tb.load_tables(syn_dir, 0.197), 0.5, 0.23)
    stop = threading.Event()
    stop.set()
    with pytest.raises(sampler.Stopped):
        sampler.replica(m, 0.026, 100, 2e9, 1, obs_every=1000.0, stop=stop)


@pytest.mark.parametrize("code, words", [(errno.ENOSPC, "no space left on device"),
                                         (errno.EACCES, "permission denied"),
                                         (errno.ENOENT, "its folder vanished (removed during the run?)")],
                         ids=["full_disk", "no_permission", "folder_vanished"])
@pytest.mark.parametrize("cmd", ["run", "master"])
def test_a_write_fault_is_named_with_its_file(syn_dir, tmp_path, monkeypatch, capsys, cmd, code, words):
    """The outputs of every command are written by one function (atomically, margio.files):
    a fault of the file system is 'error: WORDS writing PATH', exit 1 (a failed run), and no
    output is left."""
    import margio.files as mf

    def fault(*a, **k):
        if code == errno.ENOENT:                 # the folder really goes
            import shutil

            shutil.rmtree(k["dir"])
        raise OSError(code, os.strerror(code))

    out = tmp_path / "out" / "o.json"
    args = [cmd, "--tables", str(syn_dir), "--xf", "0.5", "--n0", "0.026", "--xi", "0.23", "--out", str(out),
            *(["--np", "20", "--strain", "400"] if cmd == "run" else ["--cells", "32"])]
    monkeypatch.setattr(mf.tempfile, "mkstemp", fault)
    assert cli.main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == f"python -m hmc {cmd}: error: {words} writing {out}"
    assert [f for f in tmp_path.rglob("*") if f.is_file()] == []
