"""bie: a compact Stokes boundary-integral solver for neo-Hookean capsules (λ = 1).

Modules by physical concept: ``mesh`` (icosphere surfaces, geometry, I/O),
``greens`` (the Green interface: Stokeslet, Blake wall tensor), ``slit`` (the
periodic slit: its GGEM Green's function, grid solver and one-capsule table), ``quadrature`` (single-layer
operator), ``membrane`` (neo-Hookean forces), ``flows`` (background flows),
``capsule``, ``solver`` (state advanced by ``step(dt)``), ``schemes`` (time
integrators) and ``scenes`` (shear, migrate, collide).
"""
__version__ = "0.1.0"
