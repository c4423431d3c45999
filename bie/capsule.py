"""A capsule: a closed neo-Hookean membrane enclosing fluid of the same viscosity.

The capsule holds its rest mesh (a sphere of radius r, in units of the reference
radius a), its membrane law (Ca on its own radius → G = r/Ca in units of μγ̇a, and an
optional reduced bending modulus E_b = κ_B/(G r²)) and its
current vertex positions; the diagnostics (volume, area, Taylor D, stresslet)
are functions of the positions only.

Stresslet of the membrane forces (force-free particle, λ = 1, no double layer):

    S_ij = −Σ_n ½ (x_i F_j + x_j F_i)_n,  traceless part,

with x from the volume centroid and F_n the nodal force on the fluid
(Batchelor 1970).  A tank-treading capsule in shear has S_yy < 0.
"""
from __future__ import annotations

import numpy as np

from . import mesh as M
from .membrane import Membrane

#: bending part of the stability time, Ca·h·min(1, BEND_DT·h²/E_b) (``python -m benchmarks bie dt-sweep``)
BEND_DT = 1.0


class Capsule:
    """A capsule of capillary number ``ca`` (and bending E_b) with the rest shape ``rest``,
    a sphere of radius ``radius`` (Ca and E_b are defined on that radius)."""

    def __init__(self, rest: M.Mesh, ca: float, x: np.ndarray | None = None,
                 bending: float = 0.0, radius: float = 1.0):
        self.rest = rest
        self.ca = float(ca)
        self.bending = float(bending)
        self.radius = float(radius)
        self.membrane = Membrane(rest, ca, bending, self.radius)
        self.faces = self.membrane.faces
        self.x = np.array(rest.x if x is None else x, dtype=float)
        self.volume0 = M.volume(rest.x, rest.faces)
        self.area0 = M.area(rest.x, rest.faces)

    @classmethod
    def sphere(cls, nsub: int, ca: float, center=(0.0, 0.0, 0.0),
               bending: float = 0.0, radius: float = 1.0) -> "Capsule":
        rest = M.icosphere(nsub, radius)
        return cls(rest, ca, rest.x + np.asarray(center, dtype=float), bending, radius)

    @classmethod
    def from_shape(cls, path, ca: float, center=(0.0, 0.0, 0.0),
                   bending: float = 0.0, nsub: int | None = None,
                   radius: float = 1.0) -> "Capsule":
        """Load a steady shape written by the shear scene and centre it at ``center``.

        ``nsub``: the mesh level the scene runs at; a shape of another level, of another
        rest radius than ``radius`` (or, where its shear summary says so, of another Ca) is
        refused (:func:`check_shape`).
        """
        shape, rest = read_shape(path)
        check_shape(path, rest, ca, nsub, radius=radius)
        x = shape.x - M.centroid(shape.x, shape.faces) + np.asarray(center, dtype=float)
        return cls(rest, ca, x, bending, radius)

    # ---------------------------------------------------------- diagnostics
    def centroid(self, x=None) -> np.ndarray:
        return M.centroid(self.x if x is None else x, self.faces)

    def volume(self, x=None) -> float:
        return M.volume(self.x if x is None else x, self.faces)

    def area(self, x=None) -> float:
        return M.area(self.x if x is None else x, self.faces)

    def taylor(self, x=None):
        return M.taylor_deformation(self.x if x is None else x, self.faces)

    def stable_time(self, x=None, scale: float = 1.0) -> float:
        """Time scale of the explicit stability limit of this membrane at ``x``.

        Shear/area elasticity relaxes a mode of wavelength h on μh/G = (Ca/r)·h
        (capped at the advective h/γ̇ for Ca > r); bending relaxes it on
        μh³/κ_B = (Ca/r)·h³/(E_b r²), which is shorter when E_b r² > h²/BEND_DT.
        ``scale`` stretches the relaxation limit (a scheme with a longer real
        stability interval, :data:`bie.schemes.STEP_SCALE`), not the advective
        cap: min(scale·Ca/r, 1)·h.  A capsule of radius r at its own Ca thus takes the
        step of the unit capsule at that Ca: h scales with r.
        """
        h = M.min_edge(self.x if x is None else x, self.faces)
        r = self.radius
        t = min(scale * self.ca / r, 1.0) * h
        if self.bending > 0:
            t *= min(1.0, BEND_DT * h * h / (self.bending * r * r))
        return t

    def stresslet(self, x=None) -> np.ndarray:
        x = self.x if x is None else x
        fn, _ = self.membrane.forces(x)
        r = x - M.centroid(x, self.faces)
        s = -0.5 * (r.T @ fn + fn.T @ r)
        return s - np.trace(s) / 3.0 * np.eye(3)

    def mesh(self, x=None) -> M.Mesh:
        return M.Mesh(self.x if x is None else x, self.faces)


