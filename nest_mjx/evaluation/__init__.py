"""Evaluation: parallel trials, metrics with confidence intervals, the paper's Table 1 and the reports.

`metrics`, `paper` and `report` are numpy only (eval.py checks its input before any jax
import); `trials` runs the simulator and the stabilisers.
"""
