"""The USV hull: triangle mesh and hydrostatic properties, mesh hydrostatics with damping and wind, the vessel MJCF.

The vessel MJCF carries the Nest, so this package imports `nest_mjx.nest`; gravity comes from `waves`.
"""
