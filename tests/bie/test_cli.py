"""The bie command line: one-line errors, outputs, no partial files on failure."""
import errno
import json
import os
import subprocess
import sys

import pytest


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "bie", *args], capture_output=True,
                          text=True, cwd=cwd)


@pytest.mark.parametrize("args,word", [
    (["shear", "--ca", "0"], "Ca"),
    (["shear", "--ca", "-1"], "Ca"),
    (["shear", "--ca", "abc"], "Ca"),
    (["shear", "--ca", "0.2", "--nsub", "0"], "nsub"),
    (["shear", "--ca", "0.2", "--nsub", "6"], "nsub"),
    (["shear", "--ca", "0.2", "--strain", "-1"], "strain"),
    (["shear", "--ca", "0.2", "--dt", "0"], "dt"),
    (["shear", "--ca", "0.2", "--out", "x.txt"], ".vtu"),
    (["nonsense"], "invalid choice"),
    (["migrate", "--ca", "0.2", "--y0", "1.0", "--out", "o.json"], "overlaps the wall"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--tol", "0", "--out", "o.json"], "tol"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--shape", "missing.vtu", "--out", "o.json"], "not found"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--shape", "bad.vtu", "--out", "o.json"], "not a readable"),
    (["collide", "--ca", "0.2", "--offset", "0.5", "--out", "o.json"], "2 arguments"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "nan", "--out", "o.json"], "offset"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--x0", "1", "--out", "o.json"], "x0"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--shapes", "bad.vtu", "bad.vtu",
      "--out", "o.json"], "not a readable"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--resume", "--out", "o.json"],
     "needs --checkpoint"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--checkpoint", "c.npz", "--resume",
      "--out", "o.json"], "no checkpoint"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--checkpoint", "bad.vtu",
      "--out", "o.json"], ".npz"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--checkpoint-every", "0",
      "--out", "o.json"], "checkpoint-every"),
    (["shear", "--ca", "0.2", "--resume"], "needs --checkpoint"),
    (["shear", "--ca", "0.2", "--checkpoint", "c.npz", "--resume"], "no checkpoint"),
    (["shear", "--ca", "0.2", "--checkpoint", "bad.vtu"], ".npz"),
    (["shear", "--ca", "0.2", "--checkpoint-every", "-1"], "checkpoint-every"),
    (["migrate", "--ca", "0.2", "--y0", "9.5", "--geometry", "slit", "--out", "o.json"],
     "upper wall"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--geometry", "slit", "--box", "1.5",
      "--out", "o.json"], "smaller than the capsule"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--geometry", "slit", "--slit-tol", "0.5",
      "--out", "o.json"], "tolerance"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--geometry", "slit", "--confinement", "1.2",
      "--out", "o.json"], "confinement"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--geometry", "slit", "--slit-method", "fmm",
      "--out", "o.json"], "invalid choice"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--nsub", "1", "--geometry", "slit", "--box", "2.5",
      "--out", "o.json"], "half the period"),
    (["suspension", "--ca", "0.2", "0.5", "--xf", "0.25", "--phi", "0.12", "--n", "22",
      "--strain", "1", "--out", "run"], "not a whole number"),
    (["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.12", "--n", "0",
      "--strain", "1", "--out", "run"], "N ≥ 1"),
    (["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.45", "--n", "24",
      "--strain", "1", "--out", "run"], "too large to place"),
    (["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.12", "--n", "2",
      "--strain", "1", "--resume", "--out", "run"], "no checkpoint"),
    (["collision-table", "--pair", "xy", "--out", "o.csv", "r.json"], "invalid choice"),
    (["collision-table", "--pair", "sf", "--out", "o.csv", "missing.json"], "missing.json"),
])
def test_bad_arguments_one_line(args, word, tmp_path):
    (tmp_path / "bad.vtu").write_text("not a mesh")
    r = _run(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["bad.vtu"]       # nothing written


def test_suspension_writes_its_run_folder(tmp_path):
    r = _run("suspension", "--ca", "0.2", "0.5", "--xf", "0.5", "--phi", "0.05", "--n", "2",
             "--nsub", "1", "--strain", "0.2", "--record", "0.1", "--out", "run", "--quiet",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["n"] == 2 and out["strain"] == pytest.approx(0.2) and out["closest_approach"] > 0
    rows = (tmp_path / "run" / "series.csv").read_text().splitlines()
    assert rows[0] == "strain,capsule,species,x,y,z,D" and len(rows) == 1 + 2 * 3
    assert (tmp_path / "run" / "checkpoint.npz").exists()
    assert (tmp_path / "run" / "summary.json").exists()


def test_shear_writes_shape_and_summary(tmp_path):
    out = tmp_path / "shapes" / "Ca0.3.vtu"
    r = _run("shear", "--ca", "0.3", "--nsub", "1", "--strain", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    for key in ("D", "theta_deg", "stresslet", "volume_error", "steps", "dt", "wall_s"):
        assert key in summary
    assert out.exists() and out.with_suffix(".json").exists()
    assert "strain 1.00/1" in r.stderr           # progress line
    from margio.files import source_commit
    assert summary["commit"] == source_commit() and summary["commit"]   # the code that ran
    from bie.capsule import read_shape
    shape, rest = read_shape(out)
    assert shape.x.shape == rest.x.shape == (42, 3)


def test_blow_up_is_clear_error_and_leaves_nothing(tmp_path):
    out = tmp_path / "s.vtu"
    r = _run("shear", "--ca", "0.2", "--nsub", "2", "--strain", "3", "--dt", "0.5",
             "--out", str(out), "--quiet")
    assert r.returncode == 1
    line = r.stderr.strip().splitlines()
    assert len(line) == 1 and "step" in line[0] and "time step" in line[0], r.stderr
    assert not out.exists() and not out.with_suffix(".json").exists()


def _fake_runs(folder, scene, rows):
    paths = []
    for i, r in enumerate(rows):
        p = folder / f"{scene}{i}.json"
        p.write_text(json.dumps({"scene": scene, **r}))
        paths.append(str(p))
    return paths


def test_table_commands(tmp_path):
    mig = _fake_runs(tmp_path, "migrate", [
        {"ca": 0.2, "y0": y, "y_mean": y, "vm": 0.16 / y ** 2 * (1 - 0.6 / y ** 2), "converged": True}
        for y in (1.5, 2.0, 3.0, 5.0)])
    shear = tmp_path / "shape.json"
    shear.write_text(json.dumps({"scene": "shear", "ca": 0.2,
                                 "stresslet": [[0, 0, 0], [0, -3.5, 0], [0, 0, 0]]}))
    out = tmp_path / "tables" / "migration_s.csv"
    r = _run("migration-table", "--ca", "0.2", "--confinement", "0.197", "--shape-summary",
             str(shear), *mig, "--out", str(out))
    assert r.returncode == 0, r.stderr
    import numpy as np
    tab = np.loadtxt(out, delimiter=",", skiprows=1)
    assert out.read_text().startswith("y,vm") and tab.shape == (201, 2)
    assert tab[0, 1] > 0 > tab[-1, 1]
    r = _run("migration-table", "--ca", "0.5", "--confinement", "0.197", "--shape-summary",
             str(shear), *mig, "--out", str(tmp_path / "x.csv"))
    assert r.returncode == 2 and "Ca" in r.stderr and not (tmp_path / "x.csv").exists()

    col = _fake_runs(tmp_path, "collide", [{"ca": [0.2, 0.5], "offset": d, "Delta": [0.3 / d, 0.2 / d]}
                                           for d in (1.0, 0.5, 2.5)])
    for pair, first in (("sf", 0.6), ("fs", 0.4)):
        out = tmp_path / f"collision_{pair}.csv"
        r = _run("collision-table", *col, "--pair", pair, "--out", str(out))
        assert r.returncode == 0, r.stderr
        tab = np.loadtxt(out, delimiter=",", skiprows=1)
        assert out.read_text().startswith("delta,Delta")
        assert np.allclose(tab[:, 0], [0.5, 1.0, 2.5]) and abs(tab[0, 1] - first) < 1e-12
    r = _run("collision-table", *mig, "--pair", "sf", "--out", str(tmp_path / "y.csv"))
    assert r.returncode == 2 and "collide" in r.stderr


# ---- report the truth or refuse; outputs checked before the run; nothing left on failure ----
def _shape(tmp_path, ca, nsub, name):
    out = tmp_path / name
    r = _run("shear", "--ca", str(ca), "--nsub", str(nsub), "--strain", "0.2", "--quiet", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_table_sidecar_provenance_and_truncation_refused(tmp_path):
    """A table carries what made it; a truncated one is refused by hmc's reader."""
    from margio import tables as T
    col = _fake_runs(tmp_path, "collide", [{"ca": [0.2, 0.5], "nsub": 2, "offset": d,
                                            "Delta": [0.3 / d, 0.2 / d]} for d in (0.5, 1.0, 1.5, 2.0, 2.5)])
    out = tmp_path / "collision_sf.csv"
    assert _run("collision-table", *col, "--pair", "sf", "--out", str(out)).returncode == 0
    meta = json.loads(T.meta_path(out).read_text())
    assert meta["command"] == "python -m bie collision-table" and meta["ca"] == [0.2, 0.5]
    assert meta["nsub"] == 2 and meta["rows"] == 5 and meta["sha256"] == T.sha256_file(out)
    from margio.files import source_commit
    assert meta["commit"] == source_commit() and meta["run_commits"] == []  # the fake runs carry none
    T.read(out, "collision")
    with open(out, "r+b") as fh:
        fh.truncate(30)
    with pytest.raises(T.TableError, match="sidecar"):
        T.read(out, "collision")


@pytest.mark.parametrize("offsets,pair,word", [
    ((0.5, 1.0, 2.0), "sf", "does not reach delta_cut"),       # incomplete: refused, not written
    ((0.5, 1.0, 2.5), "ss", "homogeneous pair"),              # ss on s-f runs
    ((0.5, 1.0, 2.5), "ff", "homogeneous pair"),
])
def test_collision_table_refuses_incomplete_or_wrong_pair(tmp_path, offsets, pair, word):
    col = _fake_runs(tmp_path, "collide", [{"ca": [0.2, 0.5], "offset": d, "Delta": [0.3 / d, 0.2 / d]}
                                           for d in offsets])
    out = tmp_path / "t" / "collision.csv"
    r = _run("collision-table", *col, "--pair", pair, "--out", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and word in r.stderr, r.stderr
    assert not (tmp_path / "t").exists() or list((tmp_path / "t").iterdir()) == []


def test_collision_table_sf_needs_heterogeneous_runs(tmp_path):
    col = _fake_runs(tmp_path, "collide", [{"ca": [0.2, 0.2], "offset": d, "Delta": [0.3 / d, 0.3 / d]}
                                           for d in (0.5, 2.5)])
    r = _run("collision-table", *col, "--pair", "sf", "--out", str(tmp_path / "c.csv"))
    assert r.returncode == 2 and "s-f runs" in r.stderr
    r = _run("collision-table", *col, "--pair", "ss", "--ca", "0.5", "0.5", "--out", str(tmp_path / "c.csv"))
    assert r.returncode == 2 and "--ca 0.5 0.5" in r.stderr and not (tmp_path / "c.csv").exists()


def test_migrate_refuses_shape_of_other_ca_or_level(tmp_path):
    """--shape of another Ca or mesh level than --ca/--nsub."""
    shp = _shape(tmp_path, 0.5, 1, "Ca0.5.vtu")
    for args, word in ((["--ca", "0.2", "--nsub", "1"], "Ca 0.5"),
                       (["--ca", "0.5", "--nsub", "2"], "level-1")):
        r = _run("migrate", *args, "--y0", "2", "--shape", str(shp), "--quiet", "--out",
                 str(tmp_path / "m.json"))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and word in r.stderr, r.stderr
        assert "Traceback" not in r.stderr and not (tmp_path / "m.json").exists()


def test_collide_shapes_of_two_levels_one_line(tmp_path):
    a, b = _shape(tmp_path, 0.2, 1, "a.vtu"), _shape(tmp_path, 0.5, 2, "b.vtu")
    r = _run("collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--nsub", "1", "--shapes", str(a), str(b),
             "--quiet", "--out", str(tmp_path / "c.json"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "level-2" in r.stderr, r.stderr
    assert not (tmp_path / "c.json").exists()


def test_collide_checkpoint_and_resume(tmp_path):
    """--checkpoint keeps the state; an existing one is refused without --resume; --resume of
    a finished collision writes its summary again, the same Δ."""
    ckpt, a, b = tmp_path / "c.npz", tmp_path / "a.json", tmp_path / "b.json"
    args = ["collide", "--ca", "0.2", "0.2", "--offset", "1", "--nsub", "1", "--x0", "2",
            "--x-end", "2", "--quiet", "--checkpoint", str(ckpt)]
    r = _run(*args, "--out", str(a))
    assert r.returncode == 0 and ckpt.is_file(), r.stderr
    r = _run(*args, "--out", str(b))
    assert r.returncode == 2 and "pass --resume" in r.stderr and not b.exists()
    r = _run(*args, "--resume", "--out", str(b))
    assert r.returncode == 0, r.stderr
    da, db = (json.loads(p.read_text()) for p in (a, b))
    assert da["Delta"] == db["Delta"] and da["steps"] == db["steps"]


def test_collide_sigterm_keeps_the_state(tmp_path):
    """SIGTERM mid-collision (a batch system's time limit): exit 143 with one line, the state
    of the last whole step in --checkpoint, and --resume ends the pass with the Δ of a
    collision never stopped."""
    import numpy as np

    from bie.scenes.collide import CollideConfig
    from bie.scenes.driver import run
    from tests.bie._signals import terminate_after_checkpoint

    ckpt, out = tmp_path / "c.npz", tmp_path / "c.json"
    args = ["collide", "--ca", "0.2", "0.2", "--offset", "1", "--nsub", "1", "--x0", "5",
            "--x-end", "5", "--threads", "1", "--checkpoint-every", "0.2", "--checkpoint", str(ckpt)]
    terminate_after_checkpoint(args + ["--out", str(out)], ckpt)
    assert not out.exists()
    with np.load(ckpt) as z:
        stopped_at = json.loads(str(z["meta"]))["t"]
    ref = run(CollideConfig(ca=(0.2, 0.2), offset=1.0, nsub=1, x0=5.0, x_end=5.0))
    assert 0.2 <= stopped_at < ref["strain"]
    r = _run(*args, "--resume", "--quiet", "--out", str(out))
    assert r.returncode == 0, r.stderr
    done = json.loads(out.read_text())
    assert done["steps"] == ref["steps"]
    assert done["Delta"][0] == pytest.approx(ref["Delta"][0], rel=1e-9)


def test_shear_sigterm_keeps_the_state(tmp_path):
    """SIGTERM mid-shear: exit 143 with one line, no shape or summary, the state of the last
    whole step in --checkpoint; a fresh run refuses to overwrite it, and --resume ends the
    run with the steps and D of one never stopped."""
    from bie.scenes.driver import run
    from bie.scenes.shear import ShearConfig
    from margio.files import checkpoint_meta
    from tests.bie._signals import terminate_after_checkpoint

    ckpt, vtu = tmp_path / "s.npz", tmp_path / "s.vtu"
    args = ["shear", "--ca", "0.2", "--nsub", "1", "--strain", "30", "--threads", "1",
            "--checkpoint-every", "0.2", "--checkpoint", str(ckpt), "--out", str(vtu)]
    terminate_after_checkpoint(args, ckpt)
    assert not vtu.exists() and not vtu.with_suffix(".json").exists()
    stopped_at = checkpoint_meta(ckpt)["t"]
    assert 0.2 <= stopped_at < 30.0
    r = _run(*args, "--quiet")
    assert r.returncode == 2 and "pass --resume" in r.stderr and not vtu.exists(), r.stderr
    r = _run(*args, "--resume", "--quiet")
    assert r.returncode == 0, r.stderr
    done = json.loads(vtu.with_suffix(".json").read_text())
    ref = run(ShearConfig(ca=0.2, nsub=1, strain=30.0))
    assert done["steps"] == ref["steps"]
    assert done["D"] == pytest.approx(ref["D"], rel=1e-9)
    assert done["history"]["strain"][0] == 0.0 and done["history"]["strain"][-1] == 30.0


@pytest.mark.parametrize("args,word", [
    (["migrate", "--ca", "0.2", "--y0", "1e300", "--out", "o.json"], "y0 must be"),
    (["shear", "--ca", "1e-9", "--out", "s.vtu"], "steps"),                   # hours without a line
    (["shear", "--ca", "0.2", "--dt", "1e-9", "--out", "s.vtu"], "steps"),
    (["shear", "--ca", "0.2", "--out", "s.vtu", "--json", "s.vtu"], "same file"),
    (["shear", "--ca", "0.2", "--out", "d.vtu"], "is a directory"),
    (["shear", "--ca", "0.2", "--out", "f/s.vtu"], "not a directory"),
    (["migrate", "--ca", "0.2", "--y0", "2", "--out", "d"], "is a directory"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--out", "o.json", "--snapshots", "o.json"],
     ".pvd"),
    (["collide", "--ca", "0.2", "0.5", "--offset", "0.5", "--out", "d", "--snapshots", "s.pvd"],
     "is a directory"),
    (["collision-table", "--pair", "sf", "--out", "d", "f"], "is a directory"),
    (["migration-table", "--confinement", "0.197", "--shape-summary", "f", "--out", "x.csv", "--points",
      "0", "f"], "--points"),
])
def test_outputs_and_ranges_checked_before_the_run(tmp_path, args, word):
    """Refused at once, one line, exit 2, nothing written."""
    (tmp_path / "d.vtu").mkdir()
    (tmp_path / "d").mkdir()
    (tmp_path / "f").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    r = _run(*args, "--quiet", cwd=tmp_path) if args[0] in ("shear", "migrate", "collide") else \
        _run(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_failed_collide_leaves_no_snapshots(tmp_path):
    """A collide that fails (blow-up) leaves neither the summary nor a series."""
    out, snaps = tmp_path / "c.json", tmp_path / "snap" / "c.pvd"
    r = _run("collide", "--ca", "0.001", "0.002", "--offset", "0.5", "--nsub", "1", "--dt", "0.1", "--quiet",
             "--x0", "2", "--x-end", "2", "--out", str(out), "--snapshots", str(snaps))
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not out.exists() and not snaps.exists() and not snaps.with_suffix("").exists()
    assert not snaps.parent.exists() or list(snaps.parent.iterdir()) == []
    for _ in range(2):                             # a good run, then its rerun over the same series
        r = _run("collide", "--ca", "0.2", "0.5", "--offset", "2", "--nsub", "1", "--x0", "2", "--x-end", "2",
                 "--quiet", "--out", str(out), "--snapshots", str(snaps))
        assert r.returncode == 0, r.stderr
        assert sorted(p.name for p in snaps.parent.iterdir()) == ["c", "c.pvd"]   # no staging left
        frames = sorted(snaps.with_suffix("").iterdir())
        assert frames and snaps.read_text().count("<DataSet") == len(frames)
        assert all(f"c/{f.name}" in snaps.read_text() for f in frames)


def test_shortened_fixed_dt_is_reported(tmp_path):
    """A fixed --dt the solver shortened is reported as such."""
    out = tmp_path / "s.vtu"
    r = _run("shear", "--ca", "0.2", "--nsub", "1", "--strain", "0.5", "--dt", "0.3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    s = json.loads(out.with_suffix(".json").read_text())
    assert s["dt_requested"] == 0.3 and s["dt_shortened"] is True
    assert s["dt_mean"] == pytest.approx(s["strain"] / s["steps"]) and s["dt_mean"] < 0.3
    assert "shortened" in r.stderr


def test_broken_pipe_and_debug(tmp_path):
    """Output piped to a reader that closes (| head): no BrokenPipeError; --debug shows a traceback."""
    col = _fake_runs(tmp_path, "collide", [{"ca": [0.2, 0.5], "offset": d, "Delta": [0.3 / d, 0.2 / d]}
                                           for d in (0.5, 2.5)])
    cmd = [sys.executable, "-m", "bie", "collision-table", *col, "--pair", "sf", "--out",
           str(tmp_path / "c.csv")]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()                                   # the reader is gone before the summary
    err = p.stderr.read().decode()
    assert p.wait() == 0 and "Traceback" not in err and "BrokenPipe" not in err, err
    r = _run("collision-table", *col, "--pair", "ss", "--debug", "--out", str(tmp_path / "d.csv"))
    assert r.returncode != 0 and "Traceback" in r.stderr


@pytest.mark.parametrize("scene", ["shear", "migrate"])
def test_ctrl_c_without_a_checkpoint_writes_nothing(tmp_path, scene):
    """Ctrl-C (SIGINT) mid-run of a scene without --checkpoint: exit 130, one line saying that
    nothing was written, and no output (every output is written whole at the end)."""
    from tests.bie._signals import interrupt

    out = tmp_path / ("s.vtu" if scene == "shear" else "m.json")
    args = (["shear", "--ca", "0.2", "--nsub", "1", "--strain", "3000"] if scene == "shear" else
            ["migrate", "--ca", "0.2", "--y0", "2", "--nsub", "1", "--max-strain", "3000", "--tol", "1e-9"])
    line = interrupt(args + ["--threads", "1", "--out", str(out)], after=12.0)
    assert line == f"python -m bie {scene}: interrupted (Ctrl-C); nothing was written"
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_keeps_a_collision_checkpoint(tmp_path):
    """Ctrl-C mid-collision with --checkpoint: exit 130 and one line naming the checkpoint, which
    holds the state of the last whole step (a strain past the first save); no summary."""
    from margio.files import checkpoint_meta
    from tests.bie._signals import interrupt

    ckpt, out = tmp_path / "c.npz", tmp_path / "c.json"
    line = interrupt(["collide", "--ca", "0.2", "0.2", "--offset", "1", "--nsub", "1", "--x0", "5", "--x-end", "5",
                      "--threads", "1", "--checkpoint-every", "0.2", "--checkpoint", str(ckpt), "--out", str(out)],
                     checkpoint=ckpt)
    assert line == (f"python -m bie collide: interrupted (Ctrl-C); the state of the last whole step is in "
                    f"{ckpt}; --resume continues")
    assert not out.exists() and checkpoint_meta(ckpt)["t"] >= 0.2


def test_ctrl_c_stops_a_suspension_with_its_summary(tmp_path):
    """Ctrl-C mid-suspension: exit 130, one line naming the run folder, whose summary says the run
    stopped (a KeyboardInterrupt) at the strain reached."""
    from tests.bie._signals import interrupt

    out = tmp_path / "r"
    line = interrupt(["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.05", "--n", "2", "--nsub", "1",
                      "--strain", "50", "--seed", "1", "--record", "0.1", "--checkpoint-every", "0.2",
                      "--threads", "1", "--out", str(out)], checkpoint=out / "checkpoint.npz")
    assert line == (f"python -m bie suspension: interrupted (Ctrl-C); the run folder {out} keeps its series, "
                    f"checkpoint and summary; --resume continues")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "stopped" and "KeyboardInterrupt" in summary["failure"]
    assert 0 < summary["strain"] < 50


def test_resume_from_a_damaged_checkpoint_names_it(tmp_path):
    """`bie suspension --resume` on a checkpoint cut to half its size: exit 2, one line naming the
    file as damaged and what to do, no traceback; the run's series is left as it was."""
    out = tmp_path / "r"
    args = ["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.05", "--n", "2", "--nsub", "1",
            "--strain", "0.4", "--seed", "1", "--record", "0.1", "--checkpoint-every", "0.2", "--threads", "1",
            "--quiet", "--out", str(out)]
    assert _run(*args).returncode == 0
    ckpt = out / "checkpoint.npz"
    ckpt.write_bytes(ckpt.read_bytes()[: ckpt.stat().st_size // 2])
    series = (out / "series.csv").read_text()
    r = _run(*[a if a != "0.4" else "0.8" for a in args], "--resume")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{ckpt} is damaged" in lines[0] and "internal error" not in lines[0], r.stderr
    assert (out / "series.csv").read_text() == series


def test_full_disk_under_shear_out_names_the_file(tmp_path, monkeypatch, capsys):
    """No space left while `bie shear --out` writes its shape: exit 1, one line naming the file
    (not an internal error), and neither the shape nor a temporary file left."""
    import errno

    import meshio

    from bie import cli

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(meshio, "write", full)
    out = tmp_path / "s.vtu"
    code = cli.main(["shear", "--ca", "0.2", "--nsub", "1", "--strain", "0.2", "--threads", "1", "--quiet",
                     "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err == [f"python -m bie shear: failed: no space left on device writing {out}"], err
    assert list(tmp_path.iterdir()) == []


FAULTS = [(errno.ENOSPC, "no space left on device"), (errno.EACCES, "permission denied"),
          (errno.ENOENT, "its folder vanished (removed during the run?)")]


@pytest.mark.parametrize("code, words", FAULTS, ids=["full_disk", "no_permission", "folder_vanished"])
@pytest.mark.parametrize("cmd", ["shear", "migrate", "collide", "suspension"])
def test_every_scene_names_a_write_fault_with_its_file(tmp_path, monkeypatch, capsys, cmd, code, words):
    """Every output of every scene goes through margio.files.atomic_path: a fault of the file
    system there is one line 'failed: WORDS writing PATH', exit 1, never an internal error."""
    import margio.files as mf

    def fault(*a, **k):
        if code == errno.ENOENT:                 # the folder really goes
            import shutil

            shutil.rmtree(k["dir"])
        raise OSError(code, os.strerror(code))

    args = {"shear": ["shear", "--ca", "0.2", "--nsub", "1", "--strain", "0.2", "--out", str(tmp_path / "s.vtu")],
            "migrate": ["migrate", "--ca", "0.2", "--y0", "2", "--nsub", "1", "--window", "0.2", "--transient", "0",
                        "--max-strain", "0.4", "--out", str(tmp_path / "m.json")],
            "collide": ["collide", "--ca", "0.2", "0.2", "--offset", "1.0", "--nsub", "1", "--x0", "2",
                        "--x-end", "2", "--out", str(tmp_path / "c.json")],
            "suspension": ["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.05", "--n", "1", "--nsub",
                           "1", "--strain", "0.1", "--record", "0.1", "--out", str(tmp_path / "run")]}[cmd]
    monkeypatch.setattr(mf.tempfile, "mkstemp", fault)
    from bie.cli import main

    assert main([*args, "--quiet"]) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith(f"python -m bie {cmd}: failed: {words} writing {tmp_path}"), last
    assert "internal error" not in last


@pytest.mark.parametrize("cmd", ["shear", "collide"])
@pytest.mark.parametrize("damage", ["truncated", "not_zip"])
def test_resume_of_a_damaged_checkpoint_names_it_for_every_checkpointed_scene(tmp_path, capsys, cmd, damage):
    """`--resume` on a checkpoint cut short or replaced by other bytes: exit 2, one line naming
    it as damaged and what to do, and the file left as it was (the user may still recover it)."""
    from bie.cli import main

    ckpt = tmp_path / "c.npz"
    args = {"shear": ["shear", "--ca", "0.2", "--nsub", "1", "--strain", "0.3", "--out", str(tmp_path / "s.vtu")],
            "collide": ["collide", "--ca", "0.2", "0.2", "--offset", "1.0", "--nsub", "1", "--x0", "2",
                        "--x-end", "2", "--out", str(tmp_path / "c.json")]}[cmd]
    args += ["--checkpoint", str(ckpt), "--checkpoint-every", "0.1", "--quiet"]
    assert main(args) == 0
    bad = ckpt.read_bytes()[: ckpt.stat().st_size // 2] if damage == "truncated" else b"not a checkpoint"
    ckpt.write_bytes(bad)
    capsys.readouterr()
    assert main([*args, "--resume"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and f"{ckpt} is damaged (" in lines[0] and "--resume needs an intact checkpoint" in lines[0]
    assert ckpt.read_bytes() == bad


@pytest.mark.parametrize("code, words", FAULTS, ids=["full_disk", "no_permission", "folder_vanished"])
@pytest.mark.parametrize("cmd", ["migration-table", "collision-table"])
def test_the_table_commands_name_a_write_fault_with_its_file(tmp_path, monkeypatch, capsys, cmd, code, words):
    """The tables (and their sidecars) are written atomically too: the fault is one line naming the
    table, exit 1, and no table is left."""
    import margio.files as mf
    from bie.cli import main

    def fault(*a, **k):
        if code == errno.ENOENT:                 # the folder really goes
            import shutil

            shutil.rmtree(k["dir"])
        raise OSError(code, os.strerror(code))

    out = tmp_path / "tables" / "t.csv"
    if cmd == "migration-table":
        runs = _fake_runs(tmp_path, "migrate", [
            {"ca": 0.2, "y0": y, "y_mean": y, "vm": 0.16 / y ** 2 * (1 - 0.6 / y ** 2), "converged": True}
            for y in (1.5, 2.0, 3.0, 5.0)])
        shear = tmp_path / "shape.json"
        shear.write_text(json.dumps({"scene": "shear", "ca": 0.2, "stresslet": [[0, 0, 0], [0, -3.5, 0], [0, 0, 0]]}))
        args = ["migration-table", "--ca", "0.2", "--confinement", "0.197", "--shape-summary", str(shear), *runs]
    else:
        runs = _fake_runs(tmp_path, "collide", [{"ca": [0.2, 0.5], "offset": d, "Delta": [0.3 / d, 0.2 / d]}
                                                for d in (1.0, 0.5, 2.5)])
        args = ["collision-table", *runs, "--pair", "sf"]
    monkeypatch.setattr(mf.tempfile, "mkstemp", fault)
    assert main([*args, "--out", str(out)]) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith(f"python -m bie {cmd}: failed: {words} writing {out.parent}"), last
    assert not out.exists()


def test_the_suspension_cli_offers_every_start_of_the_scene():
    """--start takes exactly the scene's STARTS (the CLI names them without importing the scene)."""
    from bie.cli import build_parser
    from bie.scenes.suspension import STARTS

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    start = next(a for a in sub.choices["suspension"]._actions if a.dest == "start")
    assert tuple(start.choices) == STARTS
