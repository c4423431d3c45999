"""Scenes: what is simulated (capsules, flow, kernel) and what each one measures.

* ``base``    — :class:`Scene` (capsules + flow + Green's function) and :class:`SymmetricPair`;
* ``driver``  — :func:`run` (one driver for every scene: checks, checkpoint/resume, progress,
  summary), :class:`Output` and the shared settings :class:`RunConfig`;
* ``shear``   — one capsule, unbounded simple shear → steady shape, D, θ, stresslet;
* ``migrate`` — one capsule above a wall (Blake) or in the periodic slit → migration velocity,
  slit table;
* ``collide`` — two capsules, unbounded shear → cross-stream displacements Δ of both;
* ``suspension`` — the box, species counts, start and run folder of a suspension in the
  periodic slit.

Each scene module holds its configuration (``ShearConfig`` …) and the per-scene part of the
driver (``ShearRun`` …).
"""
