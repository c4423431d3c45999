"""hmc.suspension_runs: d-hat and n-hat of recorded (BI) trajectories and run folders."""
import numpy as np
import pytest

from hmc import observables as obs
from hmc import suspension_runs as sruns
from margio import runfolder

H = 2 / 0.197


def _uniform(T, N, seed=0):
    return np.random.default_rng(seed).uniform(1.0, H - 1.0, (T, N))


def test_uniform_independent_records():
    """iid uniform centres: d-hat = (H − 2)/(2H), n-hat = H/(H − 2) in every bin, τ ≈ one record."""
    T, N = 4000, 24
    sp = np.array([0, 1] * 12)
    st = sruns.trajectory_statistics(np.arange(T) * 0.5, _uniform(T, N), sp, H, n_bins=10)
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
    st = sruns.trajectory_statistics(np.arange(T) * 1.0, y, np.zeros(N, int), H)
    assert 400 <= st["burn_strain"] <= 1500
    assert abs(st["dhat"][0] - (H - 2) / (2 * H)) <= 4 * st["dhat_err"][0]


def test_short_or_correlated_run_is_flagged():
    """A slowly drifting series (τ ≫ the window/40) is error_reliable false."""
    T, N = 400, 4
    t = np.arange(T) * 1.0
    y = H / 2 + (H / 2 - 1.5) * np.sin(2 * np.pi * t / 300.0)[:, None] * np.ones((1, N))
    st = sruns.trajectory_statistics(t, y, np.zeros(N, int), H, burn_in=0.0)
    assert not st["error_reliable"]


def test_particles_that_keep_their_layers_make_the_error_unreliable():
    """Each particle fluctuates quickly about its own height, never leaving it (a layered suspension):
    tau_int of d-hat is one record and the window is long, yet a species' d-hat is only what its
    particles' heights make it, so error_reliable is false (capsule_memory near 1 > 3/sqrt(N));
    the same particles exchanging heights (iid) have memory within 3/sqrt(N) of 0."""
    T, N = 4000, 24
    rng = np.random.default_rng(8)
    home = rng.uniform(1.5, H - 1.5, N)
    y = home + rng.normal(0, 0.3, (T, N))
    sp = np.array([0, 1] * 12)
    st = sruns.trajectory_statistics(np.arange(T) * 0.5, y, sp, H, burn_in=0.0)
    assert st["tau"] <= 1.5 * 0.5                       # d-hat(t) itself decorrelates at once
    assert st["capsule_memory"] > 0.9 and st["memory_limit"] == pytest.approx(3 / np.sqrt(N))
    assert not st["error_reliable"]
    free = sruns.trajectory_statistics(np.arange(T) * 0.5, _uniform(T, N, seed=9), sp, H, burn_in=0.0)
    assert abs(free["capsule_memory"]) < free["memory_limit"] and free["error_reliable"]
    assert np.isnan(sruns.capsule_memory(y[:, :2], H))


def test_bad_trajectories_are_refused():
    with pytest.raises(ValueError, match="shapes disagree"):
        sruns.trajectory_statistics(np.arange(10.0), np.ones((10, 3)), [0, 1], H)
    with pytest.raises(ValueError, match="increasing strain"):
        sruns.trajectory_statistics(np.zeros(10), np.ones((10, 2)) * 3, [0, 1], H)
    with pytest.raises(FloatingPointError):
        sruns.trajectory_statistics(np.arange(10.0), np.full((10, 2), np.nan), [0, 1], H)


def test_read_series_round_trip(tmp_path):
    rows = ["strain,capsule,species,x,y,z,D"]
    for k, t in enumerate((0.0, 0.5, 1.0)):
        for c in range(3):
            rows.append(f"{t},{c},{c % 2},0.1,{1.5 + c + k},0.2,0.01")
    p = tmp_path / "series.csv"
    p.write_text("\n".join(rows) + "\n")
    t, y, sp = runfolder.read_series(p)
    assert t.tolist() == [0.0, 0.5, 1.0] and sp.tolist() == [0, 1, 0]
    assert y[2].tolist() == [3.5, 4.5, 5.5]
    p.write_text("\n".join(rows[:-1]) + "\n")
    with pytest.raises(ValueError, match="once each"):
        runfolder.read_series(p)


