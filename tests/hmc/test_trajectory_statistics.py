"""hmc.observables.trajectory_statistics: d-hat and n-hat of recorded (BI) trajectories."""
import numpy as np
import pytest

from hmc import observables as obs

H = 2 / 0.197


def _uniform(T, N, seed=0):
    return np.random.default_rng(seed).uniform(1.0, H - 1.0, (T, N))


def test_uniform_independent_records():
    """iid uniform centres: d-hat = (H − 2)/(2H), n-hat = H/(H − 2) in every bin, τ ≈ one record."""
    T, N = 4000, 24
    sp = np.array([0, 1] * 12)
    st = obs.trajectory_statistics(np.arange(T) * 0.5, _uniform(T, N), sp, H, n_bins=10)
    exact = (H - 2) / (2 * H)
    assert np.all(np.abs(st["dhat"] - exact) <= 4 * st["dhat_err"])
    assert np.all(np.abs(st["nhat"] - H / (H - 2)) <= 5 * st["nhat_err"])
    assert st["tau"] <= 1.5 * 0.5 and st["error_reliable"]
    assert st["dhat_t"].shape == (T, 2)


def test_transient_start_is_discarded():
    """All centres on the midplane for the first 500 records, then uniform: MSER finds it."""
    T, N = 3000, 12
    y = _uniform(T, N, seed=1)
    y[:500] = H / 2
    st = obs.trajectory_statistics(np.arange(T) * 1.0, y, np.zeros(N, int), H)
    assert 400 <= st["burn_strain"] <= 1500
    assert abs(st["dhat"][0] - (H - 2) / (2 * H)) <= 4 * st["dhat_err"][0]


def test_short_or_correlated_run_is_flagged():
    """A slowly drifting series (τ ≫ the window/40) is error_reliable false."""
    T, N = 400, 4
    t = np.arange(T) * 1.0
    y = H / 2 + (H / 2 - 1.5) * np.sin(2 * np.pi * t / 300.0)[:, None] * np.ones((1, N))
    st = obs.trajectory_statistics(t, y, np.zeros(N, int), H, burn_in=0.0)
    assert not st["error_reliable"]


def test_bad_trajectories_are_refused():
    with pytest.raises(ValueError, match="shapes disagree"):
        obs.trajectory_statistics(np.arange(10.0), np.ones((10, 3)), [0, 1], H)
    with pytest.raises(ValueError, match="increasing strain"):
        obs.trajectory_statistics(np.zeros(10), np.ones((10, 2)) * 3, [0, 1], H)
    with pytest.raises(FloatingPointError):
        obs.trajectory_statistics(np.arange(10.0), np.full((10, 2), np.nan), [0, 1], H)


def test_read_series_round_trip(tmp_path):
    rows = ["strain,capsule,species,x,y,z,D"]
    for k, t in enumerate((0.0, 0.5, 1.0)):
        for c in range(3):
            rows.append(f"{t},{c},{c % 2},0.1,{1.5 + c + k},0.2,0.01")
    p = tmp_path / "series.csv"
    p.write_text("\n".join(rows) + "\n")
    t, y, sp = obs.read_series(p)
    assert t.tolist() == [0.0, 0.5, 1.0] and sp.tolist() == [0, 1, 0]
    assert y[2].tolist() == [3.5, 4.5, 5.5]
    p.write_text("\n".join(rows[:-1]) + "\n")
    with pytest.raises(ValueError, match="once each"):
        obs.read_series(p)
