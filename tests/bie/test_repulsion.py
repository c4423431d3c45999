"""Short-range repulsion: the exact gradient of its energy, range, momentum, walls, periods."""
import numpy as np
import pytest

from bie.repulsion import Repulsion, periods


def _two_patches(gap, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-0.1, 0.1, (30, 3))
    b = rng.uniform(-0.1, 0.1, (30, 3)) + [0.0, 0.2 + gap, 0.0]
    return [a, b]


def test_forces_are_the_gradient_of_the_energy():
    rep = Repulsion(gap=0.15, strength=2.0, walls=(-0.12,))
    xs = _two_patches(-0.1)
    g = [5.0, 2.0]
    f, events = rep.forces(xs, g)
    assert events > 0
    h = 1e-6
    for c in range(2):
        for n in (0, 7, 19):
            for d in range(3):
                xp = [x.copy() for x in xs]
                xm = [x.copy() for x in xs]
                xp[c][n, d] += h
                xm[c][n, d] -= h
                fd = -(rep.energy(xp, g) - rep.energy(xm, g)) / (2 * h)
                assert f[c][n, d] == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_nothing_acts_beyond_the_gap_and_pairs_conserve_momentum():
    rep = Repulsion(gap=0.1, strength=1.0)
    far = _two_patches(0.15)          # the patches' y ranges are ≥ 0.15 apart
    f, events = rep.forces(far, [5.0, 5.0])
    assert np.linalg.norm(far[0][:, None] - far[1][None], axis=-1).min() >= 0.15
    assert events == 0 and all(np.abs(x).max() == 0 for x in f)
    near = _two_patches(-0.15)
    f, events = rep.forces(near, [5.0, 2.0])
    assert events > 0
    assert np.abs(f[0].sum(axis=0) + f[1].sum(axis=0)).max() <= 1e-12 * np.abs(f[0]).max()
    assert f[0][:, 1].sum() < 0 < f[1][:, 1].sum()     # pushed apart (b lies above a)
    zero, n0 = Repulsion(gap=0.1, strength=0.0).forces(near, [5.0, 2.0])
    assert n0 == 0 and all(np.abs(x).max() == 0 for x in zero)


def test_walls_push_into_the_fluid():
    rep = Repulsion(gap=0.1, strength=1.0, walls=(0.0, 5.0))
    x = np.array([[0.0, 0.05, 0.0], [1.0, 4.97, 0.0], [2.0, 2.0, 0.0]])
    (f,), events = rep.forces([x], [5.0])
    assert events == 2
    assert f[0, 1] > 0 and f[1, 1] < 0 and np.all(f[2] == 0) and np.all(f[:, [0, 2]] == 0)


def test_pairs_across_the_period():
    rep = Repulsion(gap=0.1, strength=1.0, period=10.0)
    a = np.array([[0.02, 3.0, 5.0]])
    b = np.array([[9.97, 3.0, 5.0]])              # 0.05 apart across x = 10
    f, events = rep.forces([a, b], [1.0, 1.0])
    assert events == 1 and f[0][0, 0] > 0 > f[1][0, 0]
    assert Repulsion(gap=0.1, strength=1.0).forces([a, b], [1.0, 1.0])[1] == 0


def test_bad_settings():
    with pytest.raises(ValueError, match="gap"):
        Repulsion(gap=0.0)
    with pytest.raises(ValueError, match="strength"):
        Repulsion(strength=-1.0)


@pytest.mark.parametrize("period, n, d0", [(None, 400, 0.25), (None, 400, 3.0), ((9.08, 9.08), 3888, 0.1),
                                           ((9.08, 9.08), 3888, 0.9), ((3.0, 0.4), 300, 0.15),
                                           (5.0, 1500, 0.25)])
def test_the_close_node_pairs_are_the_k_d_trees(period, n, d0):
    """The cell-list pair search (different owners, minimum image in x and z, a period of
    fewer than 3 cells as one) finds exactly the pairs of scipy's periodic k-d tree, for nodes
    several periods away and a range larger than the points' spread."""
    from bie.repulsion import node_pairs, node_tree

    rng = np.random.default_rng(7)
    L = (9.0, 9.0) if period is None else periods(period)
    pts = rng.uniform(size=(n, 3)) * [L[0], 10.0, L[1]]
    if period is not None:
        pts[:, 0] += rng.integers(-2, 3, n) * L[0]
        pts[:, 2] += rng.integers(-2, 3, n) * L[1]
    owner = rng.integers(0, 24, n)
    got = node_pairs(pts, owner, d0, period)
    ref = node_tree(pts, period).query_pairs(d0, output_type="ndarray")
    ref = ref[owner[ref[:, 0]] != owner[ref[:, 1]]]
    assert len(ref) > 0
    assert np.all(got[:, 0] < got[:, 1])
    assert {tuple(p) for p in got.tolist()} == {tuple(sorted(p)) for p in ref.tolist()}


def test_the_bucket_order_is_a_stable_sort_by_cell():
    """The counting sort of the cell lists against NumPy's stable argsort and bincount."""
    from bie._kernels import bucket_order

    cell = np.random.default_rng(2).integers(0, 17, 500)
    start = np.empty(21, dtype=np.int64)
    order = np.empty(500, dtype=np.int64)
    bucket_order(cell, start, order)
    np.testing.assert_array_equal(order, np.argsort(cell, kind="stable"))
    np.testing.assert_array_equal(start, np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=20))]))