def test_relaxation_fit_recovers_a_known_time():
    """d(t) = 0.45 + 0.2 e^{−t/40} with noise 0.005, 300 strain: τ within 3 σ of 40, resolved."""
    t = np.arange(0.0, 300.0, 0.5)
    d = 0.45 + 0.2 * np.exp(-t / 40.0) + np.random.default_rng(3).normal(0, 0.005, t.size)
    f = sruns.relaxation_fit(t, d)
    assert f["resolved"] and f["reason"] is None
    assert abs(f["tau"] - 40.0) <= 3 * f["tau_err"] and f["tau_err"] < 4.0
    assert abs(f["d_inf"] - 0.45) <= 3 * f["d_inf_err"]


def test_relaxation_fit_says_when_the_record_is_too_short():
    """τ = 200 seen over 100 strain: numbers kept, resolved false; a flat series is no relaxation."""
    t = np.arange(0.0, 100.0, 0.5)
    rng = np.random.default_rng(4)
    f = sruns.relaxation_fit(t, 0.45 + 0.2 * np.exp(-t / 200.0) + rng.normal(0, 0.002, t.size))
    assert not f["resolved"]
    flat = sruns.relaxation_fit(t, 0.45 + rng.normal(0, 0.002, t.size))
    assert not flat["resolved"]
    with pytest.raises(ValueError, match="increasing strain"):
        sruns.relaxation_fit(t[:5], t[:5])


def test_nhat_windows_of_a_forming_profile():
    """Centres uniform for strain < 50, then all in the central fifth: the first window has
    n-hat = H/(H − 2) everywhere (within noise), the second none near the walls."""
    T, N = 400, 24
    t = np.arange(T) * 0.25
    y = _uniform(T, N, seed=5)
    late = t >= 50
    y[late] = np.random.default_rng(6).uniform(H / 2 - 0.8, H / 2 + 0.8, (late.sum(), N))
    sp = np.array([0, 1] * 12)
    edges, nh, rec = sruns.nhat_windows(t, y, sp, H, [0, 50, 100], n_bins=10)
    assert rec.tolist() == [200, 200] and nh.shape == (2, 2, 10)
    assert np.all(np.abs(nh[0] - H / (H - 2)) < 0.25)
    assert np.all(nh[1][:, [0, 1, -2, -1]] == 0) and nh[1][:, 4:6].min() > 3
    with pytest.raises(ValueError, match="holds no records"):
        sruns.nhat_windows(t, y, sp, H, [0, 50, 100, 200])
    with pytest.raises(ValueError, match="increasing"):
        sruns.nhat_windows(t, y, sp, H, [50, 0])


def test_kernel_profile_keeps_the_start():
    """Mass stays in [a, H − a] (mirrored kernels) and d̂ of the profile is near the centres'."""
    c = np.array([1.2, 2.0, 4.5, 6.0, 8.9, 9.1])
    y, d = obs.kernel_profile(c, H, 0.25)
    assert y[0] == 1.0 and y[-1] == H - 1.0 and np.all(d >= 0)
    w = d / d.sum()
    dhat = 2 * (w * np.abs(y - H / 2)).sum() / H
    assert abs(dhat - 2 * np.abs(c - H / 2).mean() / H) < 0.005
    with pytest.raises(ValueError, match="width"):
        obs.kernel_profile(c, H, 0.0)


def _write_run(folder, t, y, sp, **cfg):
    """A suspension run folder: series.csv and a provenance.json with the run's options."""
    import json

    folder.mkdir(parents=True)
    rows = ["strain,capsule,species,x,y,z,D"]
    for k, tk in enumerate(t):
        rows += [f"{tk},{c},{sp[c]},0.0,{float(y[k, c])!r},0.0,0.01" for c in range(y.shape[1])]
    (folder / "series.csv").write_text("\n".join(rows) + "\n")
    base = dict(ca=[0.2, 0.5], xf=0.5, phi=0.12, n=y.shape[1], confinement=0.197, nsub=2, bending=0.0,
                repulsion=[0.1, 1.0], seed=1)
    (folder / "provenance.json").write_text(json.dumps({"config": {**base, **cfg}, "sessions": []}))