def check_shape(path, rest: M.Mesh, ca: float | None = None, nsub: int | None = None,
                what: str = "shape", radius: float | None = None):
    """A starting shape must be an icosphere of level ``nsub`` and rest radius ``radius``
    and, where its shear summary (``<shape>.json``) says, of capillary number ``ca``.
    Returns the summary's Ca (or None)."""
    n = rest.n_nodes
    level = M.icosphere_level(n)
    if M.icosphere_nodes(level) != n:
        raise ValueError(f"{what} {path}: {n} vertices is not an icosphere mesh")
    if nsub is not None and level != nsub:
        raise ValueError(f"{what} {path} is a level-{level} mesh but the run asks for nsub {nsub}: "
                         f"make the shape at the same nsub")
    if radius is not None:
        r = float(np.mean(np.linalg.norm(rest.x - rest.x.mean(axis=0), axis=1)))
        if abs(r - radius) > 1e-6 * radius:
            raise ValueError(f"{what} {path} has rest radius {r:.6g} but the run's capsule has "
                             f"radius {radius:g}: make the shape at the same radius")
    import json
    from pathlib import Path

    summary = Path(path).with_suffix(".json")
    shape_ca = None
    if summary.is_file():
        try:
            shape_ca = json.loads(summary.read_text()).get("ca")
        except (OSError, ValueError, AttributeError):
            shape_ca = None
    if ca is not None and shape_ca is not None and abs(float(shape_ca) - ca) > 1e-12 * max(1.0, ca):
        raise ValueError(f"{what} {path} is the steady shape of Ca {shape_ca:g} (its summary "
                         f"{summary.name}) but the run has Ca {ca:g}")
    return shape_ca


def write_shape(path, capsule: Capsule, extra=None) -> None:
    """Write the current shape with its rest positions (point data ``rest``)."""
    data = {"rest": capsule.rest.x}
    data.update(extra or {})
    M.write_vtu(path, capsule.mesh(), data)


def read_shape(path):
    """Read (shape, rest) meshes written by :func:`write_shape`."""
    import contextlib
    import io
    from pathlib import Path

    import meshio

    if not Path(path).is_file():
        raise FileNotFoundError(f"shape file {path} not found (write it with `python -m bie shear --out`)")
    said = io.StringIO()
    try:
        # meshio prints its complaint and may even call sys.exit on a corrupt file
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            m = meshio.read(path)
    except (Exception, SystemExit) as e:
        why = said.getvalue().strip().splitlines()[:1] or [str(e)]
        raise ValueError(f"{path}: not a readable VTU shape ({why[0]})") from None
    faces = np.ascontiguousarray(
        np.concatenate([c.data for c in m.cells if c.type == "triangle"]), dtype=np.int64)
    if "rest" not in m.point_data:
        raise ValueError(f"{path}: no 'rest' point data; not a shape written by bie")
    return (M.Mesh(np.asarray(m.points, dtype=float), faces),
            M.Mesh(np.asarray(m.point_data["rest"], dtype=float), faces))
