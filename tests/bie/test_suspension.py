"""Scene suspension: box bookkeeping, species counts, the start, its scene, the run folder."""
import dataclasses
import json
import math

import numpy as np
import pytest

from bie.capsule import Capsule
from bie.flows import SimpleShear
from bie.scenes import suspension as S
from bie.scenes.base import Scene
from bie.scenes.driver import Output, run
from bie.slit import PeriodicSlit
from margio import runfolder


def suspension(folder, resume=False, **settings):
    """The summary of a suspension run in the run folder ``folder``."""
    return run(S.SuspensionConfig(**settings), Output(folder=folder, resume=resume))


def test_box_gives_the_volume_fraction():
    """φ_v = N (4π/3)/(L² H); the φ_v = 0.12, N = 24, 2a/H = 0.197 box is L ≈ 9.08."""
    box = S.suspension_box(24, 0.12, 0.197)
    assert box.height == pytest.approx(2 / 0.197)
    assert box.length == pytest.approx(9.084, abs=1e-3)
    assert box.volume_fraction == pytest.approx(0.12, rel=1e-14)
    for n, phi in ((1, 0.01), (48, 0.04), (96, 0.12)):
        assert S.suspension_box(n, phi, 0.197).volume_fraction == pytest.approx(phi, rel=1e-14)


def test_a_mixture_s_box_holds_its_capsules_volume_at_phi():
    """mixture_box: 16 capsules of radius a and 4 of 0.5a (X_f 0.8) at φ_v 0.04 fill the box's
    volume fraction with their own volumes; unit radii give suspension_box's box."""
    box = S.mixture_box(20, 0.8, 0.04, 0.197, radii=(0.5, 1.0))
    assert box.lx * box.lz * box.height * 0.04 == pytest.approx(S.VOLUME * (4 * 0.5 ** 3 + 16), rel=1e-14)
    assert box.length == pytest.approx(13.0, abs=0.05)
    assert S.mixture_box(24, 0.5, 0.12, 0.197) == S.suspension_box(24, 0.12, 0.197)


@pytest.mark.parametrize("aspect", [0.5, 2.0, 3.0])
def test_the_box_aspect_keeps_the_area_and_shapes_the_periods(aspect):
    """Lx/Lz = aspect at the square box's area Lx·Lz = L², so φ_v is unchanged; aspect 1 is the
    square box bit for bit."""
    sq = S.suspension_box(24, 0.12, 0.197)
    box = S.suspension_box(24, 0.12, 0.197, aspect)
    assert box.lx / box.lz == pytest.approx(aspect, rel=1e-14)
    assert box.lx * box.lz == pytest.approx(sq.length ** 2, rel=1e-14)
    assert box.volume_fraction == pytest.approx(0.12, rel=1e-14)
    assert S.suspension_box(24, 0.12, 0.197, 1.0) == sq and sq.periods == (sq.length, sq.length)
    with pytest.raises(ValueError, match="not square: use its periods"):
        box.length


@pytest.mark.parametrize("aspect,match", [(0.0, "aspect Lx/Lz must be > 0"), (-1.0, "must be > 0"),
                                          (float("nan"), "must be > 0"),
                                          (40.0, "period smaller than a capsule")])
def test_a_bad_aspect_is_refused(aspect, match):
    with pytest.raises(ValueError, match=match):
        S.suspension_box(24, 0.12, 0.197, aspect)


def test_the_start_in_a_long_box_fills_both_periods_without_overlap():
    box = S.suspension_box(24, 0.12, 0.197, 2.5)
    c = S.place_centres(box, 3, 0.1)
    assert np.all((c[:, 0] >= 0) & (c[:, 0] < box.lx) & (c[:, 2] >= 0) & (c[:, 2] < box.lz))
    assert c[:, 0].max() > box.lz            # x reaches past the shorter period
    d = c[:, None, :] - c[None, :, :]
    d[..., 0] -= box.lx * np.round(d[..., 0] / box.lx)
    d[..., 2] -= box.lz * np.round(d[..., 2] / box.lz)
    r = np.linalg.norm(d, axis=-1) + 1e9 * np.eye(24)
    assert r.min() >= 2.1 - 1e-12
    # and the scene's slit and repulsion take both periods
    scene, b, _ = S.suspension_scene((0.2, 0.5), 0.5, 0.12, 24, nsub=1, repulsion=(0.1, 1.0),
                                     aspect=2.5)
    assert (scene.green.lx, scene.green.lz) == b.periods and scene.repulsion.period == b.periods


