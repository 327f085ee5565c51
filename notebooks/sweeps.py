"""What the sweep notebooks share: their sizes, the ECKV sweep grid, and one batched rollout that keeps every env's legs.

`NEST_MJX_NOTEBOOK_SIZE` picks the size: "ci" (what tests/test_notebooks.py executes: a few sea states, seconds of
simulated time), "cpu" (minutes on a CPU; the stored outputs) or "full" (thousands of sea states, the paper's
40 s warm-up and 60 s scored, for a GPU).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # eval.py, for the SAC policy

import eval as eval_cli  # noqa: E402
from agents.inference import Policy  # noqa: E402
from nest_mjx.control.stabilisers import Stabiliser, baseline, side_by_side as switch  # noqa: E402
from nest_mjx.evaluation.trials import CONTROLLERS, CPU_CHUNK, rollout_metrics  # noqa: E402
from nest_mjx.sim.simulator import SimConfig, SimState, Simulator  # noqa: E402
from waves import SeaState, WaveGrid, make_spectrum  # noqa: E402
from waves.field import directional_variance  # noqa: E402
from waves.spectra import OMEGA_C_RANGE  # noqa: E402

K_FINE = np.logspace(-4, 3, 40_000).astype(np.float32)  # rad/m, where a spectrum's Hs is integrated


@dataclasses.dataclass(frozen=True)
class Size:
    """How far a notebook sweeps: grid points per axis, sea states per point and the trial's horizon."""

    winds: int  # U10 (ECKV, JONSWAP) or U19.5 (Pierson-Moskowitz) values over 1..10 m/s
    omegas: int  # ECKV inverse wave ages over 0.84..5
    fetches: int  # JONSWAP fetches, log-spaced over 1..300 km
    seeds: int  # sea states (wave phases, a direction each) per grid point
    warmup_s: float
    scored_s: float
    chunk: int | None  # envs per compiled run (None: all at once; a CPU_CHUNK on a CPU)


# ci's chunk (20) holds either notebook's batch: both compile one program, the second from the compilation cache.
SIZES = {
    "ci": Size(winds=2, omegas=2, fetches=1, seeds=1, warmup_s=1.0, scored_s=1.0, chunk=20),
    "cpu": Size(winds=4, omegas=3, fetches=3, seeds=2, warmup_s=10.0, scored_s=10.0, chunk=CPU_CHUNK),
    "full": Size(winds=10, omegas=9, fetches=6, seeds=10, warmup_s=40.0, scored_s=60.0, chunk=None),
}


def size(name: str) -> Size:
    """The named size, or a ValueError listing them."""
    if name not in SIZES:
        raise ValueError(f"NEST_MJX_NOTEBOOK_SIZE={name!r}: choose one of {sorted(SIZES)}")
    return SIZES[name]


def winds(s: Size) -> np.ndarray:
    """The swept wind speeds, m/s."""
    return np.linspace(1.0, 10.0, s.winds)


def omegas(s: Size) -> np.ndarray:
    """The swept ECKV inverse wave ages, from fully developed (0.84) to very young (5)."""
    return np.geomspace(*OMEGA_C_RANGE, s.omegas)


def fetches_m(s: Size) -> np.ndarray:
    """The swept JONSWAP fetches, m."""
    return np.geomspace(1e3, 3e5, s.fetches) if s.fetches > 1 else np.array([1e5])


class GridSea(NamedTuple):
    """Sea states (the fields of `SeaState`) that also name the `WaveGrid` each one's waves come from."""

    wind_speed: jax.Array  # (B,) m/s
    wind_direction: jax.Array  # (B,) rad
    omega_c: jax.Array  # (B,) sets the tile (`waves.tile_length`) whatever the spectrum
    key: jax.Array  # (B, 2)
    grid: jax.Array  # (B,) int: the index into `SeaOfGrids.grids`


def seas(wind: np.ndarray, omega_c: np.ndarray, s: Size, grid: np.ndarray | int = 0, seed: int = 0) -> GridSea:
    """`s.seeds` sea states at every (wind, omega_c, grid) point (flattened, point-major): random phases and directions."""
    wind, omega_c, grid = (np.repeat(np.ravel(x), s.seeds) for x in np.broadcast_arrays(wind, omega_c, grid))
    directions = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, wind.size)
    return GridSea(jnp.asarray(wind, jnp.float32), jnp.asarray(directions, jnp.float32), jnp.asarray(omega_c, jnp.float32),
                   jax.random.split(jax.random.PRNGKey(seed), wind.size), jnp.asarray(grid, jnp.int32))


@functools.lru_cache(maxsize=None)
def _batched(sim: Simulator, stabiliser: Stabiliser, warmup_steps: int, scored_steps: int) -> Callable:
    """The jitted vmap of one-env rollouts (per-env params), built once per (simulator, stabiliser, horizon)."""

    def one(params: Any, memory: Any, sea: GridSea) -> dict[str, Any]:
        return rollout_metrics(sim, stabiliser, params, memory, sea, warmup_steps, scored_steps, per_env_params=True,
                               trajectory=True)

    return jax.jit(jax.vmap(one, in_axes=(0, None, 0)))


