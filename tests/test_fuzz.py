"""Fuzzing of bad input (issue 17): train.py's and eval.py's arguments, parsed and validated in this process (nothing
trains or simulates: reaching the run is a sentinel), and the public API's inputs (`waves.preset`, `make_sea_states`,
`make_spectrum`, `WaveGrid`, `Policy.load`, observations given to the numpy policy). Every bad input gets a clear
error: the CLIs exit 2 with one line and write nothing; the API raises TypeError or ValueError in one line naming
what is wrong. Derandomized hypothesis, few examples, so that CI cannot flake and stays cheap."""

from __future__ import annotations

import hashlib
import json
import math
import sys
import types
from pathlib import Path

import jax
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nest_mjx.evaluation
from agents.inference import Policy
from nest_mjx.cli import MAX_SEED
from waves import WaveGrid, make_sea_states, make_spectrum, preset
from waves.sea_state import MAX_WIND_SPEED, OMEGA_C_RANGE, SeaState

ROOT = Path(__file__).resolve().parent.parent
FEW = settings(max_examples=25, deadline=None, derandomize=True, database=None,
               suppress_health_check=[HealthCheck.function_scoped_fixture])
MANY = settings(FEW, max_examples=300)  # a CLI's checks run in milliseconds, over many more combinations


class Reached(Exception):
    """The arguments passed every check: the run (training, the trials) would start here."""


def _snapshot(folder: Path) -> dict[str, str]:
    """Every file under folder, by relative path, with the SHA-256 of its bytes."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _outcome(prog: str, main, argv: list[str], capsys: pytest.CaptureFixture) -> str:
    """'reached' where main gets past every check, else 'refused' after asserting exit 2 with one line on stderr
    (`<prog>: ...`, no traceback) and nothing on stdout."""
    try:
        main(argv)
    except Reached:
        capsys.readouterr()
        return "reached"
    except SystemExit as exc:
        out, err = capsys.readouterr()
        assert exc.code == 2, (argv, err)
        assert out == "" and len(err.splitlines()) == 1 and err.startswith(f"{prog}: "), (argv, out, err)
        return "refused"
    pytest.fail(f"{argv}: returned without reaching the run or refusing")


@st.composite
def _flags(draw, good: dict[str, list], bad: dict[str, list], required: str | None = None) -> tuple[list, str | None]:
    """(flags, the flag given a bad value or None): some of the good flags (each at most once, in any order; a
    required one mostly present), each with one of its values (None: a switch), and half the time one flag with
    one of its bad values, which the CLI must refuse whatever the others say."""
    names = draw(st.lists(st.sampled_from(sorted(good)), unique=True, max_size=6))
    if required and required not in names and draw(st.integers(0, 9)):
        names.insert(0, required)
    flags = [(n, draw(st.sampled_from(good[n]))) for n in names]
    if not draw(st.booleans()):
        return flags, None
    name = draw(st.sampled_from(sorted(bad)))
    flags = [f for f in flags if f[0] != name]
    flags.insert(draw(st.integers(0, len(flags))), (name, draw(st.sampled_from(bad[name]))))
    return flags, name


def _argv(flags: list[tuple[str, object]]) -> list[str]:
    argv: list[str] = []
    for name, value in flags:
        argv += [name] if value is None else [name, *map(str, value if isinstance(value, tuple) else (value,))]
    return argv


# ---------------------------------------------------------------- a folder the CLIs must leave as it is


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An existing stabiliser run folder (its config.json and checkpoint), a truncated policy file, a plain file."""
    root = tmp_path_factory.mktemp("fuzz")
    run = root / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"agent": "stabiliser", "sea": "rough", "envs": 2, "steps": 600,
                                                 "seed": 0, "episode_steps": 3000, "sensors": "as-built"}))
    (run / "checkpoint.npz").write_bytes(b"a checkpoint the checks never open")
    torn = root / "torn.npz"
    torn.write_bytes((ROOT / "weights" / "stabiliser.npz").read_bytes()[:-30])
    (root / "a_file").write_text("")
    return {"root": root, "run": run, "torn": torn, "file": root / "a_file"}


# ---------------------------------------------------------------- train.py


@pytest.fixture(scope="module")
def train_main() -> types.FunctionType:
    sys.path.insert(0, str(ROOT))
    try:
        import train
    finally:
        sys.path.remove(str(ROOT))
    return train.main