def test_a_run_still_going_is_read_from_its_checkpoint(tmp_path):
    """A run folder without provenance.json or summary.json (still running) gives its options
    from checkpoint.npz's configuration."""
    import json

    T, N = 400, 4
    sp = np.array([0, 1, 0, 1])
    t = np.arange(T) * 0.5
    _write_run(tmp_path / "r", t, _uniform(T, N, seed=7), sp, phi=0.04)
    cfg = json.loads((tmp_path / "r" / "provenance.json").read_text())["config"]
    (tmp_path / "r" / "provenance.json").unlink()
    meta = {"t": float(t[-1]), "config": cfg, "history": [{"strain_start": 0.0}]}
    np.savez(tmp_path / "r" / "checkpoint.npz", state=np.zeros(3), meta=np.array(json.dumps(meta)))
    out = sruns.suspension_statistics([str(tmp_path / "r")], H, n_bins=4)
    assert out["phi"] == 0.04 and out["repulsion"] == [0.1, 1.0] and out["n"] == N
    assert out["provenance"][0]["source"] == "checkpoint.npz"
    assert out["provenance"][0]["sessions"] == [{"strain_start": 0.0}]


def test_suspension_statistics_combines_seeds_like_replicas(tmp_path):
    """Two seeds of iid uniform centres: each seed's d-hat is trajectory_statistics', the combined
    one their mean weighted by stationary strain with errors sqrt(sum w^2 err^2) (of the seeds'
    slow-mode errors, and apart of their batch-means errors) bounded below by the seeds'
    scatter, near the exact (H − 2)/(2H); the options of the runs come along, and runs of
    different options are refused."""
    T, N = 1500, 8
    sp = np.array([0, 1] * 4)
    t = np.arange(T) * 0.5
    runs = []
    for seed in (1, 2):
        y = _uniform(T, N, seed=10 + seed)
        _write_run(tmp_path / f"s{seed}", t, y, sp, seed=seed)
        runs.append(str(tmp_path / f"s{seed}"))
    out = sruns.suspension_statistics(runs, H, n_bins=6)
    one = [sruns.trajectory_statistics(*runfolder.read_series(f"{r}/series.csv"), H, n_bins=6) for r in runs]
    w = np.array([t[-1] - st["burn_strain"] for st in one])
    w /= w.sum()
    for i, a in enumerate("sf"):
        assert out["dhat_seeds"][a] == [st["dhat"][i] for st in one]
        assert out["dhat"][a] == pytest.approx(sum(wk * st["dhat"][i] for wk, st in zip(w, one)), rel=1e-12)
        slow = np.sqrt(sum((wk * st["dhat_err"][i]) ** 2 for wk, st in zip(w, one)))
        batch = np.sqrt(sum((wk * st["dhat_err_batch"][i]) ** 2 for wk, st in zip(w, one)))
        m = [st["dhat"][i] for st in one]
        scatter = np.sqrt(2 * sum((wk * (mk - out["dhat"][a])) ** 2 for wk, mk in zip(w, m)))
        assert out["dhat_err_batch"][a] == pytest.approx(batch, rel=1e-12)
        assert out["dhat_err_scatter"][a] == pytest.approx(scatter, rel=1e-12)
        assert out["dhat_err"][a] == pytest.approx(max(slow, scatter), rel=1e-12)
        assert abs(out["dhat"][a] - (H - 2) / (2 * H)) <= 4 * out["dhat_err"][a]
    assert out["species"] == ["s", "f"] and out["seeds"] == 2 and out["n"] == N and out["nsub"] == 2
    assert out["xf"] == 0.5 and [p["seed"] for p in out["provenance"]] == [1, 2]
    assert len(out["nhat"]["s"]) == 6 and out["error_reliable"]
    _write_run(tmp_path / "other", t, _uniform(T, N, seed=3), sp, nsub=1)
    with pytest.raises(ValueError, match="differ in nsub"):
        sruns.suspension_statistics(runs + [str(tmp_path / "other")], H)
    _write_run(tmp_path / "rep", t, _uniform(T, N, seed=4), sp, repulsion=[0.25, 1.0])
    with pytest.raises(ValueError, match="differ in repulsion"):
        sruns.suspension_statistics(runs + [str(tmp_path / "rep")], H)
    assert out["repulsion"] == [0.1, 1.0]
    with pytest.raises(ValueError, match="no runs"):
        sruns.suspension_statistics([], H)


