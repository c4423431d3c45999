"""Tables of capsules of other radii: the accessible region, the pair's cut-off and the
sidecar's radius, written by bie's table commands and refused by a reader of another radius."""
import json
import subprocess
import sys

import numpy as np
import pytest

from margio import tables as T

H = T.slit_width(0.197)


def test_unit_radius_keeps_the_papers_region_and_cutoff():
    assert T.accessible(H) == (1.0, H - 1.0)
    assert T.pair_cutoff() == T.pair_cutoff(1.0, 1.0) == T.DELTA_CUT == 2.5
    assert T.accessible(H, 0.5) == (0.5, H - 0.5)
    assert T.pair_cutoff(0.5, 1.0) == pytest.approx(1.875)


def _migration(radius, n=41):
    y = np.linspace(radius, H - radius, n + 2)[1:-1]
    return y, 0.01 * (0.5 * H - y)


def test_a_small_capsules_table_reaches_closer_to_the_wall(tmp_path):
    y, v = _migration(0.5)
    out = tmp_path / "migration_p.csv"
    # rows below y = a are outside a unit capsule's region
    with pytest.raises(T.TableError, match="accessible region"):
        T.write(out, "migration", y, v, H=H)
    T.write(out, "migration", y, v, H=H, radius=0.5, provenance={"command": "test"})
    assert json.loads(T.meta_path(out).read_text())["radius"] == 0.5
    x, _ = T.read(out, "migration", H=H, radius=0.5)
    assert x.size == y.size and 0.5 < x[0] < 1.0   # inside a unit capsule's exclusion
    with pytest.raises(T.TableError, match="radius 0.5 .* radius 1"):
        T.read(out, "migration", H=H)


def test_a_unit_table_without_a_radius_in_its_sidecar_reads_as_radius_a(tmp_path):
    y, v = _migration(1.0)
    out = tmp_path / "migration_s.csv"
    T.write(out, "migration", y, v, H=H, provenance={"command": "test"})
    meta = json.loads(T.meta_path(out).read_text())
    assert meta.pop("radius") == 1.0
    T.meta_path(out).write_text(json.dumps(meta))
    T.read(out, "migration", H=H)
    with pytest.raises(T.TableError, match="radius 1 .* radius 0.5"):
        T.read(out, "migration", H=H, radius=0.5)


def _collide_summary(path, offset, radii, delta):
    path.write_text(json.dumps({"scene": "collide", "ca": [0.1, 0.5], "offset": offset, "radii": radii,
                                "Delta": delta, "nsub": 1, "commit": None}))


def test_collision_table_of_an_unequal_pair_ends_at_its_cutoff(tmp_path):
    runs = []
    for d in (0.25, 0.5, 1.0, 1.875):
        p = tmp_path / f"d{d}.json"
        _collide_summary(p, d, [0.5, 1.0], [0.2 / d, 0.025 / d])
        runs.append(str(p))
    for pair, radius in (("sf", 0.5), ("fs", 1.0)):
        out = tmp_path / f"collision_{pair}.csv"
        r = subprocess.run([sys.executable, "-m", "bie", "collision-table", *runs, "--pair", pair,
                            "--out", str(out)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        meta = json.loads(T.meta_path(out).read_text())
        assert meta["radius"] == radius and meta["radii"] == [0.5, 1.0]
        d, _ = T.read(out, "collision", delta_cut=T.pair_cutoff(0.5, 1.0), radius=radius)
        assert d[-1] == 1.875
    # the same runs as a unit pair (no radii recorded) end short of the unit pair's cut-off
    for p in runs:
        s = json.loads(open(p).read())
        s.pop("radii")
        open(p, "w").write(json.dumps(s))
    r = subprocess.run([sys.executable, "-m", "bie", "collision-table", *runs, "--pair", "sf",
                        "--out", str(tmp_path / "unit.csv")], capture_output=True, text=True)
    assert r.returncode != 0 and "does not reach delta_cut=2.5" in r.stderr