def _train_pools(f: dict[str, Path]) -> tuple[dict[str, list], dict[str, list]]:
    """(good values, bad values) of train.py's flags."""
    run, root = str(f["run"]), f["root"]
    good = {
        "--agent": ["stabiliser", "lander", "all"], "--sea": ["calm", "rough", "mixed"], "--envs": [2, 192],
        "--steps": [600, 1], "--seed": [0, 7], "--out": [str(root / "new-run"), run], "--resume": [run],
        "--max-minutes": [0.5], "--sensors": ["as-built", "ideal"], "--checkpoint-every": [0, 30],
        "--stabiliser": [str(ROOT / "weights" / "stabiliser.npz")], "--quiet": [None], "--learn-after": [0, 2.5],
        "--base": ["none", "pid_ff"], "--residual-scale": [0.1, 0.25], "--memory": ["latent", "frames", "off"],
    }
    bad = {
        "--agent": ["critic"], "--sea": ["stormy"], "--envs": [0, -3, "1e3", 193, "many"],
        "--steps": [0, "-5", "1.5"], "--seed": [-1, MAX_SEED + 1, "x"],
        "--out": [str(f["file"]), str(f["file"] / "below")],
        "--resume": [str(root / "missing"), str(f["file"]), str(root)],
        "--max-minutes": [0, -1, "nan", "inf"], "--sensors": ["perfect"], "--checkpoint-every": [-1, "nan", "soon"],
        "--stabiliser": [str(f["torn"]), str(root / "none.npz")], "--frobnicate": ["1"],
        "--learn-after": [-1, "nan", "inf", "soon"], "--base": ["feedforward", "sac"],
        "--residual-scale": [0, -0.1, 1.5, "nan"], "--memory": ["on", ""],
    }
    return good, bad


def _train_refusal(flags: dict[str, object], run: str) -> str | None:
    """Why these good values make a bad combination on a CPU, or None where they make a run."""
    agent, resume = flags.get("--agent"), flags.get("--resume")
    recorded = {"--sea": "rough", "--envs": 2, "--steps": 600, "--seed": 0, "--sensors": "as-built",
                "--learn-after": 0, "--base": "none"}  # the fixture's run predates --learn-after: it learned from every step
    if resume and any(flags.get(k, v) != v for k, v in recorded.items()):
        return "a flag differs from the resumed run's"
    if resume and "--residual-scale" in flags:
        return "--residual-scale on resuming a run without a base"
    if resume and (agent in ("lander", "all") or "--stabiliser" in flags or "--memory" in flags):
        return "the resumed run is a stabiliser's"
    if resume and "--out" in flags and flags["--out"] != resume:
        return "--out elsewhere than --resume"
    if not resume and flags.get("--out") == run:
        return "--out holds a run"
    if "--stabiliser" in flags and agent != "lander":
        return "--stabiliser without --agent lander"
    if "--memory" in flags and agent == "stabiliser":
        return "--memory with --agent stabiliser (the lander's)"
    if "--sensors" in flags and agent == "lander":
        return "--sensors with --agent lander (the lander's sim is as-built)"
    if "--learn-after" in flags and agent == "lander":
        return "--learn-after with --agent lander (the stabiliser's)"
    if "--base" in flags and agent == "lander":
        return "--base with --agent lander (the stabiliser's)"
    if "--residual-scale" in flags and (agent == "lander" or flags.get("--base", "none") == "none"):
        return "--residual-scale without a base (or with --agent lander)"
    if not resume and agent in (None, "all", "lander") and flags.get("--envs", 0) > 32:
        return "more envs than the lander's on a CPU (32)"
    if not resume and flags.get("--steps", 600) < flags.get("--envs", 16 if agent == "lander" else 32):
        return "fewer steps than envs"
    return None


def test_train_notes_a_stabiliser_run_too_short_to_learn(train_main) -> None:
    note = sys.modules["train"]._learning_note
    run = {"agent": "stabiliser", "envs": 32, "steps": 40_000, "learn_after": 40.0}  # 1250 steps an env: 25 s
    assert "learn nothing" in note(run) and "25 s" in note(run)
    assert note(run | {"steps": 96_000}) is None  # the CPU default: 60 s an env
    assert note(run | {"learn_after": 20.0}) is None and note(run | {"agent": "lander"}) is None