def test_runs_of_different_starts_are_combined_only_past_a_given_burn_in(tmp_path):
    """Seeds from two starts: refused without a burn-in (MSER would keep part of each start);
    with one, combined as seeds (the same d-hat as one start's seeds with that burn-in), the
    statistics naming both starts; a run given twice is refused."""
    T, N = 1200, 8
    sp = np.array([0, 1] * 4)
    t = np.arange(T) * 0.5
    runs = []
    for start, seed in (("random", 1), ("stratified", 1), ("stratified", 2)):
        _write_run(tmp_path / f"{start}{seed}", t, _uniform(T, N, seed=20 + len(runs)), sp, seed=seed, start=start)
        runs.append(str(tmp_path / f"{start}{seed}"))
    with pytest.raises(ValueError, match="differ in start.*give burn_in"):
        sruns.suspension_statistics(runs, H, n_bins=4)
    out = sruns.suspension_statistics(runs, H, n_bins=4, burn_in=100.0)
    assert out["start"] == ["random", "stratified"] and out["seeds"] == 3
    assert [(p["start"], p["seed"]) for p in out["provenance"]] == [("random", 1), ("stratified", 1), ("stratified", 2)]
    same = sruns.suspension_statistics(runs[1:], H, n_bins=4, burn_in=100.0)
    assert same["start"] == "stratified"
    assert out["dhat_seeds"]["s"][1:] == same["dhat_seeds"]["s"]
    with pytest.raises(ValueError, match="given twice"):
        sruns.suspension_statistics(runs + runs[:1], H, n_bins=4, burn_in=100.0)


def test_two_seeds_that_disagree_carry_their_scatter_as_the_error(tmp_path):
    """Two seeds whose capsules sit in different fixed layers (each seed's batch-means error tiny,
    as a BI seed whose capsules keep their layers): the combined error is the seeds' scatter,
    |d1 - d2|/2 for equal weights, not the batch-means error; one seed has no scatter (None), and
    its error is its own slow-mode error.  Layers that never change are a quenched start, not a
    slow mode in time: no estimator inside one run sees them, only the seeds' scatter does."""
    T, N = 800, 4
    sp = np.array([0, 1, 0, 1])
    t = np.arange(T) * 0.5
    rng = np.random.default_rng(5)
    runs = []
    for seed, y0 in ((1, [2.0, 4.0, 3.0, 5.0]), (2, [3.0, 4.5, 2.5, 4.8])):
        y = np.array(y0)[None, :] + 1e-3 * rng.standard_normal((T, N))
        _write_run(tmp_path / f"s{seed}", t, y, sp, seed=seed)
        runs.append(str(tmp_path / f"s{seed}"))
    out = sruns.suspension_statistics(runs, H, n_bins=4, burn_in=0.0)
    for a in "sf":
        d1, d2 = out["dhat_seeds"][a]
        assert out["dhat_err_batch"][a] < 0.01 * abs(d1 - d2)
        assert out["dhat_err"][a] == pytest.approx(abs(d1 - d2) / 2, rel=1e-9)
    one = sruns.suspension_statistics(runs[:1], H, n_bins=4, burn_in=0.0)
    own = sruns.trajectory_statistics(*runfolder.read_series(f"{runs[0]}/series.csv"), H, n_bins=4,
                                      burn_in=0.0)
    assert one["dhat_err_scatter"]["s"] is None and one["dhat_err"]["s"] == float(own["dhat_err"][0])
    assert one["dhat_err"]["s"] < 0.01 * abs(np.subtract(*out["dhat_seeds"]["s"]))


