"""Deck stabilisers: the observation they read and the baselines (locked, PID, feedforward) beside a learned policy.

A stabiliser is a pure function of (params, observation, memory) that sits on top of the
simulator (`nest_mjx.sim`), which it imports; the simulator never imports it.
"""