@MANY
@given(data=st.data())
def test_train_refuses_every_bad_combination_in_one_line_and_writes_nothing(
    data, train_main, folders, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    def run(*args):
        raise Reached()

    monkeypatch.setattr(sys.modules["train"], "_train", run)
    monkeypatch.syspath_prepend(str(ROOT))  # train.py imports eval.py's policy check when it checks --stabiliser
    flags, bad = data.draw(_flags(*_train_pools(folders)))
    before = _snapshot(folders["root"])
    outcome = _outcome("train.py", train_main, _argv(flags), capsys)
    why = f"a bad {bad}" if bad else _train_refusal(dict(flags), str(folders["run"]))
    assert outcome == ("reached" if why is None else "refused"), (flags, why)
    assert _snapshot(folders["root"]) == before, flags


# ---------------------------------------------------------------- eval.py


@pytest.fixture(scope="module")
def eval_cli(load_script) -> types.ModuleType:
    return load_script("eval.py", "eval_fuzz")


def _eval_pools(f: dict[str, Path]) -> tuple[dict[str, list], dict[str, list]]:
    """(good values, bad values) of eval.py's flags."""
    root, run = f["root"], f["run"]
    good = {
        "--controller": ["locked", "pid", "sac"], "--weights": [str(ROOT / "weights" / "stabiliser.npz")],
        "--trials": ["paper", 1, 3], "--json": [str(run / "eval.json")], "--seed": [0, 5], "--warmup": [0, 2.5],
        "--duration": [1], "--mission": ["on", "off"], "--lander": ["scripted", "classical"],
        "--degrade": ["none", "visual"], "--directions": [(0, 90), (-45, 45)], "--sensors": ["as-built", "ideal"],
        "--fault": ["none", "imu-frozen", "gps-dropout"], "--rerun": [str(run / "trial.rrd")], "--rerun-spawn": [None],
        "--trial": [1, 2], "--quiet": [None],
    }
    bad = {
        "--controller": ["lqr"], "--weights": [str(f["torn"]), str(root / "none.npz")],
        "--trials": [0, -2, "ten", 10**7],
        "--json": [str(root / "missing" / "e.json"), str(run), str(f["file"] / "e.json")],
        "--seed": [-1, MAX_SEED, "s"], "--warmup": [-1, "nan", "inf"], "--duration": [0, "-1", "nan"],
        "--mission": ["maybe"], "--lander": [str(root / "none.npz"), str(f["file"])], "--degrade": ["smoke"],
        "--directions": [(90, 10), (0, 400), (0, "nan"), (0,)], "--sensors": ["perfect"], "--fault": ["stuck"],
        "--rerun": [str(run / "trial.txt"), str(root / "missing" / "t.rrd")], "--trial": [0, "first"],
    }
    return good, bad


def _eval_refusal(flags: dict[str, object]) -> str | None:
    """Why these good values make a bad combination, or None where they make a run."""
    mission, trials = flags.get("--mission", "on") == "on", flags.get("--trials", "paper")
    recording = "--rerun" in flags or "--rerun-spawn" in flags
    if "--controller" not in flags:
        return "no --controller"
    if "--weights" in flags and flags["--controller"] != "sac":
        return "--weights with a baseline"
    if "--directions" in flags and trials == "paper":
        return "--directions with the paper's trials"
    if mission and "--duration" in flags:
        return "a stabiliser-only flag with the mission"
    if not mission and ("--lander" in flags or "--degrade" in flags):
        return "a mission flag with --mission off"
    if "--trial" in flags and not recording:
        return "--trial without a recording"
    return None


@MANY
@given(data=st.data())
def test_eval_refuses_every_bad_combination_in_one_line_and_writes_nothing(
    data, eval_cli, folders, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    def first_look(name: str):  # the run begins with its first look at the trials module
        raise AttributeError(name) if name.startswith("__") else Reached()

    trials = types.ModuleType("nest_mjx.evaluation.trials")
    trials.__getattr__ = first_look
    monkeypatch.setitem(sys.modules, "nest_mjx.evaluation.trials", trials)
    monkeypatch.setattr(nest_mjx.evaluation, "trials", trials, raising=False)
    monkeypatch.setattr(eval_cli, "git_commit", lambda: (None, None))
    flags, bad = data.draw(_flags(*_eval_pools(folders), required="--controller"))
    before = _snapshot(folders["root"])
    outcome = _outcome("eval.py", eval_cli.main, _argv(flags), capsys)
    why = f"a bad {bad}" if bad else _eval_refusal(dict(flags))
    assert outcome == ("reached" if why is None else "refused"), (flags, why)
    assert _snapshot(folders["root"]) == before, flags


# ---------------------------------------------------------------- the waves API

KEY = jax.random.PRNGKey(0)
GRID = WaveGrid(n=8)


def _refused(call, *args, **kwargs) -> BaseException:
    """The TypeError or ValueError that call raises, after asserting that its message is one line."""
    with pytest.raises((TypeError, ValueError)) as err:
        call(*args, **kwargs)
    assert str(err.value) and "\n" not in str(err.value), str(err.value)
    return err.value


numbers = st.floats(allow_nan=True, allow_infinity=True, width=32)
not_numbers = st.sampled_from([None, "abc", [1.0, None], {"u": 4.0}, object()])


@FEW
@given(u=st.one_of(numbers, not_numbers), direction=st.one_of(numbers, not_numbers), oc=st.one_of(numbers, not_numbers))
def test_sea_state_parameters_are_accepted_in_range_else_refused_by_name(u, direction, oc) -> None:
    lo, hi = OMEGA_C_RANGE
    given = {"wind_speed": (u, lambda x: 0 <= x <= MAX_WIND_SPEED), "wind_direction_deg": (direction, math.isfinite),
             "omega_c": (oc, lambda x: lo - 1e-6 <= x <= hi + 1e-6)}
    if oc is None:  # the default: the fetch-limited sea of the wind
        del given["omega_c"]
    not_real = [name for name, (x, _) in given.items() if not isinstance(x, float)]
    out_of_range = [name for name, (x, ok) in given.items() if name not in not_real and not (math.isfinite(x) and ok(x))]
    if not not_real and not out_of_range:
        sea = make_sea_states(u, direction, KEY, oc)
        assert sea.wind_speed.shape == (1,) and bool(np.isfinite(make_spectrum(GRID, sea).tile).all())
        return
    err = _refused(make_sea_states, u, direction, KEY, oc)
    assert isinstance(err, TypeError) == bool(not_real), (u, direction, oc, repr(err))
    # Named as validate_sea_state names it (wind_direction: in radians by then) or as make_sea_states' argument.
    assert (not_real or out_of_range)[0].removesuffix("_deg") in str(err), (u, direction, oc, str(err))


@FEW
@given(name=st.one_of(st.text(max_size=8), st.sampled_from(["calm", "rough", "Calm", None, ["calm"], 3])),
       direction=st.one_of(st.floats(-720, 720), st.lists(st.floats(0, 90), max_size=3), not_numbers))
def test_preset_takes_a_named_sea_and_directions_else_refuses_them(name, direction) -> None:
    numbers_given = isinstance(direction, float) or (isinstance(direction, list) and all(
        isinstance(x, float) for x in direction))
    if not isinstance(name, str) or name not in ("calm", "moderate", "rough"):
        assert "sea state" in str(_refused(preset, name, direction, KEY))
    elif not numbers_given:
        assert "wind_direction_deg" in str(_refused(preset, name, direction, KEY))
    elif direction == []:
        assert "at least one" in str(_refused(preset, name, direction, KEY))
    else:
        assert preset(name, direction, KEY).wind_speed.shape == (max(1, np.size(direction)),)


@pytest.mark.parametrize("key", [0, np.zeros(3, np.uint32), "seed", jax.random.split(KEY, 2)])
def test_a_bad_key_is_named(key) -> None:
    assert "PRNG key" in str(_refused(make_sea_states, 4.0, 0.0, key))


@pytest.mark.parametrize("wind, direction, oc, named", [
    ([4.0, 5.0], [0.0, 1.0, 2.0], None, "do not broadcast"),
    (np.full((2, 2), 4.0), 0.0, None, "one batch axis"),
    (4.0 + 1j, 0.0, None, "wind_speed"),
])  # fmt: skip
def test_batches_that_do_not_fit_are_named(wind, direction, oc, named) -> None:
    assert named in str(_refused(make_sea_states, wind, direction, KEY, oc))


@pytest.mark.parametrize("sea, grid, named", [
    ((4.0, 0.0, 1.0, KEY), GRID, "waves.SeaState"),
    (SeaState(np.array([4.0]), np.array([0.0]), np.array(["x"]), KEY[None]), GRID, "omega_c"),
    (None, None, "waves.WaveGrid"),
])  # fmt: skip
def test_make_spectrum_names_what_it_was_given(sea, grid, named) -> None:
    assert named in str(_refused(make_spectrum, grid, sea))


@FEW
@given(field=st.sampled_from(["n", "peak_wavelengths", "repeat_period_s", "choppiness", "spreading_s", "fetch_m",
                              "spectrum"]),
       value=st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, True, None, "64", 8.5, 0, -1]), numbers))
