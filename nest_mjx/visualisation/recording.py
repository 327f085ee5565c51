"""A rerun recording of one trial, replayed from the trajectory that the trial's own scoring run recorded.

On the `sim_time` timeline (s from sensor power-on), at the control rate unless said:
- `/model/nest_usv/...`: the vessel's MJCF (hull mesh, legs, top plate, pad), logged by
  `rerun.mjcf`; every joint is animated by `Transform3D`s computed from the trial's qpos,
  one entity per joint under `/transforms/<joint>`;
- `/sea`: the sea patch around the vessel (`sea_mesh`, `SeaPatch.rate_hz`): static triangles,
  per-frame vertices and normals;
- `/wind`: the wind as a static arrow (a trial's wind is steady);
- `/thrusters`: each thruster's commanded force as an arrow at its site, in the hull's frame;
- `/series/tilt/{deck,nest}` (deg), `/series/legs` (m), `/series/actions` (rate commands in
  [-1, 1]), `/series/thrust` (N).
The recording's `trial` property holds the conditions and the metrics printed for it.

A mission's recording (`eval.py --rerun` without `--mission off`) is of its flight, from the
launch to the outcome, at the 10 Hz decision rate: the simulator there holds the UAV, so
`model.model_spec` holds the quadrotor and it is animated like every other body from qpos;
`log_landing` adds `/uav/{rgb,thermal,lidar}` (the images the lander acted on, at each
decision's start), `/uav/path` (its flown path, static) and `/series/landing/action`.
"""

from __future__ import annotations

import os
import tempfile
from typing import Callable, NamedTuple

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.mjcf import MjcfTree

from nest_mjx.evaluation.trajectory import Trajectory
from nest_mjx.sim.simulator import Simulator
from nest_mjx.uav.quadrotor import UAV_JOINT
from nest_mjx.vessel.mjcf import HULL_BODY, THRUSTERS
from nest_mjx.visualisation.model import model_spec
from nest_mjx.visualisation.sea_mesh import SeaPatch, sea_frames

TIMELINE = "sim_time"
MODEL = "model"
WIND_ARROW_M_PER_MS = 0.5  # arrow length per m/s of wind
THRUST_ARROW_M_PER_N = 1.5 / 600.0  # a thruster at full thrust (600 N) draws 1.5 m
SERIES = {  # entity -> (view title, line names)
    "series/tilt/deck": ("tilt (deg)", ["deck"]),
    "series/tilt/nest": ("tilt (deg)", ["Nest"]),
    "series/legs": ("leg lengths (m)", ["leg 1", "leg 2", "leg 3"]),
    "series/actions": ("rate commands", ["roll rate", "pitch rate"]),
    "series/thrust": ("thrusters (N)", [name.removeprefix("thruster_") for name in THRUSTERS]),
}


class Replay(NamedTuple):
    """What every part of a recording reads: the simulator that ran the trial, its trajectory, the model tree."""

    sim: Simulator
    trajectory: Trajectory
    tree: MjcfTree
    patch: SeaPatch

    def times(self, steps: np.ndarray | None = None) -> rr.TimeColumn:
        """The `sim_time` column of the given control steps (all by default): the end of each step."""
        count = self.trajectory.frames.wave_time.shape[0]
        steps = np.arange(count) if steps is None else steps
        return rr.TimeColumn(TIMELINE, duration=self.trajectory.start_s + (steps + 1) * self.trajectory.frame_dt)


def log_model(rec: rr.RecordingStream, replay: Replay) -> None:
    """The MJCF model (static), then every joint's transform at every step from qpos."""
    replay.tree.log_to_recording(rec)
    model, qpos = replay.sim.model, np.asarray(replay.trajectory.frames.qpos, np.float64)
    for joint in replay.tree.joints():
        adr = int(model.jnt_qposadr[model.joint(joint.name).id])
        columns = joint.compute_transform_columns(qpos[:, adr : adr + joint.num_values], clamp=False)
        rec.send_columns(f"transforms/{joint.name}", indexes=[replay.times()], columns=columns)


