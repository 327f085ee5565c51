"""FFT ocean: wave spectra, the Tessendorf field, surface sampling and sea-state presets."""

from waves.field import WaveField, WaveGrid, WaveSpectrum, field_at, make_spectrum, pressure_heads_at, tile_length, wrap_time
from waves.sampling import sample_channels, sample_height, sample_surface
from waves.sea_state import PRESETS, SeaState, make_sea_states, preset, sample_sea_states

__all__ = [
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