def test_a_wave_grid_of_bad_fields_is_refused_by_name(field, value) -> None:
    try:
        WaveGrid(**{field: value})
    except (TypeError, ValueError) as err:
        assert str(err).startswith(f"{field} ") and "\n" not in str(err), str(err)
        return
    assert isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value), (field, value)


# ---------------------------------------------------------------- the numpy policy


@pytest.fixture(scope="module")
def policy() -> Policy:
    return Policy.load(str(ROOT / "weights" / "stabiliser.npz"))


@pytest.mark.parametrize("path", [3, None, ["weights/stabiliser.npz"]])  # 3: opened, it would read fd 3
def test_policy_load_refuses_what_is_no_path(path) -> None:
    assert "path must be a str, bytes or os.PathLike" in str(_refused(Policy.load, path))


@FEW
@given(shape=st.lists(st.integers(0, 11), max_size=3),
       fill=st.sampled_from([0.0, 1.5, math.nan, math.inf, -math.inf]), at=st.integers(0, 10**6))
def test_observations_of_a_wrong_shape_or_not_finite_are_refused(policy, shape, fill, at) -> None:
    obs = np.zeros(shape, np.float32)
    if obs.size:
        obs.flat[at % obs.size] = fill
    if tuple(shape[-1:]) != (policy.obs_dim,):
        assert "shape" in str(_refused(policy, obs))
    elif not np.all(np.isfinite(obs)):
        assert "non-finite" in str(_refused(policy, obs))
    else:
        action = policy(obs)
        assert action.shape == (*shape[:-1], policy.action_dim) and np.all(np.isfinite(action))


