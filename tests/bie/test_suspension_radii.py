"""Suspensions of two species of unequal rest radii (bie.scenes.suspension, ``radii``)."""
import math

import numpy as np
import pytest

from bie.scenes import suspension as S
from bie.scenes.driver import Output, run

RADII = (0.5, 1.0)  # small stiff capsules among floppy ones of radius a


def _min_image(d, box):
    d = d.copy()
    d[..., 0] -= box.lx * np.round(d[..., 0] / box.lx)
    d[..., 2] -= box.lz * np.round(d[..., 2] / box.lz)
    return d


def test_the_start_of_unequal_radii_fills_the_volume_fraction_without_overlap():
    scene, box, species = S.suspension_scene((0.05, 0.5), 0.5, 0.12, 12, nsub=1, seed=3, radii=RADII)
    r = np.array(RADII)[species]
    assert sorted(species.tolist()) == [0] * 6 + [1] * 6
    assert [c.radius for c in scene.capsules] == r.tolist()
    # phi_v counts the capsules' own volumes: 6 (4 pi/3) (0.5^3 + 1)
    assert box.volume_fraction == pytest.approx(0.12, rel=1e-12)
    assert box.volume == pytest.approx(6 * 4 * math.pi / 3 * (0.125 + 1.0), rel=1e-12)
    c = np.array([cap.centroid(cap.x) for cap in scene.capsules])
    assert np.all(c[:, 1] >= r + 0.1 - 1e-12) and np.all(c[:, 1] <= box.height - r - 0.1 + 1e-12)
    i, j = np.triu_indices(12, 1)
    dist = np.linalg.norm(_min_image(c[i] - c[j], box), axis=1)
    assert np.all(dist >= r[i] + r[j] + 0.1 - 1e-12)
    # the small capsules are the icosphere scaled: an eighth of the volume of the large ones
    vol = np.array([cap.volume(cap.x) for cap in scene.capsules])
    assert vol[species == 0] == pytest.approx(vol[species == 1][0] / 8, rel=1e-12)


@pytest.mark.parametrize("start", ["random", "stratified", "inverted"])
def test_radii_of_a_are_the_default_start_bit_for_bit(start):
    a = S.suspension_scene((0.2, 0.5), 0.5, 0.12, 8, nsub=1, seed=4, start=start)
    b = S.suspension_scene((0.2, 0.5), 0.5, 0.12, 8, nsub=1, seed=4, start=start, radii=(1.0, 1.0))
    assert np.array_equal(a[2], b[2]) and a[1] == b[1]
    for ca, cb in zip(a[0].capsules, b[0].capsules):
        assert np.array_equal(ca.x, cb.x)


def test_unequal_radii_need_the_random_start():
    with pytest.raises(ValueError, match="random start"):
        S.suspension_scene((0.05, 0.5), 0.5, 0.12, 8, nsub=1, start="stratified", radii=RADII)
    with pytest.raises(ValueError, match="random start"):
        S.SuspensionConfig(ca=(0.05, 0.5), xf=0.5, phi=0.12, n=8, strain=1, start="inverted", radii=RADII)
    with pytest.raises(ValueError, match="r_s"):
        S.SuspensionConfig(ca=(0.05, 0.5), xf=0.5, phi=0.12, n=8, strain=1, radii=(0.0, 1.0))


def test_a_run_of_unequal_radii_records_them_resumes_and_its_statistics_bin_from_the_smaller(tmp_path):
    from hmc.suspension_runs import suspension_statistics

    kw = dict(ca=(0.1, 0.5), xf=0.5, phi=0.03, n=2, nsub=1, seed=2, record=0.05, checkpoint_every=0.5,
              radii=RADII)
    s = run(S.SuspensionConfig(strain=0.5, **kw), Output(folder=tmp_path / "a"))
    assert s["status"] == "finished" and s["radii"] == [0.5, 1.0]
    with pytest.raises(ValueError, match="radii"):
        run(S.SuspensionConfig(strain=1.0, **{**kw, "radii": (1.0, 1.0)}), Output(folder=tmp_path / "a", resume=True))
    s = run(S.SuspensionConfig(strain=1.0, **kw), Output(folder=tmp_path / "a", resume=True))
    assert s["status"] == "finished" and s["resumed"]
    H = 2 / 0.197
    st = suspension_statistics([str(tmp_path / "a")], H, n_bins=10, burn_in=0.0)
    assert st["radii"] == {"s": 0.5, "f": 1.0}
    assert st["nhat"]["y"][0] == pytest.approx(0.5 + (H - 1.0) / 20)
