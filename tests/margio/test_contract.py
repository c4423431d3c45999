"""The table contract: the writer refuses exactly what the reader refuses; atomic output."""
import ast
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from margio import files, tables as T

H = T.slit_width(0.197)
ROOT = Path(__file__).resolve().parents[2]

BAD = [
    ("migration", [1.5, 1.5, 3.0], [0.1, 0.0, -0.1], "strictly increasing"),
    ("migration", [0.5, 2.0, 3.0], [0.1, 0.0, -0.1], "accessible region"),
    ("migration", [1.5, 2.0, 11.0], [0.1, 0.0, -0.1], "outside the slit"),
    ("migration", [1.5, 2.0, 3.0], [0.1, np.nan, -0.1], "NaN/inf"),
    ("migration", [2.0], [0.1], "at least 2 data rows"),
    ("collision", [0.0, 0.5, 1.0], [0.3, 0.2, 0.1], "0<delta<=delta_cut"),
    ("collision", [0.5, 1.0, 3.0], [0.3, 0.2, 0.1], "0<delta<=delta_cut"),
    ("collision", [0.5, 1.0, 2.0], [0.3, np.inf, 0.1], "NaN/inf"),
]


@pytest.mark.parametrize("kind,x,v,rule", BAD)
def test_writer_refuses_and_writes_nothing(kind, x, v, rule, tmp_path):
    out = tmp_path / "t.csv"
    with pytest.raises(T.TableError, match=rule):
        T.write(out, kind, x, v, H=H)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind,x,v,rule", BAD)
def test_reader_refuses_the_same_tables(kind, x, v, rule, tmp_path):
    out = tmp_path / "t.csv"
    cols = T.KINDS[kind].columns
    out.write_text(",".join(cols) + "\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(x, v)))
    with pytest.raises(T.TableError, match=rule) as info:
        T.read(out, kind, H=H)
    assert str(out) in str(info.value) and T.KINDS[kind].rule in str(info.value)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.floats(-1.0, 12.0), st.just(float("nan"))), min_size=1, max_size=8),
       st.sampled_from(["migration", "collision"]))
def test_write_then_read_round_trip_or_refuse(tmp_path_factory, xs, kind):
    """Any table: either both refuse it, or what is written reads back to 10 digits."""
    x = np.array(xs)
    v = np.linspace(-0.1, 0.1, x.size)
    path = tmp_path_factory.mktemp("t") / f"{kind}.csv"
    try:
        T.check(kind, x, v, H=H)
    except T.TableError:
        with pytest.raises(T.TableError):
            T.write(path, kind, x, v, H=H)
        assert not path.exists()
        return
    T.write(path, kind, x, v, H=H)
    xr, vr = T.read(path, kind, H=H)
    assert np.allclose(xr, x, rtol=1e-9, atol=0) and np.allclose(vr, v, rtol=1e-9, atol=1e-300)


def test_atomic_path_leaves_target_on_failure(tmp_path):
    target = tmp_path / "a.json"
    files.write_json(target, {"x": 1})
    with pytest.raises(RuntimeError):
        with files.atomic_path(target) as tmp:
            tmp.write_text("partial")
            raise RuntimeError("killed")
    assert target.read_text() == '{\n "x": 1\n}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
    with pytest.raises(ValueError):
        files.write_json(tmp_path / "nan.json", {"x": float("nan")})
    assert not (tmp_path / "nan.json").exists()


def test_geometry_has_one_home():
    assert T.slit_width(0.197) == pytest.approx(2 / 0.197)
    assert T.accessible(10.0) == (1.0, 9.0)
    with pytest.raises(ValueError):
        T.slit_width(1.2)


def _imports(pkg):
    out = set()
    for f in (ROOT / pkg).rglob("*.py"):
        for n in ast.walk(ast.parse(f.read_text())):
            if isinstance(n, ast.Import):
                out |= {(f.name, a.name.split(".")[0]) for a in n.names}
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                out.add((f.name, n.module.split(".")[0]))
    return out


def test_bie_and_hmc_do_not_import_each_other():
    assert not [f for f, m in _imports("bie") if m == "hmc"]
    assert not [f for f, m in _imports("hmc") if m == "bie"]
    assert not [f for f, m in _imports("margio") if m in ("bie", "hmc")]
