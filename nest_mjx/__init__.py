"""The Nest USV simulator and its evaluation: vessel, 3-RPU Nest, sensors, controllers, UAV, Brax envs.

Subpackages by concern, lowest first; a module imports only from its own subpackage and
those listed before it (tests/test_layout.py checks this):

  rotations, cli, sharding
                shared math, command-line plumbing and data-parallel placement (no simulator imports)
  nest/         the 3-RPU platform: kinematics, leg drivers, its MJCF
  vessel/       the hull: mesh, hydrostatics, the vessel MJCF that carries the Nest
  sensors/      every sensor model: IMUs, attitude filter, GPS/compass, the sensor suite
  sim/          the simulated plant: the batched Simulator and its low-level layers
                (heave loop, setpoint integrator, position hold), which run under it
  control/      the stabilisers (locked, PID, feedforward, a learned policy), above it
  envs/         Brax environments, one per file; `import nest_mjx` registers them with Brax
                (lazily, importing no jax: nest_mjx/envs/__init__.py says how)
  evaluation/   trials, metrics, the paper's table and reports
  rendering/    the UAV's RGB, thermal and LiDAR: a JAX ray caster over the pad, the hull
                and the wave surface, the marker, per-episode degradations
  uav/          the quadrotor: airframe, its own sensors and estimator, flight controller,
                wind and gusts, the landing task and its outcomes

Outside: `waves` (the ocean) is imported here and never imports nest_mjx; `agents`
never imports nest_mjx; only train.py, eval.py and bench/ join the three.
"""

from nest_mjx.envs import register_on_brax_import as _register_on_brax_import

_register_on_brax_import()  # brax.envs.get_environment("nest_stabiliser") after `import nest_mjx`; imports no jax
