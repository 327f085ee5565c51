"""FFT ocean: wave spectra, the Tessendorf field, surface sampling and sea-state presets.

Imports nothing of this project: `nest_mjx` builds on it (and takes `GRAVITY` from here, so
the ocean's dispersion and the rigid-body physics share one g); `agents` never imports it.
"""

from waves.field import WaveField, WaveGrid, WaveSpectrum, field_at, make_spectrum, pressure_heads_at, tile_length, wrap_time
from waves.sampling import sample_channels, sample_height, sample_surface
from waves.spectra import GRAVITY
from waves.sea_state import PRESETS, SeaState, make_sea_states, preset, sample_sea_states

__all__ = [
    "GRAVITY",
    "PRESETS",
    "SeaState",
    "WaveField",
    "WaveGrid",
    "WaveSpectrum",
    "field_at",
    "make_sea_states",
    "make_spectrum",
    "preset",
    "pressure_heads_at",
    "sample_channels",
    "sample_height",
    "sample_sea_states",
    "sample_surface",
    "tile_length",
    "wrap_time",
]
