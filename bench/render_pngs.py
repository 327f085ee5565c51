"""PNGs of every rendered modality, clean and degraded, from the fixed demo scene, into docs/sensors/.

    python bench/render_pngs.py [--out docs/sensors]

The scene (`nest_mjx.rendering.demo`): the vessel level at its design draft in the
moderate preset sea, the UAV at 8 m and at 3 m (where the marker's code resolves) and
then the 8 m view under each degradation alone (noise, occlusion, glare/fog, dropout)
and under one draw of the `degraded` suite. One PNG per modality, one panel per case.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from nest_mjx.rendering import RENDER_SUITES, Degradation, RenderConfig, draw_degradation, no_degradation, render_all  # noqa: E402
from nest_mjx.rendering.demo import demo_sea, design_scene  # noqa: E402

HIGH = (jnp.array([2.0, -1.0, 8.0]), jnp.float32(0.5))
LOW = (jnp.array([0.3, -0.2, 3.0]), jnp.float32(0.5))


def _only(**fields: list[float]) -> Degradation:
    """A clear draw with some fields replaced, the same for all three modalities."""
    clear = no_degradation()
    return clear._replace(**{k: jnp.broadcast_to(jnp.asarray(v), getattr(clear, k).shape) for k, v in fields.items()})


def cases(config: RenderConfig) -> list[tuple[str, tuple[jax.Array, jax.Array], Degradation]]:
    """(title, (uav position, yaw), degradation) of each panel."""
    return [
        ("clean, 8 m", HIGH, no_degradation()),
        ("clean, 3 m", LOW, no_degradation()),
        ("noisy (x5)", HIGH, _only(noise_gain=[5.0] * 3)),
        ("occluded", HIGH, _only(occluder=[[0.3, 0.7, 0.3]] * 3)),
        ("glare / fog", HIGH, _only(contrast=[0.35] * 3)),
        ("dropped", HIGH, _only(dropped=[True] * 3)),
        ("'degraded' draw", HIGH, draw_degradation(RENDER_SUITES["degraded"], jax.random.PRNGKey(8))),
    ]


def describe(draw: Degradation, index: int) -> str:
    """What a draw does to modality `index`, in a few words."""
    parts = [
        "dropped" * bool(draw.dropped[index]),
        f"noise x{float(draw.noise_gain[index]):g}" * bool(draw.noise_gain[index] != 1.0),
        "occluded" * bool(draw.occluder[index, 2] > 0.0),
        f"contrast {float(draw.contrast[index]):.2f}" * bool(draw.contrast[index] < 1.0),
    ]
    return ", ".join(p for p in parts if p) or "clear"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/sensors"))
    args = parser.parse_args()
    config = RenderConfig(suite=RENDER_SUITES["degraded"])  # its nominal noise; each panel's draw picks the faults
    scene, sea = design_scene(config.geometry), demo_sea(config.wave_grid)
    render = jax.jit(render_all, static_argnums=0)
    panels = [
        (title, draw, render(config, scene, sea, *pose, draw, jax.random.PRNGKey(7))) for title, pose, draw in cases(config)
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    styles = {
        "rgb": dict(),
        "thermal": dict(cmap="inferno", vmin=0.0, vmax=1.0),
        "lidar": dict(cmap="viridis", vmin=0.0, vmax=16.0),  # the task's farthest sea returns, 12 m up
    }
    for index, (name, style) in enumerate(styles.items()):
        wide = name == "lidar"
        fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 1.7 if wide else 2.8), constrained_layout=True)
        for ax, (title, draw, obs) in zip(axes, panels):
            image = getattr(obs, name)
            shown = ax.imshow(jax.device_get(image), interpolation="nearest", aspect="auto" if wide else "equal", **style)
            ax.set_title(f"{title}\n{describe(draw, index)}; mask {int(obs.mask[index])}", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
        if name != "rgb":
            lo, hi = config.thermal_look.span_c
            label = "range m (0: none)" if wide else f"T {lo:g}..{hi:g} C"
            fig.colorbar(shown, ax=axes, shrink=0.8, label=label)
        fig.savefig(args.out / f"{name}.png", dpi=110)
        plt.close(fig)
        print(f"wrote {args.out / f'{name}.png'}")


if __name__ == "__main__":
    main()
