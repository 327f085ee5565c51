"""Seeing a trial: the sea around the vessel, rerun recordings and offscreen pictures, replayed from a trial's own run.

Only `recording` imports rerun, and nothing imports `recording` unless a recording is asked
for (`eval.py --rerun`), so training and evaluation never load rerun.
"""
