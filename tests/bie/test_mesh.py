"""Icosphere meshes, geometric moments, Taylor D, I/O."""
import numpy as np
import pytest

from bie import mesh


@pytest.mark.parametrize("nsub", [1, 2, 3, 4])
def test_icosphere_counts_and_orientation(nsub):
    m = mesh.icosphere(nsub)
    assert m.n_nodes == 10 * 4 ** nsub + 2
    assert m.n_faces == 20 * 4 ** nsub
    assert np.allclose(np.linalg.norm(m.x, axis=1), 1.0, atol=1e-15)
    av = mesh.area_vectors(m.x, m.faces)
    cen = m.x[m.faces].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", av, cen) > 0)
    assert mesh.volume(m.x, m.faces) > 0


def test_volume_area_converge_second_order():
    errs = [abs(mesh.volume(*_xf(n)) / (4 * np.pi / 3) - 1) for n in (1, 2, 3, 4)]
    rates = np.log2(np.array(errs[:-1]) / errs[1:])
    assert np.all(rates > 1.9)
    assert abs(np.sum(mesh.node_areas(*_xf(3))) - mesh.area(*_xf(3))) < 1e-12


def _xf(n):
    m = mesh.icosphere(n)
    return m.x, m.faces


def test_volume_gradient_is_exact_derivative():
    x, f = _xf(1)
    x = x * [1.2, 0.9, 1.1]
    g = mesh.volume_gradient(x, f)
    eps = 1e-6
    for i in (0, 7, 30):
        for d in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, d] += eps
            xm[i, d] -= eps
            fd = (mesh.volume(xp, f) - mesh.volume(xm, f)) / (2 * eps)
            assert abs(fd - g[i, d]) < 1e-9


def test_linear_map_gives_exact_ellipsoid_axes_and_taylor():
    """The icosphere second moment is isotropic, so a linear map fixes the axes exactly."""
    x, f = _xf(2)
    th = np.radians(30.0)
    rot = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    y = (x * [2.0, 1.0, 0.5]) @ rot.T + [3.0, -1.0, 2.0]
    lengths, axes = mesh.ellipsoid_axes(y, f)
    assert np.allclose(lengths / lengths[0], [1.0, 0.5, 0.25], atol=1e-12)
    d, theta = mesh.taylor_deformation(y, f)
    assert abs(d - 1.0 / 3.0) < 1e-12
    assert abs(theta - 30.0) < 1e-9
    assert np.allclose(mesh.centroid(y, f), [3.0, -1.0, 2.0], atol=1e-12)


def test_quality_and_edges():
    x, f = _xf(2)
    q = mesh.element_quality(x, f)
    assert 0.9 < q.min() <= q.max() <= 1.0 + 1e-12
    assert mesh.min_edge(x, f) > 0


def test_bad_nsub():
    for bad in (0, 6, 2.5):
        with pytest.raises(ValueError):
            mesh.icosphere(bad)


def test_vtu_roundtrip(tmp_path):
    m = mesh.icosphere(1)
    mesh.write_vtu(tmp_path / "s.vtu", m, {"rest": m.x})
    back = mesh.read_mesh(tmp_path / "s.vtu")
    assert np.allclose(back.x, m.x) and np.array_equal(back.faces, m.faces)


def test_pvd_series(tmp_path):
    m = mesh.icosphere(1)
    w = mesh.SeriesWriter(tmp_path / "run.pvd", m)
    for t in (0.0, 0.5):
        w.write(t, m.x * (1 + t))
    w.close()
    text = (tmp_path / "run.pvd").read_text()
    assert text.count("<DataSet") == 2 and 'timestep="0.5"' in text
    back = mesh.read_mesh(tmp_path / "run" / "00001.vtu")
    assert np.allclose(back.x, 1.5 * m.x)


@pytest.mark.parametrize("nsub", [1, 3])
def test_measures_kernel_matches_the_numpy_references(nsub):
    m0 = mesh.icosphere(nsub)
    rng = np.random.default_rng(nsub)
    x = m0.x * [1.3, 0.8, 1.0] + [0.3, 4.0, -2.0] + rng.normal(scale=0.02, size=m0.x.shape)
    f = m0.faces
    m = mesh.measures(x, f)
    assert m.volume == pytest.approx(mesh.volume(x, f), rel=1e-13)
    assert m.area == pytest.approx(mesh.area(x, f), rel=1e-13)
    np.testing.assert_allclose(m.centroid, mesh.centroid(x, f), rtol=0, atol=1e-13)
    np.testing.assert_allclose(m.volume_gradient, mesh.volume_gradient(x, f), rtol=0, atol=1e-14)
    np.testing.assert_allclose(m.node_areas, mesh.node_areas(x, f), rtol=1e-13)
    np.testing.assert_allclose(m.node_normals, mesh.node_normals(x, f), rtol=0, atol=1e-14)
    assert m.min_quality == pytest.approx(mesh.element_quality(x, f).min(), rel=1e-13)
    av, nn = mesh.area_vectors(x, f), mesh.node_normals(x, f)
    assert m.min_fold == pytest.approx(np.einsum("ij,ij->i", av, nn[f].sum(axis=1)).min(),
                                       rel=1e-12)
    assert m.min_fold > 0


def test_measures_see_a_folded_element():
    m0 = mesh.icosphere(2)
    f = m0.faces
    x = m0.x.copy()
    a, b = f[0, 0], f[0, 1]
    x[[a, b]] = x[[b, a]]          # two neighbours swapped: the elements between them fold
    av, nn = mesh.area_vectors(x, f), mesh.node_normals(x, f)
    ref = np.einsum("ij,ij->i", av, nn[f].sum(axis=1)).min()
    assert ref <= 0
    assert mesh.measures(x, f).min_fold == pytest.approx(ref, rel=1e-12)


def test_sharpest_fold_angle_is_small_on_a_sphere_and_past_90_on_a_fold():
    m = mesh.icosphere(2)
    assert mesh.sharpest_fold_deg(m.x, m.faces) < 20.0
    x = m.x.copy()
    a, b = m.faces[0, :2]
    x[[a, b]] = x[[b, a]]                     # the solver's fold check trips here
    assert mesh.measures(x, m.faces).min_fold <= 0
    assert mesh.sharpest_fold_deg(x, m.faces) > 90.0
