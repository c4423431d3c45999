"""Scenes: what is simulated (capsules, flow, kernel) and what each one measures.

* ``base``    — :class:`Scene` (capsules + flow + Green's function) and :class:`SymmetricPair`;
* ``shear``   — one capsule, unbounded simple shear → steady shape, D, θ, stresslet;
* ``migrate`` — one capsule above a wall (Blake) or in the periodic slit → migration velocity,
  slit table;
* ``collide`` — two capsules, unbounded shear → cross-stream displacements Δ of both;
* ``suspension`` — (first part) the box, species counts and start of a suspension in the
  periodic slit.
"""
