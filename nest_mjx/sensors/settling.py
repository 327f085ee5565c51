"""How long the stabilised Nest takes to settle after sensor power-on: the warm-up that every trial and every
training metric leaves unscored (a constant alone, importing nothing, so numpy-only tools can read it)."""

#: Unscored time from sensor power-on before a trial is scored. bench/cold_start.py (CPU, 48
#: tuning seas): the PID-stabilised Nest is within 10 % of its steady tilt from 20 s after
#: power-on, the feedforward one (which leans on the vessel filter) from 40 s; the larger.
WARMUP_S = 40.0
