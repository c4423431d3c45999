"""Scenes: what is simulated (capsules, flow, kernel) and what each one measures.

* ``shear``   — one capsule, unbounded simple shear → steady shape, D, θ, stresslet.
"""
