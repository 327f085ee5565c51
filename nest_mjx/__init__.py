"""MuJoCo-MJX vessel, 3-RPU Nest, hydrostatics, sensors, controllers and Brax environments."""