def test_bi_stats_cli_writes_the_statistics_or_one_line(tmp_path, capsys):
    """python -m hmc bi-stats: the JSON of suspension_statistics with the command and the system;
    a folder without series.csv or a confinement other than the runs' is one line, exit 2, no file."""
    import json

    from hmc.cli import main

    T, N = 400, 4
    _write_run(tmp_path / "r", np.arange(T) * 0.5, _uniform(T, N, seed=7), np.array([0, 1, 0, 1]))
    out = tmp_path / "st.json"
    assert main(["bi-stats", str(tmp_path / "r"), "--system", "phi12", "--bins", "5", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["system"] == "phi12" and d["command"].startswith("python -m hmc bi-stats ") and d["bins"] == 5
    assert d["dhat"] == sruns.suspension_statistics([str(tmp_path / "r")], H, n_bins=5)["dhat"]
    for args, msg in (([str(tmp_path)], "no series.csv"),
                      ([str(tmp_path / "r"), "--confinement", "0.3"], "the runs were made at 0.197"),
                      ([str(tmp_path / "r"), "--bins", "0"], "--bins")):
        bad = tmp_path / "bad.json"
        assert main(["bi-stats", *args, "--out", str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and msg in err and not bad.exists()


def test_until_takes_the_runs_up_to_a_strain(tmp_path, capsys):
    """until=S: the statistics of the records up to S, as of a run that ended there; a run
    shorter than S is taken whole; S before a run's second record is refused (one line, exit 2)."""
    import json

    from hmc.cli import main

    T, N = 800, 4
    sp = np.array([0, 1, 0, 1])
    t = np.arange(T) * 0.5
    y = _uniform(T, N, seed=21)
    _write_run(tmp_path / "long", t, y, sp)
    _write_run(tmp_path / "cut", t[:401], y[:401], sp)
    cut = sruns.suspension_statistics([str(tmp_path / "cut")], H, n_bins=4)
    got = sruns.suspension_statistics([str(tmp_path / "long")], H, n_bins=4, until=200.0)
    whole = sruns.suspension_statistics([str(tmp_path / "long")], H, n_bins=4)
    assert got["until"] == 200.0 and got["strain"] == [200.0]
    for k in ("dhat", "dhat_err", "burn_strain", "tau_strain", "nhat"):
        assert got[k] == cut[k]
    assert got["dhat"] != whole["dhat"]
    assert sruns.suspension_statistics([str(tmp_path / "cut")], H, n_bins=4, until=1e4)["dhat"] == cut["dhat"]
    with pytest.raises(ValueError, match="no records up to strain 0.2"):
        sruns.suspension_statistics([str(tmp_path / "long")], H, until=0.2)
    out = tmp_path / "st.json"
    assert main(["bi-stats", str(tmp_path / "long"), "--until", "200", "--bins", "4", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["dhat"] == cut["dhat"]
    for bad_until in ("0", "nan", "0.2"):
        bad = tmp_path / "bad.json"
        assert main(["bi-stats", str(tmp_path / "long"), "--until", bad_until, "--out", str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and ("--until" in err or "no records" in err) and not bad.exists()


def test_bi_stats_names_a_write_fault(tmp_path, monkeypatch, capsys):
    import errno
    import os

    import margio.files as mf
    from hmc.cli import main

    def denied(*a, **k):
        raise OSError(errno.EACCES, os.strerror(errno.EACCES))

    _write_run(tmp_path / "r", np.arange(400) * 0.5, _uniform(400, 4, seed=7), np.array([0, 1, 0, 1]))
    out = tmp_path / "st.json"
    monkeypatch.setattr(mf.tempfile, "mkstemp", denied)
    assert main(["bi-stats", str(tmp_path / "r"), "--bins", "5", "--out", str(out)]) == 1
    assert capsys.readouterr().err.strip().splitlines()[-1] == \
        f"python -m hmc bi-stats: error: permission denied writing {out}"
    assert not out.exists()


def _stats(ca=(0.05, 0.5), radii=(0.5, 1.0), xf=0.8, dhat=(0.45, 0.23), err=(0.02, 0.01)):
    return {"ca": list(ca), "xf": xf, "radii": {"s": radii[0], "f": radii[1]},
            "dhat": {"s": dhat[0], "f": dhat[1]}, "dhat_err": {"s": err[0], "f": err[1]}}


SPECIES = {"r": {"ca": 0.5, "radius": 1.0}, "p": {"ca": 0.05, "radius": 0.5}, "w": {"ca": 0.1, "radius": 1.5}}


def test_a_b_run_is_pulled_against_the_model_at_each_xi():
    models = {0.23: {"dhat": {"p": 0.14, "r": 0.24}}, 1.0: {"dhat": {"p": 0.70, "r": 0.25}}}
    out = sruns.against_model(_stats(), ["p", "r"], SPECIES, {"r": 0.8, "p": 0.2, "w": 0.0}, models)
    assert out["b"] == {"p": 0.45, "r": 0.23} and out["b_err"] == {"p": 0.02, "r": 0.01}
    assert out["pull"][0.23]["p"] == pytest.approx((0.45 - 0.14) / 0.02)
    assert out["pull"][1.0]["r"] == pytest.approx((0.23 - 0.25) / 0.01)


@pytest.mark.parametrize("change,names,fractions,message", [
    ({}, ["r", "p"], {"r": 0.8, "p": 0.2}, "kind 1 has Ca 0.05 and radius 0.5; r is declared with Ca 0.5"),
    ({"radii": (1.0, 1.0)}, ["p", "r"], {"r": 0.8, "p": 0.2}, "radius 1; p is declared with Ca 0.05 and radius 0.5"),
    ({"xf": 0.5}, ["p", "r"], {"r": 0.8, "p": 0.2}, "X_f 0.5 \\(fraction of r\\) is not the point's 0.8"),
    ({}, ["p", "r"], {"r": 0.79, "p": 0.2, "w": 0.01}, "also holds \\['w'\\]"),
    ({}, ["p", "q"], {"r": 0.8, "p": 0.2}, "not declared: \\['q'\\]"),
    ({}, ["p"], {"p": 1.0}, "two capsule kinds"),
    ({"err": (0.0, 0.01)}, ["p", "r"], {"r": 0.8, "p": 0.2}, "no finite, positive error"),
    ({"dhat": (float("nan"), 0.2)}, ["p", "r"], {"r": 0.8, "p": 0.2}, "no finite, positive error"),
])
def test_a_b_run_of_other_capsules_or_fractions_is_refused(change, names, fractions, message):
    models = {0.23: {"dhat": {"p": 0.14, "r": 0.24}}}
    with pytest.raises(ValueError, match=message):
        sruns.against_model(_stats(**change), names, SPECIES, fractions, models, where="here")


def test_the_pull_takes_the_capsules_error_where_it_is_the_larger():
    """A run too short for the slow-mode blocks states a small error; the capsules' error then sets
    the pull."""
    stats = {**_stats(), "dhat_err_capsules": {"s": 0.1, "f": 0.001}}
    out = sruns.against_model(stats, ["p", "r"], SPECIES, {"r": 0.8, "p": 0.2}, {0.23: {"dhat": {"p": 0.14, "r": 0.24}}})
    assert out["b_err"] == {"p": 0.1, "r": 0.01}
    assert out["pull"][0.23]["p"] == pytest.approx((0.45 - 0.14) / 0.1)


def test_a_run_whose_capsules_keep_their_layers_has_a_capsules_error_of_their_spread():
    """Capsules frozen at heights spread over the slit: the slow-mode error sees two equal halves
    (a tiny error), the capsules' error their spread over sqrt(N)."""
    H = 10.0
    rng = np.random.default_rng(3)
    n, T = 12, 400
    h = rng.uniform(1.5, 8.5, n)
    y = h[None, :] + 0.01 * rng.normal(size=(T, n))
    st = sruns.trajectory_statistics(np.arange(T) * 0.5, y, np.zeros(n, int), H, burn_in=0.0)
    spread = (2 * np.abs(h - H / 2) / H).std(ddof=1) / np.sqrt(n)
    assert st["dhat_err"][0] < 0.1 * spread and not st["error_reliable"]
    assert st["dhat_err_capsules"][0] == pytest.approx(spread, rel=0.05)


def test_the_spread_between_starts_decays_as_its_fit_says():
    """A spread 0.2 e^{-t/150} in 25-strain windows: τ 150 and 0.01 at 150 ln 20 from the fit of
    the windows from 100; a spread that grows has no τ; fewer than 3 windows no fit."""
    rows = [{"strain_lo": lo, "strain_hi": lo + 25.0, "spread_s": 0.2 * np.exp(-(lo + 12.5) / 150.0),
             "spread_f": 0.01 * np.exp((lo + 12.5) / 300.0)} for lo in np.arange(0.0, 400.0, 25.0)]
    fit = sruns.spread_decay(rows, "s", 100.0, 0.01)
    assert fit["windows"] == 12
    assert fit["tau"] == pytest.approx(150.0, rel=1e-9)
    assert fit["agree_at"] == pytest.approx(150.0 * np.log(20.0), rel=1e-9)
    assert sruns.spread_decay(rows, "f", 100.0, 0.01)["tau"] is None
    assert sruns.spread_decay(rows, "s", 360.0, 0.01) == {"windows": 2, "tau": None, "agree_at": None}
