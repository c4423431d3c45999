"""The bie → hmc tables: v_m(y) from migrate runs, Δ(δ) from collide runs.

*Migration.*  Far-field law (Smart & Leighton 1991; Ma & Graham 2005): a
force-free particle with stresslet S at height y above one wall migrates with

    v_w(y) = −(9/64π) S_yy / (μ y²),

with S_yy from the unbounded shear scene (S_yy < 0, so v_w > 0: away from
the wall).  The slit table combines BI points and this law: the ratio
r = v_w/v_ff of the measured points is interpolated (PCHIP) between them,
continued above the highest by the neglected O(a²/y²) term of the far field and
below the lowest linearly, and the two walls are superposed,

    v_m(y) = v_w(y) − v_w(H − y),   a < y < H − a.

*Slit runs* (``migrate --geometry slit``) measure v_m itself, both walls and
their interaction included: :func:`slit_migration_table` interpolates the
ratio r = v_m/[v_ff(y) − v_ff(H − y)] through them (PCHIP, continued beyond the
points as the one-wall fit is) and mirrors it about H/2, so
v_m is odd about H/2 and v_m(H/2) = 0 exactly; no superposition.

*Collisions.*  Δ(δ) of one capsule of a pair from the collide runs at each
offset, sorted by δ.

The files themselves obey the table contract :mod:`margio.tables`, which the
CLI applies before writing (``python -m bie migration-table | collision-table``).
"""
from __future__ import annotations

import numpy as np

from margio.tables import accessible, slit_width


def far_field_velocity(y, s_yy: float):
    """v_w = −(9/64π) S_yy / y² (μ = 1)."""
    return -9.0 / (64.0 * np.pi) * s_yy / np.asarray(y, dtype=float) ** 2


def fit_wall_velocity(y, v, s_yy: float):
    """v_w(y) = v_ff(y) r(y) through the BI points; returns a callable and a description.

    r = v/v_ff is interpolated through the points (PCHIP, Fritsch & Carlson 1980), continued
    above the highest point by the far-field correction r = 1 + (r_N − 1)(y_N/y)² (the
    neglected O(a²/y²) terms) and below the lowest point linearly from the two lowest points.
    A single point gets only the far-field correction.
    """
    from scipy.interpolate import PchipInterpolator

    y = np.asarray(y, dtype=float)
    v = np.asarray(v, dtype=float)
    if y.size == 0:
        raise ValueError("no migration points to fit")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(v))):
        raise ValueError("non-finite migration points")
    if s_yy >= 0:
        raise ValueError(f"S_yy = {s_yy} ≥ 0: a tank-treading capsule has S_yy < 0")
    order = np.argsort(y)
    y, v = y[order], v[order]
    if np.any(np.diff(y) <= 0):
        raise ValueError(f"repeated migration heights: {y.tolist()}")
    r = v / far_field_velocity(y, s_yy)
    inner = PchipInterpolator(y, r, extrapolate=False) if y.size > 1 else None
    slope = (r[1] - r[0]) / (y[1] - y[0]) if y.size > 1 else 0.0

    def ratio(yy):
        yy = np.asarray(yy, dtype=float)
        out = 1.0 + (r[-1] - 1.0) * (y[-1] / yy) ** 2
        if inner is not None:
            mid = (yy >= y[0]) & (yy <= y[-1])
            out = np.where(mid, inner(np.clip(yy, y[0], y[-1])), out)
            out = np.where(yy < y[0], r[0] + slope * (yy - y[0]), out)
        return out

    def vw(yy):
        return far_field_velocity(yy, s_yy) * ratio(yy)

    return vw, {"model": "v_ff(y) * r(y), r: PCHIP through the BI points, far-field tail",
                "heights": y.tolist(), "ratio": r.tolist()}


def migration_table(y, v, s_yy: float, confinement: float, n: int = 201, radius: float = 1.0):
    """Slit table v_m(y) = v_w(y) − v_w(H − y) on n points strictly inside (r, H − r) of
    the capsule's radius r."""
    height = slit_width(confinement)
    vw, coeffs = fit_wall_velocity(y, v, s_yy)
    yy = np.linspace(*accessible(height, radius), n + 2)[1:-1]
    vm = vw(yy) - vw(height - yy)
    if not np.all(np.isfinite(vm)):
        raise ValueError("migration table has non-finite values")
    return yy, vm, coeffs


def slit_migration_table(y, v, s_yy: float, confinement: float, n: int = 201, radius: float = 1.0):
    """Slit table v_m(y) from slit runs at heights r < y ≤ H/2 (odd about H/2) of a capsule
    of radius r, on n points strictly inside (r, H − r).

    Runs within 0.05a of H/2 (where v_m = 0 and the ratio is 0/0) only check
    the table's zero there: |v| must be below 1e-3 of the largest |v|.
    """
    height = slit_width(confinement)
    y = np.asarray(y, dtype=float)
    v = np.asarray(v, dtype=float)
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(v))):
        raise ValueError("non-finite migration points")
    if np.any(y > height / 2 + 1e-9) or np.any(y <= radius):
        raise ValueError(f"slit runs must lie in ({radius:g}, H/2 = {height / 2:.4g}]: got {y.tolist()}")
    mid = np.abs(y - height / 2) < 0.05
    if mid.any() and np.abs(v[mid]).max() > 1e-3 * np.abs(v).max():
        raise ValueError(f"a run at the midplane has v_m = {v[mid].tolist()}, not 0")
    vw, coeffs = fit_wall_velocity(y[~mid], v[~mid] / _two_wall_factor(y[~mid], height), s_yy)

    def vm(yy):
        low = np.minimum(yy, height - yy)
        return np.sign(height - 2 * yy) * vw(low) * np.abs(_two_wall_factor(low, height))

    yy = np.linspace(*accessible(height, radius), n + 2)[1:-1]
    out = vm(yy)
    if not np.all(np.isfinite(out)):
        raise ValueError("migration table has non-finite values")
    coeffs = {**coeffs, "model": "v_m = [v_ff(y) − v_ff(H − y)] r(y), r: PCHIP through the "
              "slit BI points, mirrored about H/2"}
    return yy, out, coeffs


def _two_wall_factor(y, height):
    """[v_ff(y) − v_ff(H − y)]/v_ff(y) = 1 − y²/(H − y)²."""
    y = np.asarray(y, dtype=float)
    return 1.0 - y**2 / (height - y) ** 2


def collision_table(runs: list[dict], which: int):
    """(δ, Δ) of capsule ``which`` (0 or 1) from collide summaries, sorted by δ.

    Offsets must be distinct and positive; Δ must be finite.
    """
    if not runs:
        raise ValueError("no collision runs given")
    d = np.array([r["offset"] for r in runs], dtype=float)
    v = np.array([r["Delta"][which] for r in runs], dtype=float)
    order = np.argsort(d)
    d, v = d[order], v[order]
    if np.any(np.diff(d) <= 0):
        raise ValueError(f"repeated offsets in the collision runs: {d.tolist()}")
    if not (np.all(np.isfinite(v)) and np.all(d > 0)):
        raise ValueError("non-finite displacement or non-positive offset in the runs")
    return d, v