def test_the_minimum_image_of_two_periods_is_each_axis_its_own():
    from bie.repulsion import minimum_image, node_tree

    r = np.array([[7.0, 1.0, 7.0], [-4.0, 0.0, 2.6]])
    np.testing.assert_array_equal(minimum_image(r.copy(), 10.0), minimum_image(r.copy(), (10.0, 10.0)))
    np.testing.assert_allclose(minimum_image(r.copy(), (10.0, 5.0)), [[-3.0, 1.0, 2.0], [-4.0, 0.0, -2.4]])
    pts = np.array([[0.2, 3.0, 0.1], [9.9, 3.0, 4.8]])     # 0.3 apart in x across 10, 0.3 in z across 5
    assert node_tree(pts, (10.0, 5.0)).query_pairs(0.5) == {(0, 1)}
    assert node_tree(pts, 10.0).query_pairs(0.5) == set()
    a, b = np.array([[0.1, 5.0, 0.2]]), np.array([[9.0, 5.0, 4.9]])
    assert S.closest_approach([a, b], (10.0, 5.0))[0] == pytest.approx(np.hypot(1.1, 0.3))


@pytest.mark.parametrize("xf", [0.25, 0.5, 0.75])
def test_the_inverted_start_puts_the_stiff_capsules_at_the_centre(xf):
    """The stratified centres; every stiff capsule nearer the centreline than every floppy one."""
    scene, box, species = S.suspension_scene((0.2, 0.5), xf, 0.12, 24, nsub=1, seed=2,
                                             start="inverted")
    strat = S.suspension_scene((0.2, 0.5), xf, 0.12, 24, nsub=1, seed=2, start="stratified")[0]
    y = np.array([c.x.mean(axis=0)[1] for c in scene.capsules])
    np.testing.assert_array_equal(y, [c.x.mean(axis=0)[1] for c in strat.capsules])
    assert (species == 1).sum() == round(24 * xf)
    off = np.abs(y - box.height / 2)
    assert off[species == 0].max() < off[species == 1].min()
    assert [c.ca for c in scene.capsules] == [(0.2, 0.5)[k] for k in species]


def test_a_run_in_a_long_box_from_the_inverted_start_says_so(tmp_path):
    kw = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=4, nsub=1, seed=1, record=0.1, checkpoint_every=0.1,
              start="inverted", aspect=2.0)
    a = suspension(tmp_path / "r", strain=0.1, **kw)
    assert a["status"] == "finished" and a["start"] == "inverted" and a["aspect"] == 2.0
    assert a["box"][0] == pytest.approx(2.0 * a["box"][2])
    with pytest.raises(ValueError, match=r"aspect 2.0 \(asked 1.0\)"):
        suspension(tmp_path / "r", strain=0.2, resume=True, **{**kw, "aspect": 1.0})
    assert suspension(tmp_path / "r", strain=0.2, resume=True, **kw)["status"] == "finished"


def test_species_counts_are_whole_or_refused():
    assert S.species_counts(24, 0.5) == (12, 12)
    assert S.species_counts(24, 0.0) == (24, 0)
    assert S.species_counts(24, 1.0) == (0, 24)
    with pytest.raises(ValueError, match=r"not a whole number \(counts are not rounded\); N = "
                                         r".*20.*, 24"):
        S.species_counts(22, 0.25)


@pytest.mark.parametrize("args,match", [
    ((0, 0.12, 0.197), "N ≥ 1"),
    ((24, 0.0, 0.197), "volume fraction"),
    ((24, float("nan"), 0.197), "volume fraction"),
    ((24, 0.12, 1.2), "confinement"),
    ((1, 0.45, 0.197), "smaller than a capsule"),
])
def test_bad_box_is_a_one_line_error(args, match):
    with pytest.raises(ValueError, match=match) as e:
        S.suspension_box(*args)
    assert "\n" not in str(e.value)


