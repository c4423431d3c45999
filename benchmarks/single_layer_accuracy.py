"""Accuracy of the single layer on the unit sphere (the numbers of the bie-core issue).

    python benchmarks/single_layer_accuracy.py

Uniform traction f: exact u = 2f/3 on the surface (Stokes); uniform normal
traction: exact u = 0, free space and Blake wall at h = 1.5, 3.
"""
import numpy as np

from bie import greens, mesh
from bie.quadrature import QuadratureOptions, SingleLayer


def main():
    prev = None
    for nsub in (1, 2, 3, 4):
        m = mesh.icosphere(nsub)
        f = np.tile([0.3, -1.0, 0.5], (m.n_nodes, 1))
        u = SingleLayer(greens.free_space(), QuadratureOptions()).velocity(m.x, m.faces, f)
        exact = 2.0 / 3.0 * f[0]
        err = np.linalg.norm(u - exact, axis=1).max() / np.linalg.norm(exact)
        rate = "" if prev is None else f"  observed order {np.log2(prev / err):.2f}"
        prev = err
        n = mesh.node_normals(m.x, m.faces)
        normal = {g.name + (f" h={-g.wall:g}" if g.kind else ""):
                  np.abs(SingleLayer(g).velocity(m.x, m.faces, n)).max()
                  for g in (greens.free_space(), greens.blake(-1.5), greens.blake(-3.0))}
        print(f"nsub {nsub} ({m.n_nodes} nodes): uniform traction max rel. error {err:.3e}{rate}; "
              "normal traction max |u|: " + ", ".join(f"{k} {v:.2e}" for k, v in normal.items()))


if __name__ == "__main__":
    main()
