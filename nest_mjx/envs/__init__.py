"""Brax environments, one per file (MuJoCo Playground style): `nest_stabiliser` now, the landing env next.

Envs build on `sim` and `control`; `evaluation` does not import them.
"""