def log_sea(rec: rr.RecordingStream, replay: Replay) -> None:
    """The sea patch: static triangles and colour, vertices and normals per sea frame."""
    sea = sea_frames(replay.sim.config.grid, replay.sim.layout, replay.trajectory, replay.patch)
    frames, count = sea.vertices.shape[:2]
    rec.log("sea", rr.Mesh3D.from_fields(triangle_indices=sea.triangles, albedo_factor=(40, 110, 170, 200)),
            rr.CoordinateFrame("world"), static=True)
    columns = rr.Mesh3D.columns(vertex_positions=sea.vertices.reshape(-1, 3),
                                vertex_normals=sea.normals.reshape(-1, 3))
    rec.send_columns("sea", indexes=[replay.times(sea.steps)], columns=columns.partition([count] * frames))


def log_wind(rec: rr.RecordingStream, replay: Replay) -> None:
    """The wind (where it blows toward, its speed) as an arrow centred 2.5 m above the design position."""
    speed, direction = float(replay.trajectory.sea.wind_speed), float(replay.trajectory.sea.wind_direction)
    vector = WIND_ARROW_M_PER_MS * speed * np.array([np.cos(direction), np.sin(direction), 0.0])
    rec.log("wind", rr.Arrows3D(origins=[np.array([0.0, 0.0, 2.5]) - vector / 2], vectors=[vector],
                                labels=[f"wind {speed:.1f} m/s"], colors=[(230, 230, 240)]),
            rr.CoordinateFrame("world"), static=True)


def log_thrusters(rec: rr.RecordingStream, replay: Replay) -> None:
    """Every thruster's command as an arrow from its site along its force axis (hull frame), every step."""
    model = replay.sim.model
    sites = [model.site(name).id for name in THRUSTERS]
    axes = np.zeros((len(sites), 3))
    for i, (site, name) in enumerate(zip(sites, THRUSTERS, strict=True)):
        mujoco.mju_rotVecQuat(axes[i], model.actuator(name).gear[:3], model.site_quat[site])
    thrust = np.asarray(replay.trajectory.frames.thrust)  # (steps, thrusters), N
    vectors = THRUST_ARROW_M_PER_N * thrust[:, :, None] * axes[None]
    rec.log("thrusters", rr.Arrows3D.from_fields(origins=model.site_pos[sites], colors=[(240, 140, 30)]),
            rr.CoordinateFrame(HULL_BODY), static=True)
    rec.send_columns("thrusters", indexes=[replay.times()],
                     columns=rr.Arrows3D.columns(vectors=vectors.reshape(-1, 3)).partition([len(sites)] * len(thrust)))


def log_series(rec: rr.RecordingStream, replay: Replay) -> None:
    """Deck and Nest tilt, leg lengths, actions and thruster commands, one row per control step."""
    f = replay.trajectory.frames
    values = {"series/tilt/deck": np.degrees(f.deck_tilt)[:, None], "series/tilt/nest": np.degrees(f.nest_tilt)[:, None],
              "series/legs": f.leg_lengths, "series/actions": f.actions, "series/thrust": f.thrust}
    for entity, (_, names) in SERIES.items():
        rec.log(entity, rr.SeriesLines(names=names), static=True)
        rec.send_columns(entity, indexes=[replay.times()], columns=rr.Scalars.columns(scalars=values[entity]))


def log_landing(rec: rr.RecordingStream, replay: Replay) -> None:
    """A mission's UAV side (nothing for a stabiliser trial): the RGB, thermal and LiDAR images the lander acted on,
    stamped at each decision's start (a dropped modality as delivered: blank), its path, and its action ids."""
    landing = replay.trajectory.landing
    if landing is None:
        return
    count = landing.action.shape[0]
    seen = replay.times(np.arange(count) - 1)  # rendered at the decision's start: the end of the one before
    rgb = (255.0 * np.clip(np.asarray(landing.rgb), 0.0, 1.0)).astype(np.uint8)
    thermal = (255.0 * np.clip(np.asarray(landing.thermal), 0.0, 1.0)).astype(np.uint8)
    lidar = np.asarray(landing.lidar, np.float32)
    for name, images, kind in (("rgb", rgb, rr.ColorModel.RGB), ("thermal", thermal, rr.ColorModel.L)):
        rec.log(f"uav/{name}", rr.Image.from_fields(format=rr.components.ImageFormat(
            width=images.shape[2], height=images.shape[1], color_model=kind, channel_datatype=rr.ChannelDatatype.U8)),
            static=True)
        rec.send_columns(f"uav/{name}", indexes=[seen], columns=rr.Image.columns(buffer=images.reshape(count, -1)))
    rec.log("uav/lidar", rr.DepthImage.from_fields(format=rr.components.ImageFormat(
        width=lidar.shape[2], height=lidar.shape[1], channel_datatype=rr.ChannelDatatype.F32), meter=1.0), static=True)
    rec.send_columns("uav/lidar", indexes=[seen], columns=rr.DepthImage.columns(buffer=lidar.reshape(count, -1)))
    adr = int(replay.sim.model.jnt_qposadr[replay.sim.model.joint(UAV_JOINT).id])
    path = np.asarray(replay.trajectory.frames.qpos)[:, adr : adr + 3]
    rec.log("uav/path", rr.LineStrips3D([path], colors=[(250, 220, 60)]), rr.CoordinateFrame("world"), static=True)
    rec.log("series/landing/action", rr.SeriesPoints(names=["action id"]), static=True)
    rec.send_columns("series/landing/action", indexes=[seen],
                     columns=rr.Scalars.columns(scalars=np.asarray(landing.action, np.float64)))


