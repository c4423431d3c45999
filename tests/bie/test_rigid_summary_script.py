"""``python -m benchmarks bie rigid-summary``: the nearly rigid pair's mesh convergence per Ca, from
the stored passes and (slow) against this code's own nsub-2 and 3 passes."""
import csv
import functools
import tempfile
from pathlib import Path

import numpy as np
import pytest

from bie.scenes.collide import CollideConfig
from bie.scenes.driver import run
from tests._bench import ROOT, run_benchmark

COLUMNS = ["ca", "delta", "nsub", "bending", "order", "near", "max_level", "dt_factor", "Delta",
           "min_gap", "failure"]
STORED = ROOT / "data" / "benchmarks" / "rigid_pair.csv"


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


def summary(rows: Path, out: Path, *extra) -> dict:
    """The summary rows by Ca (floats where numbers) of ``bie rigid-summary --rows ROWS``."""
    run_benchmark("bie", "rigid-summary", "--rows", rows, "--out-dir", out, *extra, cwd=out)

    def value(v):
        try:
            return float(v)
        except ValueError:
            return v
    with open(out / "rigid_pair_summary.csv") as fh:
        return {float(r["ca"]): {k: value(v) if k != "levels" else v for k, v in r.items()}
                for r in csv.DictReader(fh)}


def test_order_limit_and_power_law_are_recovered(tmp_path):
    src = tmp_path / "rows.csv"
    # Δ∞ ∝ Ca^0.25; Ca 0.02 converges at order 2, Ca 0.01 at order 1.5; Ca 0.005 lacks nsub 4
    rows = [_level(0.02, n, 0.2, 0.02) for n in (2, 3, 4)]
    rows += [_level(0.01, n, 0.2 * 0.5 ** 0.25, 0.03, p=1.5) for n in (2, 3, 4)]
    rows += [_level(0.005, n, 0.15, 0.04) for n in (2, 3)]
    rows += [_level(0.02, 4, 0.5, 0.1, bending=0.0),                # another E_b: left out
             _level(0.02, 3, 0.5, 0.1, failure="overlap", Delta="")]   # a failed pass: left out
    _rows(src, rows)
    by = summary(src, tmp_path)
    assert by[0.02]["order"] == pytest.approx(2.0) and by[0.02]["Delta_limit"] == pytest.approx(0.2)
    assert by[0.01]["order"] == pytest.approx(1.5)
    assert by[0.01]["Delta_limit"] == pytest.approx(0.2 * 0.5 ** 0.25)
    assert by[0.02]["gap_limit"] == pytest.approx(0.1)
    assert by[0.005]["levels"] == "2 3" and np.isnan(by[0.005]["Delta_limit"])
    assert (tmp_path / "rigid_pair_convergence.png").stat().st_size > 10_000


def test_two_rows_of_one_level_are_refused(tmp_path):
    src = tmp_path / "rows.csv"
    _rows(src, [_level(0.02, 2, 0.2, 0.02), _level(0.02, 2, 0.21, 0.02)])
    r = run_benchmark("bie", "rigid-summary", "--rows", src, "--out-dir", tmp_path, "--no-figure",
                      cwd=tmp_path, expect=1)
    assert "two rows for Ca 0.02 at nsub 2" in r.stderr


@functools.lru_cache(maxsize=1)
def stored() -> dict:
    """The summary of the committed rows (data/benchmarks/rigid_pair.csv)."""
    return summary(STORED, Path(tempfile.mkdtemp(prefix="rigid_summary_")), "--no-figure")


def _stored_pass(ca, nsub):
    """Δ and the smallest node gap of the stored δ = 1, E_b = 1e-4 pass at (Ca, nsub) (provenance:
    data/benchmarks/rigid_pair.csv.json): an nsub-4 pass takes hours, so a test reads it."""
    r = stored()[ca]
    return r[f"Delta_n{nsub}"], r[f"gap_n{nsub}"]


def _richardson(d):
    """(limit, observed order) of three levels whose edge halves each time."""
    p = np.log2((d[1] - d[0]) / (d[2] - d[1]))
    return d[2] + (d[2] - d[1]) / (2.0 ** p - 1.0), p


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
    d[4], gap4 = _stored_pass(0.02, 4)
    for n in (2, 3):                                   # the stored rows are what this code gives
        assert abs(d[n] - _stored_pass(0.02, n)[0]) <= 1e-3, (n, d[n])
    assert d[2] < d[3] < d[4]                          # from below, monotonically
    limit, order = _richardson([d[2], d[3], d[4]])     # the edge halves each level
    assert 1.7 <= order <= 2.4, order
    assert limit > 0.15 and limit - d[4] < 0.02 * limit
    # the film converges with Δ and stays open
    gaps = [r[2]["min_gap"], r[3]["min_gap"], gap4]
    assert gaps[0] < gaps[1] < gaps[2] and gaps[2] - gaps[1] < 0.5 * (gaps[1] - gaps[0])


@pytest.mark.slow
def test_nearly_rigid_pair_converges_to_a_soft_lubrication_displacement():
    """Ca 0.005, δ = 1 — nearly rigid, so one might expect the rigid-sphere Δ → 0.

    It does not: like Ca 0.02 and 0.01, Δ rises with the mesh because it converges from
    below, to a displacement that is not 0, through a lubrication film that opens with the
    mesh.  nsub 2 is run here (17366 steps): this code gives the stored nsub-2 row, and
    lies below the stored nsub 3 and 4 (36116 and 73850 steps, the nsub-4 pass 3.6 h on
    two threads).  The stored rows' convergence — order, Richardson limit, film, the Ca power
    law — is what ``python -m benchmarks bie rigid-summary`` prints (data/benchmarks/README.md).
    Measured: Δ 0.1019, 0.1352, 0.1413 (order 2.47, Richardson 0.1426); min node gap 0.065,
    0.093, 0.097; the limits 0.176, 0.163, 0.143 at Ca 0.02, 0.01, 0.005 go as Ca^0.15.
    """
    ca = 0.005
    rows = {n: _stored_pass(ca, n) for n in (2, 3, 4)}
    s = run(CollideConfig(ca=(ca, ca), offset=1.0, nsub=2, x0=3.0, x_end=3.0, bending=1e-4))
    assert abs(s["Delta"][0] - rows[2][0]) <= 1e-3, s["Delta"][0]
    assert abs(s["min_gap"] - rows[2][1]) <= 1e-3, s["min_gap"]
    d = [s["Delta"][0], rows[3][0], rows[4][0]]
    assert d[0] < d[1] < d[2]                          # from below, monotonically
    gaps = [s["min_gap"], rows[3][1], rows[4][1]]
    assert gaps[0] < gaps[1] < gaps[2]                 # the film opens with the mesh
