"""benchmarks/bie_scenes.py rigid and rigid-summary: the nearly rigid pair's mesh convergence per Ca,
from the stored passes and (slow) against this code's own nsub-2 and 3 passes."""
import csv
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bie_scenes as BS  # noqa: E402
from _common import richardson  # noqa: E402

from bie.scenes.collide import CollideConfig  # noqa: E402
from bie.scenes.driver import run  # noqa: E402

COLUMNS = ["ca", "delta", "nsub", "bending", "order", "near", "max_level", "dt_factor", "Delta",
           "min_gap", "failure"]


def _rows(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({"delta": 1.0, "bending": 1e-4, "order": 2, "near": 2.0, "max_level": 4,
                        "dt_factor": 0.5, "failure": "", **r})


def _level(ca, nsub, limit, c, p=2.0, gap=0.1, **kw):
    h = 2.0 ** (2 - nsub)                    # the edge, relative to nsub 2
    return {"ca": ca, "nsub": nsub, "Delta": limit - c * h ** p, "min_gap": gap - 0.01 * h ** p, **kw}


def test_order_limit_and_power_law_are_recovered(tmp_path, monkeypatch):
    monkeypatch.setattr(BS, "OUT", tmp_path)
    src = tmp_path / "rows.csv"
    # Δ∞ ∝ Ca^0.25; Ca 0.02 converges at order 2, Ca 0.01 at order 1.5; Ca 0.005 lacks nsub 4
    rows = [_level(0.02, n, 0.2, 0.02) for n in (2, 3, 4)]
    rows += [_level(0.01, n, 0.2 * 0.5 ** 0.25, 0.03, p=1.5) for n in (2, 3, 4)]
    rows += [_level(0.005, n, 0.15, 0.04) for n in (2, 3)]
    rows += [_level(0.02, 4, 0.5, 0.1, bending=0.0),                # another E_b: left out
             _level(0.02, 3, 0.5, 0.1, failure="overlap", Delta="")]   # a failed pass: left out
    _rows(src, rows)
    out = BS.rigid_summary(src)
    by = {r["ca"]: r for r in out}
    assert by[0.02]["order"] == pytest.approx(2.0) and by[0.02]["Delta_limit"] == pytest.approx(0.2)
    assert by[0.01]["order"] == pytest.approx(1.5)
    assert by[0.01]["Delta_limit"] == pytest.approx(0.2 * 0.5 ** 0.25)
    assert by[0.02]["gap_limit"] == pytest.approx(0.1)
    assert by[0.005]["levels"] == "2 3" and np.isnan(by[0.005]["Delta_limit"])
    assert (tmp_path / "rigid_pair_summary.csv").is_file()
    assert (tmp_path / "rigid_pair_convergence.png").stat().st_size > 10_000


def test_two_rows_of_one_level_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(BS, "OUT", tmp_path)
    src = tmp_path / "rows.csv"
    _rows(src, [_level(0.02, 2, 0.2, 0.02), _level(0.02, 2, 0.21, 0.02)])
    with pytest.raises(ValueError, match="two rows for Ca 0.02 at nsub 2"):
        BS.rigid_summary(src, figure=False)


def test_the_stored_rows_converge_at_every_ca(tmp_path, monkeypatch):
    """The committed rows (data/benchmarks/rigid_pair.csv): every Ca converges from below to a
    displacement that is not the rigid-sphere 0 — Ca 0.02 and 0.01 at second order, Ca 0.005
    (whose nsub-2 level lags the most) at an observed order above 1 — and the limit falls with
    Ca as a small power."""
    monkeypatch.setattr(BS, "OUT", tmp_path)
    out = {r["ca"]: r for r in BS.rigid_summary(ROOT / "data/benchmarks/rigid_pair.csv", figure=False)}
    for ca in (0.02, 0.01):
        assert 1.8 <= out[ca]["order"] <= 2.3 and out[ca]["Delta_limit"] > 0.15
    r = out[0.005]
    d = [r[f"Delta_n{n}"] for n in (2, 3, 4)]
    assert d[0] < d[1] < d[2] and d[2] - d[1] < 0.5 * (d[1] - d[0])    # observed order > 1
    assert r["order"] > 1.0
    assert r["Delta_limit"] > 0.1 and r["Delta_limit"] - r["Delta_n4"] < 0.05 * r["Delta_limit"]
    g = [r[f"gap_n{n}"] for n in (2, 3, 4)]             # the film opens, converging
    assert g[0] < g[1] < g[2] and g[2] - g[1] < 0.5 * (g[1] - g[0])
    ca = np.array([0.02, 0.01, 0.005])
    lim = [out[c]["Delta_limit"] for c in ca]
    assert lim[0] > lim[1] > lim[2]                     # falls with Ca ...
    q = np.polyfit(np.log(ca), np.log(lim), 1)[0]
    assert 0.0 < q < 0.5, q                             # ... as a small power


def _rigid_pair_row(ca, nsub):
    """The stored δ = 1, E_b = 1e-4 pass (benchmarks/bie_scenes.py rigid; provenance in
    data/benchmarks/README.md): an nsub-4 pass takes hours, so a test reads it."""
    return BS.rigid_levels(ROOT / "data" / "benchmarks" / "rigid_pair.csv")[(ca, nsub)]


@pytest.mark.slow
def test_close_pair_displacement_converges_to_a_physical_value():
    """Ca 0.02, δ = 1: Δ rises with the mesh because it converges from below, at second order,
    to Δ ≈ 0.176 — a physical displacement, not one that tends to the rigid-sphere 0.

    nsub 2 and 3 are run here; the nsub-4 pass (18401 steps, 1.5 h) is the stored row.
    Measured: Δ 0.1536, 0.1707, 0.1748; order 2.05; Richardson 0.1761; min node gap 0.146,
    0.156, 0.160.
    """
    r = {n: run(CollideConfig(ca=(0.02, 0.02), offset=1.0, nsub=n, x0=3.0, x_end=3.0, bending=1e-4))
         for n in (2, 3)}
    d = {n: v["Delta"][0] for n, v in r.items()}
    row = _rigid_pair_row(0.02, 4)
    d[4] = float(row["Delta"])
    for n in (2, 3):                                   # the stored rows are what this code gives
        assert abs(d[n] - float(_rigid_pair_row(0.02, n)["Delta"])) <= 1e-3, (n, d[n])
    assert d[2] < d[3] < d[4]                          # from below, monotonically
    limit, order, _ = richardson([d[2], d[3], d[4]])   # the edge halves each level
    assert 1.7 <= order <= 2.4, order
    assert limit > 0.15 and limit - d[4] < 0.02 * limit
    # the film converges with Δ and stays open
    gaps = [r[2]["min_gap"], r[3]["min_gap"], float(row["min_gap"])]
    assert gaps[0] < gaps[1] < gaps[2] and gaps[2] - gaps[1] < 0.5 * (gaps[1] - gaps[0])


@pytest.mark.slow
def test_nearly_rigid_pair_converges_to_a_soft_lubrication_displacement():
    """Ca 0.005, δ = 1 — the pair the issue expected to approach the rigid-sphere Δ → 0.

    It does not: like Ca 0.02 and 0.01, Δ rises with the mesh because it converges from
    below, to a displacement that is not 0, through a lubrication film that opens with the
    mesh.  nsub 2 is run here (17366 steps): this code gives the stored nsub-2 row, and
    lies below the stored nsub 3 and 4 (36116 and 73850 steps, the nsub-4 pass 3.6 h on
    two threads).  The convergence of the stored rows — order, Richardson limit, film, the
    Ca power law — is asserted by tests/bie/test_rigid_summary_script.py, through the
    summary that computes it.
    Measured: Δ 0.1019, 0.1352, 0.1413 (order 2.47, Richardson 0.1426); min node gap 0.065,
    0.093, 0.097; the limits 0.176, 0.163, 0.143 at Ca 0.02, 0.01, 0.005 go as Ca^0.15.
    """
    ca = 0.005
    rows = {n: _rigid_pair_row(ca, n) for n in (2, 3, 4)}
    s = run(CollideConfig(ca=(ca, ca), offset=1.0, nsub=2, x0=3.0, x_end=3.0, bending=1e-4))
    assert abs(s["Delta"][0] - float(rows[2]["Delta"])) <= 1e-3, s["Delta"][0]
    assert abs(s["min_gap"] - float(rows[2]["min_gap"])) <= 1e-3, s["min_gap"]
    d = [s["Delta"][0], float(rows[3]["Delta"]), float(rows[4]["Delta"])]
    assert d[0] < d[1] < d[2]                          # from below, monotonically
    gaps = [s["min_gap"], float(rows[3]["min_gap"]), float(rows[4]["min_gap"])]
    assert gaps[0] < gaps[1] < gaps[2]                 # the film opens with the mesh