Part = Callable[[rr.RecordingStream, Replay], None]
PARTS: tuple[Part, ...] = (log_model, log_sea, log_wind, log_thrusters, log_series, log_landing)


def blueprint(tree: MjcfTree, mission: bool = False) -> rrb.Blueprint:
    """3D scene (the MJCF's flat ground plane hidden under the sea; the eye on the vessel from astern, to port) beside
    the time series, one view per title; a mission adds the UAV's three images in a column and its actions."""
    hidden = [f"- {path}" for path in tree.get_visual_geometry_paths("world")]
    series = SERIES | ({"series/landing/action": ("lander actions", ["action id"])} if mission else {})
    titles = dict.fromkeys(title for title, _ in series.values())
    plots = [rrb.TimeSeriesView(name=title, contents=[f"+ /{e}" for e, (t, _) in series.items() if t == title])
             for title in titles]
    eye = rrb.EyeControls3D(position=[-9.0, -7.0, 4.0], look_target=[0.0, 0.0, 0.5], eye_up=[0.0, 0.0, 1.0])
    scene = rrb.Spatial3DView(name="trial", origin="/", contents=["+ /**", "- /series/**", "- /uav/rgb", "- /uav/thermal",
                                                                 "- /uav/lidar", *hidden], eye_controls=eye)
    images = [rrb.Spatial2DView(name=name, origin=f"/uav/{name}") for name in ("rgb", "thermal", "lidar")] if mission else []
    columns = [scene, *([rrb.Vertical(*images)] if images else []), rrb.Vertical(*plots)]
    return rrb.Blueprint(rrb.Horizontal(*columns, column_shares=[3, 1, 2] if images else [3, 2]),
                         rrb.TimePanel(timeline=TIMELINE), collapse_panels=True)


def _model_tree(sim: Simulator) -> MjcfTree:
    """The simulator's MJCF as rerun's model tree (rerun reads MJCF from a file: a temporary one)."""
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "nest_usv.xml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(model_spec(sim).to_xml())
        return MjcfTree.from_file_path(path, MODEL)


def record_trial(sim: Simulator, trajectory: Trajectory, *, path: str | None = None, spawn: bool = False,
                 properties: dict[str, object] | None = None, patch: SeaPatch = SeaPatch()) -> None:
    """Record one trial to `path` (.rrd) and/or a spawned viewer; `properties` become the recording's `trial`."""
    if path is None and not spawn:
        raise ValueError("record_trial needs a path, spawn=True or both")
    replay = Replay(sim, trajectory, _model_tree(sim), patch)
    rec = rr.RecordingStream("nest_mjx_trial")
    if spawn:
        rec.spawn(connect=False)
    sinks = ([rr.FileSink(path)] if path is not None else []) + ([rr.GrpcSink()] if spawn else [])
    rec.set_sinks(*sinks, default_blueprint=blueprint(replay.tree, mission=trajectory.landing is not None))
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if properties:
        rec.send_property("trial", rr.AnyValues(**properties))
    try:
        for part in PARTS:
            part(rec, replay)
        rec.flush()  # raises RuntimeError where a spawned viewer never answered; the file sink is complete anyway
    finally:
        rec.disconnect()


__all__ = ["PARTS", "Part", "Replay", "SERIES", "TIMELINE", "blueprint", "log_landing", "log_model", "log_sea",
           "log_series", "log_thrusters", "log_wind", "record_trial"]
