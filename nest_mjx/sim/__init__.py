"""The simulated plant: the batched `Simulator` (MJX vessel + Nest in FFT waves) and what runs under it.

The low-level layers (setpoint integrator, heave loop, position hold) are part of the
plant, as on the real boat, so they live here, below the stabilisers of `control/`.
Imports `nest`, `vessel`, `sensors` and `waves`; never `control`, `envs` or `evaluation`.
"""