@pytest.mark.parametrize("obs, named", [(np.array(["0"] * 10), "real numbers"), ([[0.0] * 10, [0.0] * 9], "array"),
                                        (np.zeros(10, complex), "real numbers")])
def test_observations_that_are_no_numbers_are_refused(policy, obs, named) -> None:
    assert named in str(_refused(policy, obs))


# ---------------------------------------------------------------- the numpy lander and the sea-state sampler


@pytest.fixture(scope="module")
def lander():
    from agents.lander_inference import LanderPolicy, LanderSpec, weight_shapes

    rng = np.random.default_rng(0)
    weights = {k: rng.normal(0.0, 0.3, shape).astype(np.float32)
               for k, shape in weight_shapes(LanderSpec(), 8, 8, 1, 4).items()}
    return LanderPolicy.from_parts(LanderSpec(), weights | {"nav_mean": np.zeros(13, np.float32),
                                                            "nav_std": np.ones(13, np.float32)})


LANDER_OBS = {"rgb": (64, 64, 3), "thermal": (32, 32), "lidar": (16, 64), "mask": (3,), "nav": (13,)}
BREAKS = ("none", "missing", "longer", "batch", "nan", "inf", "text")


@FEW
@given(key=st.sampled_from(sorted(LANDER_OBS)), how=st.sampled_from(BREAKS), batch=st.sampled_from([(), (2,)]),
       at=st.integers(0, 10**6))
def test_lander_observations_that_do_not_fit_are_refused_by_entry(lander, key, how, batch, at) -> None:
    obs = {k: np.full(batch + shape, 0.5, np.float32) for k, shape in LANDER_OBS.items()}
    if how == "missing":
        del obs[key]
    elif how == "longer":
        obs[key] = np.zeros(batch + LANDER_OBS[key][:-1] + (LANDER_OBS[key][-1] + 1,), np.float32)
    elif how == "batch":
        obs[key] = np.zeros((3,) + LANDER_OBS[key], np.float32)
    elif how == "text":
        obs[key] = obs[key].astype(str)
    elif how in ("nan", "inf"):
        obs[key].flat[at % obs[key].size] = math.nan if how == "nan" else -math.inf
    if how == "none":
        actions = lander.act(obs)
        assert actions.shape == batch and np.all((0 <= actions) & (actions < lander.action_count))
        return
    err = _refused(lander.act, obs)
    assert f"'{key}'" in str(err) or (how == "batch" and "batch shape" in str(err)), (key, how, str(err))


@pytest.mark.parametrize("args, named", [
    ((0,), "batch"), ((2.5,), "batch"), ((True,), "batch"), ((2, (1.0, 50.0)), "wind_range"),
    ((2, (4.0, 3.0)), "wind_range"), ((2, (1.0, 5.0), (0.0, math.nan)), "direction_range_deg"),
    ((2, (1.0, 5.0), (90.0, 0.0)), "direction_range_deg"), ((2, (1.0, 5.0), (0.0, 90.0), (0.0, 1e5)), "fetch_range_m"),
])  # fmt: skip
def test_the_sea_state_sampler_names_a_bad_range(args, named) -> None:
    from waves import sample_sea_states

    assert named in str(_refused(sample_sea_states, KEY, *args))
    assert sample_sea_states(KEY, 2, (1.0, 5.0), (-90.0, 90.0)).wind_speed.shape == (2,)
