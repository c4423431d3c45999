"""Incomplete, implausible or edited tables are refused; output paths
are checked before any work."""
import json
import os

import numpy as np
import pytest

from margio import files, tables as T

H = T.slit_width(0.197)
LO, HI = T.accessible(H)


def _mig(n=201, amp=0.05):
    y = np.linspace(LO, HI, n + 2)[1:-1]  # the bie writer's grid
    return y, amp * (1 / y**2 - 1 / (H - y) ** 2)


def _col(n=8):
    d = np.linspace(T.DELTA_CUT / n, T.DELTA_CUT, n)
    return d, 0.3 * (1 - (d / T.DELTA_CUT) ** 2) ** 2 + 0.01


def _truncate(path, size):
    with open(path, "r+b") as fh:
        fh.truncate(size)


def test_full_tables_pass():
    T.check("migration", *_mig(), H=H)
    T.check("migration", *_mig(n=10), H=H)  # coarse but spanning: ends one spacing inside
    T.check("collision", *_col(), H=H)


@pytest.mark.parametrize("kind", ["migration", "collision"])
def test_truncated_table_refused_with_and_without_sidecar(tmp_path, kind):
    """`truncate -s 60` of a cached table no longer passes."""
    x, v = _mig() if kind == "migration" else _col(40)
    path = tmp_path / f"{kind}_x.csv"
    T.write(path, kind, x, v, H=H, provenance={"command": "test", "ca": 0.2, "nsub": 2})
    assert T.meta_path(path).is_file()
    T.read(path, kind, H=H)                                # intact: reads
    _truncate(path, 60)
    with pytest.raises(T.TableError, match="sidecar"):     # the sidecar's row count / checksum
        T.read(path, kind, H=H)
    T.meta_path(path).unlink()                             # no sidecar: the completeness rule
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:-1]))  # whole rows only
    assert len(path.read_text().splitlines()) >= 3
    with pytest.raises(T.TableError, match="incomplete table"):
        T.read(path, kind, H=H)


def test_collision_table_must_reach_delta_cut():
    d, D = _col()
    with pytest.raises(T.TableError, match="does not reach delta_cut"):
        T.check("collision", d[:-1], D[:-1], H=H)
    T.check("collision", d[:-1], D[:-1], H=H, delta_cut=float(d[-2]))  # its own cut-off: complete


@pytest.mark.parametrize("part", ["lower", "upper"])
def test_migration_table_must_span_accessible_region(part):
    y, v = _mig()
    keep = slice(0, 150) if part == "lower" else slice(50, None)
    with pytest.raises(T.TableError, match="not the accessible region"):
        T.check("migration", y[keep], v[keep], H=H)


def test_edited_value_is_refused_by_checksum(tmp_path):
    path = tmp_path / "collision_ss.csv"
    d, D = _col()
    T.write(path, "collision", d, D, H=H, provenance={"command": "test"})
    text = path.read_text().splitlines()
    a, b = text[3].split(",")
    text[3] = f"{a},{float(b) * 1.5!r}"                   # same rows, one value changed
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(T.TableError, match="sha256 differs"):
        T.read(path, "collision", H=H)


def test_provenance_sidecar_and_record(tmp_path):
    path = tmp_path / "migration_s.csv"
    y, v = _mig()
    T.write(path, "migration", y, v, H=H, provenance={"command": "python -m bie migration-table",
                                                      "ca": 0.2, "nsub": 2})
    meta = json.loads(T.meta_path(path).read_text())
    assert meta["rows"] == y.size and meta["ca"] == 0.2 and meta["nsub"] == 2
    assert meta["sha256"] == T.sha256_file(path)
    rec = T.provenance(path)
    assert rec["sha256"] == meta["sha256"] and rec["made_by"]["command"].startswith("python -m bie")
    # rewritten without provenance: the stale sidecar goes, the table stays readable
    T.write(path, "migration", y, 0.5 * v, H=H)
    assert not T.meta_path(path).exists()
    assert T.provenance(path)["made_by"] is None
    T.read(path, "migration", H=H)


def test_unreadable_sidecar_refused(tmp_path):
    path = tmp_path / "collision_ss.csv"
    T.write(path, "collision", *_col(), H=H)
    T.meta_path(path).write_text("{not json")
    with pytest.raises(T.TableError, match="not readable JSON"):
        T.read(path, "collision", H=H)


@pytest.mark.parametrize("kind,change,rule", [
    ("collision", lambda x, v: (x, v - 0.5), "away from its partner"),
    ("collision", lambda x, v: (x, v * 100), "larger than the accessible region"),
    ("migration", lambda x, v: (x, -v), "towards the nearer wall"),
    ("migration", lambda x, v: (x, v * 1000), "faster than the shear velocity"),
])
def test_implausible_values_refused_naming_the_rule(tmp_path, kind, change, rule):
    """Negative Δ, wall-ward v_m, values orders of magnitude off."""
    x, v = change(*(_mig() if kind == "migration" else _col()))
    with pytest.raises(T.TableError, match=rule):
        T.check(kind, x, v, H=H)
    path = tmp_path / "t.csv"
    with pytest.raises(T.TableError, match=rule):
        T.write(path, kind, x, v, H=H)
    assert not path.exists()


def test_check_outputs_before_work(tmp_path):
    """A directory, a duplicate, an input or an impossible folder is refused."""
    (tmp_path / "d").mkdir()
    (tmp_path / "f").write_text("x")
    ok = {"--out": tmp_path / "new" / "deeper" / "o.json"}
    files.check_outputs(ok)
    assert not (tmp_path / "new").exists()                 # nothing created
    cases = [
        ({"--out": tmp_path / "d"}, "is a directory"),
        ({"--out": tmp_path / "a.vtu", "--json": tmp_path / "." / "a.vtu"}, "same file"),
        ({"--out": tmp_path / "f" / "o.json"}, "not a directory"),
    ]
    for outs, msg in cases:
        with pytest.raises(ValueError, match=msg):
            files.check_outputs(outs)
    with pytest.raises(ValueError, match="also an input"):
        files.check_outputs({"--out": tmp_path / "f"}, inputs=[tmp_path / "f"])
    if os.geteuid() != 0:                                  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        with pytest.raises(ValueError, match="permission denied"):
            files.check_outputs({"--out": ro / "o.json"})
