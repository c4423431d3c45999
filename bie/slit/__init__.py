"""The periodic slit: no-slip walls y = 0 and y = H, periodic in x and z.

* :mod:`~bie.slit.green` — its Green's function by GGEM (:class:`PeriodicSlit`,
  :class:`SlitSettings`): a screened local sum plus a smooth global part;
* :mod:`~bie.slit.grid_stokes` — the grid solver of the global part
  (:class:`SlitStokes`: Fourier in x and z, Chebyshev in y);
* :mod:`~bie.slit.remainder_table` — for one capsule, the slit's smooth remainder
  G_slit − S − I_0 − I_H tabulated about it (:class:`TabulatedSlit`);
* :mod:`~bie.slit.chebyshev` — the Chebyshev points, derivatives, quadrature and
  barycentric weights the other modules share;
* ``_kernels`` — their numba kernels.
"""
from .green import PeriodicSlit, SlitSettings
from .grid_stokes import SlitStokes
from .remainder_table import TabulatedSlit

__all__ = ["PeriodicSlit", "SlitSettings", "SlitStokes", "TabulatedSlit"]
