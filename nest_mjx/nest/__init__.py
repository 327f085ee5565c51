"""The 3-RPU Nest: closed-form kinematics and workspace, the position-driven leg drivers, its MJCF.

Imports only `nest_mjx.rotations`; the vessel that carries it builds on this package.
"""