def test_start_is_non_overlapping_reproducible_and_inside():
    box = S.suspension_box(24, 0.12, 0.197)
    a = S.place_centres(box, seed=3)
    b = S.place_centres(box, seed=3)
    c = S.place_centres(box, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a[:, 1].min() >= 1.1 and a[:, 1].max() <= box.height - 1.1
    d = a[:, None, :] - a[None, :, :]
    d[..., 0] -= box.length * np.round(d[..., 0] / box.length)
    d[..., 2] -= box.length * np.round(d[..., 2] / box.length)
    dist = np.linalg.norm(d, axis=-1) + np.eye(24) * 1e9
    assert dist.min() >= 2.1


def test_start_is_uniform_in_the_accessible_region():
    """Over many seeds the centre heights fill 1.1 ≤ y ≤ H − 1.1 evenly (χ² over 8 bins)."""
    box = S.suspension_box(24, 0.04, 0.197)
    y = np.concatenate([S.place_centres(box, seed=s)[:, 1] for s in range(40)])
    counts, _ = np.histogram(y, bins=8, range=(1.1, box.height - 1.1))
    expected = y.size / 8
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 24.3          # 99.9 % point of χ² with 7 degrees of freedom


def _species_dhat(centres, species, height):
    d = np.abs(centres[:, 1] - height / 2) * 2 / height
    return d[species == 0].mean(), d[species == 1].mean()


def test_stratified_start_puts_one_capsule_in_each_height_stratum():
    """start="stratified": the k-th lowest centre lies in the k-th of N equal strata of
    1.1 ≤ y ≤ H − 1.1, the same non-overlap rule holds, the start is reproducible."""
    box = S.suspension_box(24, 0.12, 0.197)
    for seed in range(5):
        a = S.place_centres(box, seed=seed, stratified=True)
        assert np.array_equal(a, S.place_centres(box, seed=seed, stratified=True))
        width = (box.height - 2.2) / 24
        k = np.floor((np.sort(a[:, 1]) - 1.1) / width)
        assert k.tolist() == list(range(24))
        d = a[:, None, :] - a[None, :, :]
        d[..., 0] -= box.length * np.round(d[..., 0] / box.length)
        d[..., 2] -= box.length * np.round(d[..., 2] / box.length)
        assert (np.linalg.norm(d, axis=-1) + np.eye(24) * 1e9).min() >= 2.1


@pytest.mark.parametrize("xf", [0.25, 0.5, 0.75])
def test_stratified_start_deals_the_species_evenly_and_without_bias(xf):
    """Each block of q capsules along |y − H/2| (X_f = p/q) holds p floppy ones; the species'
    start d̂ then differ by far less than with the random start (whose spread for 24 capsules
    is ~0.05 at X_f 0.5), and on average by nothing (no species is dealt outward)."""
    from fractions import Fraction

    box = S.suspension_box(24, 0.12, 0.197)
    fr = Fraction(xf).limit_denominator(24)
    diff = {"random": [], "stratified": []}
    for seed in range(60):
        for start in diff:
            _, _, sp = S.suspension_scene((0.2, 0.5), xf, 0.12, 24, nsub=1, seed=seed, start=start)
            c = S.place_centres(box, seed, stratified=start == "stratified")
            ds, dfl = _species_dhat(c, sp, box.height)
            diff[start].append(ds - dfl)
            if start == "stratified":
                rank = np.argsort(np.abs(c[:, 1] - box.height / 2), kind="stable")
                blocks = sp[rank].reshape(-1, fr.denominator).sum(axis=1)
                assert blocks.tolist() == [fr.numerator] * (24 // fr.denominator)
    r, st = np.array(diff["random"]), np.array(diff["stratified"])
    assert st.std() < 0.25 * r.std()
    assert abs(st.mean()) < 3 * st.std() / np.sqrt(st.size)


@pytest.mark.parametrize("xf", [0.25, 0.5])
def test_balanced_start_deals_the_species_along_y_so_both_walls_start_alike(xf):
    """start="balanced": the stratified centres, each block of q capsules along y holding p
    floppy ones, so each half of the slit holds its share of each species to within one
    capsule; each wall's d̂_s − d̂_f (hmc.observables.dhat_by_wall) then spreads over seeds far
    less than with the stratified start, which deals along |y − H/2| (its walls differ by
    ~0.1–0.3), and on average by nothing."""
    from fractions import Fraction

    from hmc.observables import dhat_by_wall

    box = S.suspension_box(24, 0.12, 0.197)
    fr = Fraction(xf).limit_denominator(24)
    wall = {"stratified": [], "balanced": []}
    for seed in range(40):
        for start in wall:
            scene, _, sp = S.suspension_scene((0.2, 0.5), xf, 0.12, 24, nsub=1, seed=seed, start=start)
            c = S.place_centres(box, seed, stratified=True)
            assert np.allclose(c, [cap.centroid() for cap in scene.capsules])
            if start == "balanced":
                blocks = sp[np.argsort(c[:, 1], kind="stable")].reshape(-1, fr.denominator).sum(axis=1)
                assert blocks.tolist() == [fr.numerator] * (24 // fr.denominator)
                lower = c[:, 1] < box.height / 2
                assert abs((sp[lower] == 1).sum() - xf * lower.sum()) <= 1
            d = dhat_by_wall(c[None, :, 1], sp, box.height)[1][0]
            wall[start].append(d[0, 0] - d[0, 1])
    st, bal = np.array(wall["stratified"]), np.array(wall["balanced"])
    # a stratified start may leave a half without one species (NaN): the balanced one never
    assert np.isfinite(bal).all() and bal.std() < 0.5 * np.nanstd(st)
    assert abs(bal.mean()) < 3 * bal.std() / np.sqrt(bal.size)
    with pytest.raises(ValueError, match="along 'distance' or 'height'"):
        S.deal_species(c, box.height, 12, np.random.default_rng(0), along="y")


def test_the_start_is_checked_and_kept_in_the_checkpoint(tmp_path):
    """A bad start is refused; --resume refuses another start; a checkpoint without "start" and
    "aspect" (written before those options existed) resumes as the random start in the square
    box it was."""
    with pytest.raises(ValueError, match="start must be one of random, stratified"):
        S.suspension_scene((0.2, 0.5), 0.5, 0.05, 2, nsub=1, start="sorted")
    kw = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, nsub=1, seed=1, record=0.1, checkpoint_every=0.1)
    a = suspension(tmp_path / "r", strain=0.1, **kw)
    assert a["start"] == "random" and a["bending"] == 0.0 and a["slit_tol"] == 1e-4  # the summary says
    with pytest.raises(ValueError, match="another run configuration: start 'random' "
                                         r"\(asked 'stratified'\)"):
        suspension(tmp_path / "r", strain=0.2, resume=True, start="stratified", **kw)
    ck = tmp_path / "r" / "checkpoint.npz"
    z = dict(np.load(ck))
    meta = json.loads(str(z["meta"]))
    del meta["config"]["start"], meta["config"]["aspect"]
    z["meta"] = np.array(json.dumps(meta))
    np.savez(ck, **z)
    assert suspension(tmp_path / "r", strain=0.2, resume=True, **kw)["status"] == "finished"


def test_too_full_a_box_is_refused():
    box = S.suspension_box(24, 0.45, 0.197)
    with pytest.raises(ValueError, match="too large to place N = 24"):
        S.place_centres(box, seed=1, max_draws=2000)


def test_a_suspension_of_one_capsule_is_the_single_capsule_slit_scene():
    """N = 1: the same velocities as one capsule in the slit box built by hand (1e-12)."""
    scene, box, species = S.suspension_scene((0.2, 0.5), 0.0, 0.01, 1, nsub=1, seed=2)
    cap = scene.capsules[0]
    centre = cap.centroid(cap.x)
    x = cap.x + 0.05 * np.sin(3 * cap.x)          # a deformed state
    alone = Scene([Capsule.sphere(1, 0.2, tuple(centre))], SimpleShear(),
                  PeriodicSlit(box.length, box.height, box.length, tol=1e-4))
    assert species.tolist() == [0] and cap.ca == 0.2
    (u1,) = scene.velocities([x])
    (u2,) = alone.velocities([x])
    assert np.abs(u1 - u2).max() <= 1e-12 * np.abs(u2).max()


def test_two_far_capsules_move_as_two_single_capsules():
    """Two capsules beyond far_gap in the slit: each moves as alone in the box plus the
    other's nodal point forces through G_slit, here computed independently at tol 1e-7
    (the scene at its default 1e-4; GGEM error measured 1.6e-5 of the velocity there)."""
    lx, h = 9.0, 10.0
    caps = [Capsule.sphere(1, 0.2, (2.0, 3.0, 2.0)), Capsule.sphere(1, 0.5, (6.5, 6.5, 6.0))]
    xs = [c.x + 0.05 * np.sin(3 * c.x + k) for k, c in enumerate(caps)]
    flow = SimpleShear()
    pair = Scene(caps, flow, PeriodicSlit(lx, h, lx, tol=1e-4))
    u_pair = pair.velocities(xs)
    assert pair.near_evaluations == 0                  # far apart: GGEM only
    fine = PeriodicSlit(lx, h, lx, tol=1e-7)
    forces = [pair._forces(c, x)[0] for c, x in zip(caps, xs)]
    for a, b in ((0, 1), (1, 0)):
        (alone,) = Scene([caps[a]], flow, fine).velocities([xs[a]])
        cross = fine.point_forces(xs[a], xs[b], forces[b]) / (8 * np.pi)
        scale = np.abs(u_pair[a] - flow.velocity(xs[a])).max()
        tol = 1e-4 * scale
        # the partner's flow is well above the tolerance (dropped or doubled, it would show) ...
        assert np.abs(cross).max() > 10 * tol
        # ... and the pair is the superposition, to the GGEM tolerance
        assert np.abs(u_pair[a] - (alone + cross)).max() <= tol


def test_pair_collision_in_a_large_slit_is_the_free_space_collision():
    """A homogeneous pair (Ca 0.5, δ = 1, nsub 1) at mid-height of a 30 × 30 × 30 slit box
    (2a/H = 0.067) against the free-space collision: Δ within 2 % (measured −1.0 %; at
    H = L = 45, −0.3 %).  Correcting only the nodes near the partner gave −2.7 % at 45."""
    from bie.scenes.collide import CollideConfig
    from bie.slit import SlitSettings

    pair = CollideConfig(ca=(0.5, 0.5), offset=1.0, nsub=1, x0=3.0, x_end=3.0)
    free = run(pair)
    big = 30.0
    slit = PeriodicSlit(big, big, big, settings=SlitSettings.for_tolerance(big, big, big, 1e-3,
                                                                           alpha=0.6))
    boxed = run(dataclasses.replace(pair, green=slit, y_center=big / 2, symmetric=False))
    assert not boxed["symmetric"] and boxed["near_evaluations"] > 0
    d_free, d_slit = free["Delta"][0], np.array(boxed["Delta"])
    assert d_free > 0.1
    assert np.abs(d_slit - d_free).max() <= 0.02 * d_free
    with pytest.raises(ValueError, match="symmetric pair is a free-space"):
        dataclasses.replace(pair, green=slit, symmetric=True)


def test_mixture_scene_has_both_species():
    scene, box, species = S.suspension_scene((0.2, 0.5), 0.5, 0.12, 8, nsub=1, seed=1)
    assert sorted(species.tolist()) == [0] * 4 + [1] * 4
    assert [c.ca for c in scene.capsules] == [0.2 if s == 0 else 0.5 for s in species]
    assert math.isclose(box.volume_fraction, 0.12)
    xs = [c.x for c in scene.capsules]
    u = scene.velocities(xs)
    # rest spheres carry no membrane force: the velocity is the undisturbed shear
    for x, ui in zip(xs, u):
        assert np.allclose(ui[:, 0], x[:, 1], atol=1e-12) and np.abs(ui[:, 1:]).max() <= 1e-12


def _series(path):
    import csv
    with open(path) as fh:
        return [[float(v) for v in r.values()] for r in csv.DictReader(fh)]


def test_restart_reproduces_the_uninterrupted_run(tmp_path):
    """Two capsules, nsub 1: 0 → 0.6 in one go against 0 → 0.3, kill, resume → 0.6 (1e-10)."""
    kw = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, nsub=1, seed=3, record=0.1,
              checkpoint_every=0.3, snapshot_every=0.2)
    a = suspension(tmp_path / "a", strain=0.6, **kw)
    suspension(tmp_path / "b", strain=0.3, **kw)
    # what a killed run leaves: rows after its last checkpoint, which resume drops
    with open(tmp_path / "b" / "series.csv", "a") as fh:
        fh.write("0.35,0,0,9,9,9,0.5\n")
    b = suspension(tmp_path / "b", strain=0.6, resume=True, **kw)
    sa, sb = _series(tmp_path / "a" / "series.csv"), _series(tmp_path / "b" / "series.csv")
    assert len(sa) == len(sb) == 2 * 7
    assert np.abs(np.array(sa) - np.array(sb)).max() <= 1e-10
    assert a["steps"] == b["steps"] and b["resumed"]
    assert a["status"] == b["status"] == "finished" and a["failure"] is None
    # the provenance of each session: one for a, two for b (0 → 0.3, 0.3 → 0.6)
    assert [(x["strain_start"], x["strain_end"]) for x in a["sessions"]] == [(0.0, 0.6)]
    assert [(x["strain_start"], x["strain_end"]) for x in b["sessions"]] == [(0.0, 0.3),
                                                                            (0.3, 0.6)]
    assert b["sessions"][1]["threads"] >= 1 and b["sessions"][1]["scheme"] == "rk2"
    assert 50 < b["peak_rss_mib"] < 4000
    za = np.load(tmp_path / "a" / "checkpoint.npz")
    zb = np.load(tmp_path / "b" / "checkpoint.npz")
    assert np.abs(za["state"] - zb["state"]).max() <= 1e-10
    assert a["volume_error"] == pytest.approx(b["volume_error"], abs=1e-12)
    # the running maximum crosses the restart (kept in the checkpoint)
    assert a["volume_error_max"] == pytest.approx(b["volume_error_max"], abs=1e-12)
    # the ParaView series continues across the restart: the same times, readable frames
    import xml.etree.ElementTree as ET

    import meshio

    def frames(run):
        return [(float(e.get("timestep")), e.get("file"))
                for e in ET.parse(tmp_path / run / "snapshots.pvd").iter("DataSet")]

    fa, fb = frames("a"), frames("b")
    assert [t for t, _ in fa] == [t for t, _ in fb] == pytest.approx([0.0, 0.2, 0.4, 0.6])
    last = meshio.read(tmp_path / "b" / fb[-1][1])
    assert last.points.shape[0] == 2 * 42
    assert sorted(set(last.point_data["species"].tolist())) == [0.0, 1.0]
    za_last = meshio.read(tmp_path / "a" / fa[-1][1]).points
    assert np.abs(za_last - last.points).max() <= 1e-10


def test_run_refuses_to_overwrite_and_a_bad_resume(tmp_path):
    kw = dict(ca=(0.2, 0.5), xf=0.0, phi=0.05, n=1, nsub=1, seed=1, record=0.1)
    suspension(tmp_path / "r", strain=0.1, **kw)
    with pytest.raises(ValueError, match="not empty: pass --resume"):
        suspension(tmp_path / "r", strain=0.2, **kw)
    with pytest.raises(ValueError, match=r"another run configuration: seed 1 \(asked 2\)$"):
        suspension(tmp_path / "r", strain=0.2, resume=True,
                         **{**kw, "seed": 2})
    with pytest.raises(ValueError, match="no checkpoint"):
        suspension(tmp_path / "none", strain=0.2, resume=True, **kw)


def test_resume_drops_a_row_cut_short_and_refuses_a_missing_series(tmp_path):
    """A kill inside a record leaves a last row without its newline, which may even read as a
    strain before the checkpoint ("0.1"): the resume drops it.  A series deleted while the run
    was stopped cannot be rebuilt from the checkpoint: the resume says so."""
    kw = dict(ca=(0.2, 0.5), xf=0.0, phi=0.05, n=1, nsub=1, seed=1, record=0.1, checkpoint_every=0.2)
    run = tmp_path / "r"
    suspension(run, strain=0.2, **kw)
    whole = (run / "series.csv").read_text()
    for cut in ("0.1", "0.3,0,0,1.5", "0.2,0,0,1,2,3,0.0"):
        (run / "series.csv").write_text(whole + cut)
        suspension(run, strain=0.2, resume=True, **kw)
        assert (run / "series.csv").read_text() == whole
    (run / "series.csv").unlink()
    with pytest.raises(ValueError, match=r"series.csv is missing: the rows recorded before the checkpoint are lost"):
        suspension(run, strain=0.4, resume=True, **kw)


def test_a_series_deleted_under_the_run_fails_it_naming_the_file(tmp_path, monkeypatch):
    """Deleted while the run appends to it, the series would go on into the unlinked file and be
    lost unseen: the next record fails the run with a VanishedFile naming it (exit 1), and the
    summary says why."""
    from margio.files import VanishedFile

    closest = S.closest_approach
    calls = [0]

    def deleting(xs, length):
        calls[0] += 1
        if calls[0] == 3:
            (tmp_path / "r" / "series.csv").unlink()
        return closest(xs, length)

    monkeypatch.setattr(S, "closest_approach", deleting)
    with pytest.raises(VanishedFile, match=r"series.csv was deleted under the run: the rows recorded so far "
                                           r"are lost \(the state is in .*checkpoint.npz"):
        suspension(tmp_path / "r", ca=(0.2, 0.5), xf=0.0, phi=0.05, n=1, nsub=1, seed=1, record=0.1,
                   strain=0.5)
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "failed" and "was deleted under the run" in summary["failure"]


def test_closest_approach_uses_the_minimum_image():
    a = np.array([[0.1, 5.0, 1.0], [0.3, 5.0, 1.0]])
    b = np.array([[9.0, 5.0, 1.0]])          # 1.1 from a[0] across x = 10
    gap, i, j = S.closest_approach([a, b], 10.0)
    assert gap == pytest.approx(1.1) and {i, j} == {0, 1}
    assert S.closest_approach([a], 10.0)[0] == math.inf


def test_close_approach_stops_the_run_naming_the_capsules(tmp_path):
    """Capsules nearer than overlap_gap (here set above the start's 2.1 centre spacing) stop
    the run with one line naming them; the series written so far is kept."""
    from bie.errors import GeometryError

    with pytest.raises(GeometryError, match=r"strain 0: capsules \d+ and \d+ came within"):
        suspension(tmp_path / "r", ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, strain=0.2, nsub=1, seed=3,
                         overlap_gap=5.0)
    assert (tmp_path / "r" / "series.csv").read_text().startswith("strain,capsule")
    # the summary says that it failed, why and how far it got
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "failed" and "came within" in summary["failure"]
    assert summary["strain"] == 0.0 and summary["n"] == 2


def test_contact_advice_names_the_neighbour_of_a_failed_capsule():
    """A capsule that failed within CONTACT_GAP of another (here across the periodic x boundary)
    gets advice naming that neighbour and the longer-range repulsion; one far from all, none."""
    a = np.array([[0.05, 5.0, 1.0], [0.5, 5.0, 1.0]])
    b = np.array([[5.0, 5.0, 5.0]])
    c = np.array([[9.9, 5.0, 1.0]])             # 0.15 from a[0] across x = 10
    advice = S.contact_advice([a, b, c], 0, 10.0)
    assert "capsule 0 was 0.15 from capsule 2" in advice and "--repulsion" in advice
    assert S.contact_advice([a, b, c], 1, 10.0) == ""
    assert S.contact_advice([a], 0, 10.0) == ""


def test_a_failure_in_contact_carries_the_advice(tmp_path, monkeypatch):
    """A BlowUp of a capsule in contact stops the run with the advice in its line and in the
    summary (the solver's check forced to fail for capsule 0; every neighbour counted as
    contact)."""
    from bie.errors import BlowUp
    from bie.solver import Solver

    def fail(self, new, dt):
        self._fail("capsule 0 has inverted (folded) elements", dt, 0)

    monkeypatch.setattr(Solver, "_check", fail)
    monkeypatch.setattr(S, "CONTACT_GAP", 100.0)
    with pytest.raises(BlowUp, match=r"capsule 0 was [0-9.]+ from capsule 1: a fold in contact"):
        suspension(tmp_path / "r", ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, strain=0.2, nsub=1, seed=3)
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "failed" and "a fold in contact" in summary["failure"]
    # the run folder's readers find the fold in that line: where, which capsule, which neighbour
    event = runfolder.fold_event(summary)
    assert event["capsule"] == 0 and event["neighbour"] == 1 and 0.0 < event["strain"] <= 0.2
    assert event["gap"] == pytest.approx(float(summary["failure"].split(" was ")[1].split()[0]))


def test_closest_approach_is_the_brute_force_minimum():
    """Against all node pairs of different capsules (minimum image), on random clouds
    whose closest nodes are farther apart than nodes within a capsule."""
    rng = np.random.default_rng(5)
    L = 6.0
    xs = [rng.uniform(0.0, 0.4, (40, 3)) + rng.uniform([0, 1, 0], [L, 4, L]) for _ in range(5)]
    best = (math.inf, -1, -1)
    for i in range(5):
        for j in range(i + 1, 5):
            r = xs[i][:, None, :] - xs[j][None, :, :]
            r[..., [0, 2]] -= L * np.round(r[..., [0, 2]] / L)
            best = min(best, (float(np.linalg.norm(r, axis=-1).min()), i, j))
    gap, i, j = S.closest_approach(xs, L)
    assert gap == pytest.approx(best[0], rel=1e-12) and {i, j} == {best[1], best[2]}


def test_sigterm_stops_the_run_with_its_summary(tmp_path):
    """SIGTERM (a batch system's time limit) mid-run: exit 143 with one line, summary.json
    says stopped/terminated with the strain reached, and --resume continues the run."""
    from tests.bie._signals import terminate_after_checkpoint

    out = tmp_path / "r"
    terminate_after_checkpoint(["suspension", "--ca", "0.2", "0.5", "--xf", "0", "--phi", "0.05",
                                "--n", "2", "--nsub", "1", "--strain", "50", "--seed", "1",
                                "--record", "0.1", "--checkpoint-every", "0.2", "--threads", "1",
                                "--out", str(out)], out / "checkpoint.npz")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "stopped" and "terminated" in summary["failure"]
    assert 0 < summary["strain"] < 50
    done = suspension(out, ca=(0.2, 0.5), xf=0.0, phi=0.05, n=2, strain=summary["strain"] + 0.3,
                      nsub=1, seed=1, record=0.1, checkpoint_every=0.2, resume=True)
    assert done["status"] == "finished" and done["resumed"]


def test_convergence_measures_the_slow_mode_of_each_species():
    """Capsules that mix at every record: the slow-mode error of d-hat is the white-noise
    one (sd / sqrt(members × records)), reliable, with many decorrelations; capsules that never
    move keep their layers (memory 1): the rule does not stop on them, whatever their
    correlation time."""
    rng = np.random.default_rng(3)
    H, T, N = 10.0, 4000, 8
    sp = np.array([0, 1] * 4)
    y = rng.uniform(1.0, H - 1.0, size=(T, N))
    r = S.convergence(np.arange(T) * 0.5, y, sp, H)
    member_sd = (H - 2) / H / np.sqrt(12)              # |y − H/2|/(H/2) is uniform on [0, (H−2)/H]
    for k in "sf":
        assert r[k]["reliable"] and r[k]["blocks"] >= 8 and r[k]["decorrelations"] > 1000
        assert r[k]["err"] == pytest.approx(member_sd / np.sqrt(4 * (T - r["burn_strain"] / 0.5)), rel=0.35)
        assert r[k]["dhat"] == pytest.approx((H - 2) / (2 * H), abs=4 * r[k]["err"])
    assert S.converged(r, 1e-2, None) == "d-hat error <= 0.01 for every species"
    assert S.converged(r, 1e-4, None) is None
    assert S.converged(r, None, 100.0) == "every species decorrelated 100 times"
    # 16 capsules (memory limit 3/4) in fixed layers
    frozen = S.convergence(np.arange(40) * 0.5, np.tile(np.linspace(2, 8, 16), (40, 1)),
                           np.array([0, 1] * 8), H)
    assert frozen["memory"] == pytest.approx(1.0) and S.converged(frozen, 1.0, 1.0) is None
    assert r["memory"] < r["memory_limit"]
    assert S.convergence(np.arange(5) * 0.5, y[:5], sp, H)["s"] == {}


def test_the_stopping_rule_ends_a_run_early_and_a_resume_at_once(tmp_path):
    """--decorrelations: the run stops at the first checkpoint time its series meets it, says so
    and what it reached; resumed to a longer strain it stops again without a step.  Without a
    rule the run goes to its strain and still records what it reached."""
    kw = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=4, nsub=1, seed=1, record=0.1, checkpoint_every=0.5)
    a = suspension(tmp_path / "r", strain=4.0, decorrelations=0.2, **kw)
    assert a["status"] == "finished" and a["stopped_by"] == "every species decorrelated 0.2 times"
    assert a["strain"] < 4.0 - 1e-9 and a["decorrelations"] == 0.2
    assert all(a["convergence"][k]["decorrelations"] >= 0.2 for k in "sf")
    b = suspension(tmp_path / "r", strain=5.0, resume=True, decorrelations=0.2, **kw)
    assert b["stopped_by"] == a["stopped_by"] and b["steps"] == a["steps"] and b["strain"] == a["strain"]
    c = suspension(tmp_path / "plain", strain=0.5, **kw)
    assert c["stopped_by"] == "strain"
    assert set(c["convergence"]) == {"burn_strain", "memory", "memory_limit", "s", "f"}
    with pytest.raises(ValueError, match="target_error must be > 0"):
        S.SuspensionConfig(strain=1.0, target_error=0.0, **kw)


