"""Deck stabilisers: the observation they read and the baselines (locked, PID, feedforward, PID + rate feedforward) beside a learned policy.

The baselines' default gains are package data, `tuned_gains.json`, written by `bench/tune_baselines.py`.

A stabiliser is a pure function of (params, observation, memory) that sits on top of the
simulator (`nest_mjx.sim`), which it imports; the simulator never imports it.
"""