def rollout(sim: Simulator, stabiliser: Stabiliser, params: Any, memory: Any, sea: GridSea, s: Size) -> dict[str, np.ndarray]:
    """`rollout_metrics` of every env (per-env `params`), each env also keeping its own per-step legs and actions.

    The batch runs as a vmap of one-env rollouts, so that `trajectory=True` records every env, not one; in
    chunks of `s.chunk` envs (the last one padded: one compiled shape; on a CPU at most `CPU_CHUNK`, as
    XLA:CPU hangs in wider batches). Tilts come back in degrees; `leg_lengths` (B, steps, 3), `actions` (B, steps, 2).
    """
    dt = sim.config.control_dt
    warmup, scored = round(s.warmup_s / dt), round(s.scored_s / dt)
    batched = _batched(sim, stabiliser, warmup, scored)
    n = sea.wind_speed.shape[0]
    chunk = s.chunk or (CPU_CHUNK if jax.default_backend() == "cpu" else n)
    outs = []
    for start in range(0, n, chunk):
        idx = np.arange(start, start + chunk) % n
        take = lambda x: jnp.asarray(x)[idx][:, None]  # noqa: E731
        out = batched(take(params), memory, jax.tree.map(take, sea))
        frames = out.pop("trajectory")
        outs.append(jax.device_get({k: v[:, 0] for k, v in out.items()})
                    | jax.device_get({"leg_lengths": frames.leg_lengths, "actions": frames.actions}))
    out = {k: np.concatenate([o[k] for o in outs])[:n] for k in outs[0]}
    for key in ("mean_deck_tilt", "mean_nest_tilt"):
        out[key + "_deg"] = np.where(out["nonfinite"], np.nan, np.degrees(out.pop(key)))
    out["below_1deg_pct"] = np.where(out["nonfinite"], np.nan, 100.0 * out.pop("below_1deg"))
    out["scored_from"] = warmup
    return out


class SeaOfGrids(Simulator):
    """The default simulator whose env i draws its waves from `grids[sea.grid[i]]`: another spectrum, or fetch.

    Only the initial amplitudes h0 depend on the spectrum (a step transforms whatever h0 an env holds), so one
    compiled run covers every spectrum: `reset` draws each grid's h0 for every env and keeps each env's own.
    The grids may differ in `spectrum` and `fetch_m` only.
    """

    def __init__(self, grids: tuple[WaveGrid, ...]) -> None:
        same = {dataclasses.replace(g, spectrum="eckv", fetch_m=1.0) for g in grids}
        if len(same) != 1:
            raise ValueError("the grids may differ in spectrum and fetch_m only")
        super().__init__(SimConfig(grid=grids[0]))
        self.grids = grids

    def reset(self, key: jax.Array, sea: GridSea) -> SimState:
        """`Simulator.reset`, each env's h0 from its own grid."""
        drawn = [make_spectrum(grid, plain(sea)) for grid in self.grids]
        envs = jnp.arange(sea.grid.shape[0])
        spectrum = jax.tree.map(lambda *xs: jnp.stack(xs)[sea.grid, envs], *drawn)
        return super().reset(key, plain(sea))._replace(spectrum=spectrum)


@functools.lru_cache(maxsize=None)
def simulator(s: Size) -> SeaOfGrids:
    """The one simulator of both notebooks: ECKV, Pierson-Moskowitz, then JONSWAP at each of `fetches_m(s)`."""
    jonswap = tuple(WaveGrid(spectrum="jonswap", fetch_m=float(f)) for f in fetches_m(s))
    return SeaOfGrids((WaveGrid(), WaveGrid(spectrum="pierson_moskowitz"), *jonswap))


def side_by_side(sim: Simulator, weights: str = os.path.join(ROOT, "weights", "stabiliser.npz")) -> tuple[Stabiliser, Any]:
    """One stabiliser that is `CONTROLLERS[i]` in the envs whose parameter is i, and its initial memory.

    The baselines run at their tuned defaults, sac is the shipped policy (`eval.policy_stabiliser`): every
    controller meets the same seas in one compiled run.
    """
    return switch([baseline(name, sim) for name in CONTROLLERS[:-1]] + [eval_cli.policy_stabiliser(Policy.load(weights))])


def plain(sea: GridSea) -> SeaState:
    """The `SeaState` fields of a `GridSea`."""
    return SeaState(sea.wind_speed, sea.wind_direction, sea.omega_c, sea.key)


_variance = jax.jit(directional_variance, static_argnums=0)  # compiled once per grid (eager: op by op)


def tile_facts(sim: SeaOfGrids, sea: GridSea) -> tuple[np.ndarray, np.ndarray]:
    """The Hs (m) and rms slope (deg) that each sea's tile resolves: sums over its directional variance."""
    n = sim.grids[0].n
    f = np.fft.fftfreq(n, 1.0 / n)
    lattice = np.hypot(f[:, None], f[None, :])
    grid = np.asarray(sea.grid)
    hs, slope = np.empty(grid.size), np.empty(grid.size)
    for g in np.unique(grid):
        mine = grid == g
        variance, tile = map(np.asarray, _variance(sim.grids[g], plain(jax.tree.map(lambda x: x[mine], sea))))
        k = 2.0 * np.pi / tile[:, None, None] * lattice
        hs[mine] = 4.0 * np.sqrt(variance.sum(axis=(1, 2)))
        slope[mine] = np.degrees(np.arctan(np.sqrt((k**2 * variance).sum(axis=(1, 2)))))
    return hs, slope


def heatmap(ax: Any, x: np.ndarray, y: np.ndarray, values: np.ndarray, **style: Any) -> Any:
    """values (x.size, y.size) as equal cells labelled with the swept values (the axes are rarely linear); nan: blank."""
    mesh = ax.pcolormesh(np.ma.masked_invalid(np.asarray(values, float).T), **style)
    ax.set_xticks(np.arange(x.size) + 0.5, [f"{v:.3g}" for v in x])
    ax.set_yticks(np.arange(y.size) + 0.5, [f"{v:.3g}" for v in y])
    return mesh