def test_the_multirate_run_holds_the_far_part_and_records_it(tmp_path):
    """multirate "far": the slit holds its far part over each step (a run close to the full one,
    not equal to it: the held part lags the stages); each session records its setting, and a
    resumed run may change it.  An unknown setting is refused."""
    kw = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, nsub=1, seed=3, record=0.1, checkpoint_every=0.2)
    full = suspension(tmp_path / "full", strain=0.4, **kw)
    far = suspension(tmp_path / "far", strain=0.2, multirate="far", **kw)
    far = suspension(tmp_path / "far", strain=0.4, resume=True, **kw)
    assert [x["multirate"] for x in far["sessions"]] == ["far", "off"] and full["sessions"][0]["multirate"] == "off"
    a, b = (np.array(_series(tmp_path / f / "series.csv")) for f in ("full", "far"))
    # centres and D within 1e-2 over the start, where the forces change fastest (4.8e-3 measured;
    # the error of a developed run and of a pair collision: data/benchmarks/README.md, multirate)
    assert a.shape == b.shape and 0 < np.abs(a - b).max() <= 1e-2
    with pytest.raises(ValueError, match="multirate"):
        S.SuspensionConfig(strain=1.0, multirate="all", **kw)


def test_a_resumed_others_hold_steps_as_the_uninterrupted_run(tmp_path):
    """multirate "others" extrapolates what it holds by its change over the last step: the
    checkpoint carries it, so 0 → 0.3, resume → 0.6 equals 0 → 0.6 in one go (1e-10), and the
    run is close to the full one, not equal to it."""
    kw = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, nsub=1, seed=3, record=0.1,
              checkpoint_every=0.3, scheme="rkc4")
    full = suspension(tmp_path / "full", strain=0.6, **kw)
    a = suspension(tmp_path / "a", strain=0.6, multirate="others", **kw)
    suspension(tmp_path / "b", strain=0.3, multirate="others", **kw)
    assert "history_held" in np.load(tmp_path / "b" / "checkpoint.npz").files
    b = suspension(tmp_path / "b", strain=0.6, resume=True, multirate="others", **kw)
    sa, sb, sf = (np.array(_series(tmp_path / f / "series.csv")) for f in ("a", "b", "full"))
    assert sa.shape == sb.shape == sf.shape and a["steps"] == b["steps"]
    assert np.abs(sa - sb).max() <= 1e-10
    assert 0 < np.abs(sa - sf).max() <= 1e-2
    # without what the checkpoint carries the resumed run steps otherwise: the check can fail
    suspension(tmp_path / "c", strain=0.3, multirate="others", **kw)
    z = dict(np.load(tmp_path / "c" / "checkpoint.npz"))
    np.savez(tmp_path / "c" / "checkpoint.npz", **{k: v for k, v in z.items() if not k.startswith("history_")})
    suspension(tmp_path / "c", strain=0.6, resume=True, multirate="others", **kw)
    assert np.abs(np.array(_series(tmp_path / "c" / "series.csv")) - sa).max() > 1e-10
