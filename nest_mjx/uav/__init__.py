"""The UAV: an IRIS-class quadrotor in the vessel's MJX model, its own sensors and flight controller, and the landing task.

- `quadrotor`: airframe parameters (PX4's Iris), `add_uav` (free body, feet paired with the pad), rotor model;
- `layout`: where the UAV and the pad live in a compiled model (ground truth);
- `nav_sensors`, `navigation`: IMU, GNSS, barometer and the estimator the UAV flies on (never the truth);
- `flight_controller`: twist command -> velocity -> attitude/thrust -> rates -> rotor mixing;
- `wind`: mean wind profile and Dryden gusts; `vehicle`: one physics step of all of it;
- `payload`: the UAV as the simulator's payload (`SimConfig.payload`): `vehicle` and the judge at every physics step;
- `task`, `outcome`: the versioned landing task, its start sampler, and the outcome classifier.
The rendered sensors are in `nest_mjx.rendering`; the `nest_landing` env in `nest_mjx.envs`.
"""
