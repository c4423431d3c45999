"""The bie command line: one-line errors, outputs, no partial files on failure."""
import json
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


def test_shear_writes_shape_and_summary(tmp_path):
    out = tmp_path / "shapes" / "Ca0.3.vtu"
    r = _run("shear", "--ca", "0.3", "--nsub", "1", "--strain", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    for key in ("D", "theta_deg", "stresslet", "volume_error", "steps", "dt", "wall_s"):
        assert key in summary
    assert out.exists() and out.with_suffix(".json").exists()
    assert "strain 1.00/1" in r.stderr           # progress line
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
                                           for d in (1.0, 0.5, 2.0)])
    for pair, first in (("sf", 0.6), ("fs", 0.4)):
        out = tmp_path / f"collision_{pair}.csv"
        r = _run("collision-table", *col, "--pair", pair, "--out", str(out))
        assert r.returncode == 0, r.stderr
        tab = np.loadtxt(out, delimiter=",", skiprows=1)
        assert out.read_text().startswith("delta,Delta")
        assert np.allclose(tab[:, 0], [0.5, 1.0, 2.0]) and abs(tab[0, 1] - first) < 1e-12
    r = _run("collision-table", *mig, "--pair", "sf", "--out", str(tmp_path / "y.csv"))
    assert r.returncode == 2 and "collide" in r.stderr
