"""Scenes: what is simulated (capsules, flow, kernel) and what each one measures.

* ``base``    — :class:`Scene` (capsules + flow + Green's function) and :class:`SymmetricPair`;
* ``shear``   — one capsule, unbounded simple shear → steady shape, D, θ, stresslet;
* ``migrate`` — one capsule above a wall (Blake) → migration velocity v_w(y0), slit table;
* ``collide`` — two capsules, unbounded shear → cross-stream displacements Δ of both.
"""
