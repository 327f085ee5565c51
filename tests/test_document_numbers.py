"""Numbers that cannot drift: what README.md, BENCHMARKS.md, docs/ and the docstrings quote of what the code computes.

Each quoted number is parsed out of the text and compared at the precision it is printed with:
  * cheap ones are recomputed here (`bench/sea_facts.py`: the tile table, Hs and peak period per preset, the
    hull's hydrostatics and dry natural periods; `bench/hull_reference.py`'s strip/Haskind reference);
  * expensive ones (the calibration's deck tilts, the simulator's free decay) are checked against the committed
    record the named script wrote, and the record against the code: its `config_fingerprint` must be the
    fingerprint of the current settings, so changing the hull, the damping, the waves or the warm-up without
    re-running the script fails here.
"""

from __future__ import annotations

import functools
import csv
import gzip
import json
import math
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import calibrate_deck  # noqa: E402
import hull_reference  # noqa: E402
import sea_facts  # noqa: E402

from nest_mjx.control.stabilisers import tuned_gains_record  # noqa: E402
from nest_mjx.sensors.settling import WARMUP_S  # noqa: E402
from nest_mjx.uav.task import LandingTask  # noqa: E402

CALIBRATION = ROOT / "bench" / "results" / "calibration" / "deck.json"
HULL_RECORD = ROOT / "bench" / "results" / "hull-reference" / "cpu.json"
NUMBER = r"([-+]?\d+(?:\.\d+)?)"
COUNT = r"(\d{1,3}(?:,\d{3})+|\d+)"  # a whole number, thousands with commas
PRESETS = ("calm", "moderate", "rough")


def _text(relative: str) -> str:
    """The file with its whitespace (and a docstring's indentation) collapsed to single spaces."""
    return re.sub(r"\s+", " ", (ROOT / relative).read_text(encoding="utf-8"))


def _quoted(relative: str, pattern: str) -> list[str]:
    """The numbers the one match of `pattern` (NUMBER groups, whitespace-collapsed text) captures."""
    matches = re.findall(pattern, _text(relative))
    assert len(matches) == 1, f"{relative}: expected one match of {pattern!r}, found {len(matches)}"
    found = matches[0]
    return list(found) if isinstance(found, tuple) else [found]


def _agrees(printed: str, value: float) -> bool:
    """`printed` is `value` rounded to the decimals it shows."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(float(printed) - value) <= 0.5 * 10.0**-decimals + 1e-9


def _check(relative: str, pattern: str, values: list[float]) -> None:
    printed = [p.replace(",", "") for p in _quoted(relative, pattern)]
    assert len(printed) == len(values)
    bad = [(p, round(v, 4)) for p, v in zip(printed, values) if not _agrees(p, v)]
    assert not bad, f"{relative}: printed vs computed {bad} (pattern {pattern!r})"


@pytest.fixture(scope="module")
def seas() -> dict:
    return sea_facts.sea_facts()


@pytest.fixture(scope="module")
def hull() -> dict:
    return sea_facts.hull_facts()


@pytest.fixture(scope="module")
def calibration() -> dict:
    return json.loads(CALIBRATION.read_text())


@pytest.fixture(scope="module")
def hull_record() -> dict:
    return json.loads(HULL_RECORD.read_text())


# ---------------------------------------------------------------------------------------------- the seas

def test_readme_tile_table_is_what_sea_facts_prints(seas, hull) -> None:
    table = sea_facts.format_tables(seas, hull).split("\n\n")[0].splitlines()
    readme = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    for line in table:
        assert "  " + line in readme, f"README.md lacks the row `python bench/sea_facts.py` prints: {line}"


def test_fully_developed_seas_and_fetch_law_in_readme(seas) -> None:
    full, fetch = seas["fully_developed"], seas["fetch_limited"]
    _check("README.md", rf"fully developed seas of the same winds: Hs {NUMBER} / {NUMBER} / {NUMBER} m, "
           rf"Tp {NUMBER} / {NUMBER} / {NUMBER} s",
           [full[p]["hs_spectrum_m"] for p in PRESETS] + [full[p]["peak_period_s"] for p in PRESETS])
    _check("README.md", rf"over 100 km of open water \(`waves.sea_state.FETCH_M`\): {NUMBER} / {NUMBER} / {NUMBER} for",
           [fetch[p]["omega_c"] for p in PRESETS])
    _check("README.md", rf"rough sea's Hs from {NUMBER} to {NUMBER} m",
           [full["rough"]["hs_spectrum_m"], fetch["rough"]["hs_spectrum_m"]])


def test_docstrings_quote_the_presets(seas) -> None:
    fetch = seas["fetch_limited"]
    _check("waves/field.py", rf"rough {NUMBER} m tile, {NUMBER} m cells; moderate {NUMBER} m, {NUMBER} m; "
           rf"calm {NUMBER} m, {NUMBER} m",
           [fetch[p][k] for p in ("rough", "moderate", "calm") for k in ("tile_m", "cell_m")])
    _check("waves/sea_state.py", rf"a coastal sea: calm {NUMBER}, moderate {NUMBER}, rough {NUMBER}\)",
           [fetch[p]["omega_c"] for p in PRESETS])
    _check("waves/spectra.py", rf"A 6 m/s wind over 100 km of water gives {NUMBER}, a 2 m/s wind {NUMBER}\.",
           [fetch["rough"]["omega_c"], fetch["calm"]["omega_c"]])
    _check("nest_mjx/vessel/hydrostatics.py", rf"below the presets' peak periods, {NUMBER}-{NUMBER} s",
           [fetch["calm"]["peak_period_s"], fetch["rough"]["peak_period_s"]])


def test_benchmarks_sampling_table_names_the_presets_tiles(seas) -> None:
    fetch = seas["fetch_limited"]
    for p in PRESETS:
        _check("BENCHMARKS.md", rf"\| {p} \({NUMBER} m, {NUMBER} m\) \|", [fetch[p]["tile_m"], fetch[p]["cell_m"]])


# ---------------------------------------------------------------------------------------------- the hull

def test_readme_hull_hydrostatics_and_periods(seas, hull) -> None:
    fetch = seas["fetch_limited"]
    _check("README.md", rf"draft {NUMBER} m, GM_T {NUMBER} m, GM_L {NUMBER} m; natural periods without added "
           rf"mass: heave {NUMBER} s, roll {NUMBER} s, pitch {NUMBER} s",
           [hull[k] for k in ("draft_m", "gm_t_m", "gm_l_m", "heave_period_s", "roll_period_s", "pitch_period_s")])
    _check("README.md", rf"below the presets' peak periods \(calm {NUMBER} s, moderate {NUMBER} s, rough {NUMBER} s\)",
           [fetch[p]["peak_period_s"] for p in PRESETS])


def test_damping_docstring_quotes_the_hull(hull) -> None:
    _check("nest_mjx/vessel/hydrostatics.py", rf"A_wp {NUMBER} m\^2, draft {NUMBER} m, GM_T {NUMBER} m, GM_L {NUMBER} m",
           [hull[k] for k in ("waterplane_area_m2", "draft_m", "gm_t_m", "gm_l_m")])


# ---------------------------------------------------------------------------------------------- calibration

def test_calibration_record_is_of_the_current_settings(calibration) -> None:
    assert calibration["config_fingerprint"] == calibrate_deck.config_fingerprint(), (
        "the settings changed since bench/results/calibration/deck.json was written: "
        "rerun `python bench/calibrate_deck.py --record bench/results/calibration/deck.json` and update the text")
    trials = calibration["paper_trials"]
    assert trials["warmup_s"] == calibrate_deck.WARMUP_S and trials["seeds"] == list(range(15))
    assert set(calibration["scale_sweep"]["deck_tilt_deg"]) == {f"{s:g}" for s in calibrate_deck.RECORD_SCALES}
    assert set(calibration["scale_sweep"]["what_ifs_deck_tilt_deg"]) == set(calibrate_deck.RECORD_WHAT_IFS)


def test_the_texts_name_the_records_commits(calibration, hull_record) -> None:
    assert _quoted("README.md", r"measured on the CPU, code at commit `([0-9a-f]{7})`\): mean deck tilt") == [
        calibration["commit"][:7]]
    assert _quoted("README.md", r"`python bench/hull_reference.py`, CPU, commit `([0-9a-f]{7})`") == [
        hull_record["commit"][:7]]
    assert _quoted("BENCHMARKS.md", r"code at commit `([0-9a-f]{7})`, `python bench/hull_reference.py`") == [
        hull_record["commit"][:7]]


def test_readme_hull_geometry_is_the_hull(hull) -> None:
    from nest_mjx.vessel.hull import HullParams

    p = HullParams()
    _check("README.md", rf"a {NUMBER} m x {NUMBER} m twin-hull catamaran, {NUMBER} kg in all, demihulls {NUMBER} m "
           rf"wide on {NUMBER} m centres, multi-chine sections \({NUMBER} triangles\)",
           [p.length, p.beam_overall, p.mass, p.hull_beam, p.hull_spacing, hull["triangles"]])


def test_readme_calibration_is_the_record(calibration) -> None:
    trials = calibration["paper_trials"]
    _check("README.md", rf"mean deck tilt {NUMBER} / {NUMBER} / {NUMBER} deg for calm / moderate / rough against "
           rf"the paper's {NUMBER} / {NUMBER} / {NUMBER}, i\.e\. {NUMBER} % / {NUMBER} % / {NUMBER} %",
           [trials["deck_tilt_deg"][p] for p in PRESETS] + [calibration["paper"][p] for p in PRESETS]
           + [trials["relative_to_paper_pct"][p] for p in PRESETS])
    sweep = calibration["scale_sweep"]["deck_tilt_deg"]
    what_if = calibration["scale_sweep"]["what_ifs_deck_tilt_deg"]
    _check("README.md", rf"a 2 m hull \(scale 0\.4\) tilts {NUMBER} / {NUMBER} / {NUMBER} deg, a 4 m one {NUMBER} / "
           rf"{NUMBER} / {NUMBER}, the 5 m one {NUMBER} / {NUMBER} / {NUMBER} and a 6 m one {NUMBER} / {NUMBER} / "
           rf"{NUMBER}",
           [sweep[s][p] for s in ("0.4", "0.8", "1", "1.2") for p in PRESETS])
    _check("README.md", rf"without it the 2 m hull's deck tilts {NUMBER} / {NUMBER} / {NUMBER} deg and the 5 m "
           rf"hull's {NUMBER} / {NUMBER} / {NUMBER}",
           [what_if["2 m hull, no pressure decay"][p] for p in PRESETS]
           + [what_if["5 m hull, no pressure decay"][p] for p in PRESETS])
    _check("README.md", rf"Fully developed seas \(Omega_c = 0\.84\) leave the 5 m hull at {NUMBER} / {NUMBER} / "
           rf"{NUMBER} deg",
           [what_if["5 m hull, fully developed seas"][p] for p in PRESETS])


def test_sea_state_docstring_quotes_the_fully_developed_what_if(calibration) -> None:
    what_if = calibration["scale_sweep"]["what_ifs_deck_tilt_deg"]["5 m hull, fully developed seas"]
    _check("waves/sea_state.py", rf"5 m hull tilts {NUMBER} deg in rough seas against the paper's {NUMBER}",
           [what_if["rough"], calibration["paper"]["rough"]])


def test_hull_docstring_quotes_the_sweep(calibration, seas) -> None:
    sweep = calibration["scale_sweep"]["deck_tilt_deg"]
    _check("nest_mjx/vessel/hull.py", rf"the calm sea's {NUMBER} m waves", [seas["fetch_limited"]["calm"]["peak_wavelength_m"]])
    _check("nest_mjx/vessel/hull.py", rf"a 2 m hull's locked deck tilts {NUMBER} deg in calm seas against the "
           rf"paper's {NUMBER}, a 6 m one's {NUMBER} deg",
           [sweep["0.4"]["calm"], calibration["paper"]["calm"], sweep["1.2"]["calm"]])


# ---------------------------------------------------------------------------------------------- hull reference

def test_hull_reference_record_is_the_codes(hull_record) -> None:
    assert hull_record["config_fingerprint"] == calibrate_deck.config_fingerprint(), (
        "the settings changed since bench/results/hull-reference/cpu.json was written: rerun "
        "`python bench/hull_reference.py` and update docs/hull_reference.md")
    reference = hull_reference.reference()  # the strips and the Haskind integral are cheap: recomputed
    for mode in ("heave", "roll"):
        for key, value in reference[mode].items():
            assert hull_record["reference"][mode][key] == pytest.approx(value, rel=1e-6), (mode, key)


def test_hull_reference_doc_is_the_record(hull_record) -> None:
    doc = (ROOT / "docs" / "hull_reference.md").read_text(encoding="utf-8").splitlines()
    for line in hull_reference.format_tables(hull_record).splitlines():
        assert line in doc, f"docs/hull_reference.md lacks the row `bench/hull_reference.py --tables` prints: {line}"
    ref = hull_record["reference"]
    _check("docs/hull_reference.md", rf"k B / 2 = {NUMBER} in heave and {NUMBER} in roll",
           [ref["heave"]["k_beam_half"], ref["roll"]["k_beam_half"]])
    assert hull_record["commit"][:7] in _quoted("docs/hull_reference.md", r"code at commit `([0-9a-f]{7})`")


def test_readme_and_docstrings_quote_the_hull_gap(hull_record) -> None:
    gap, ref, sim = hull_record["gap"], hull_record["reference"], hull_record["simulator"]["as_built"]
    rao = hull_record["beam_sea_rao"]
    for relative in ("README.md", "BENCHMARKS.md"):
        _check(relative, rf"added mass {NUMBER} x the hull's own mass in heave, {NUMBER} x its inertia in roll",
               [ref["heave"]["added_ratio"], ref["roll"]["added_ratio"]])
        _check(relative, rf"radiation damping of {NUMBER} % and {NUMBER} % of critical against the simulator's "
               rf"{NUMBER} % and {NUMBER} %",
               [100.0 * ref["heave"]["damping_ratio"], 100.0 * ref["roll"]["damping_ratio"],
                100.0 * sim["heave"]["damping_ratio"], 100.0 * sim["roll"]["damping_ratio"]])
        _check(relative, rf"the simulator's heave is {NUMBER} / {NUMBER} / {NUMBER} x and its roll {NUMBER} / "
               rf"{NUMBER} / {NUMBER} x the reference's",
               [rao[p]["heave_ratio"] for p in PRESETS] + [rao[p]["roll_ratio"] for p in PRESETS])
    _check("nest_mjx/vessel/hydrostatics.py", rf"shorter than a tank test would give: by {NUMBER} % in heave and "
           rf"{NUMBER} % in roll", [-gap["heave"]["period_pct"], -gap["roll"]["period_pct"]])
    for relative in ("README.md", "BENCHMARKS.md"):
        _check(relative, rf"heave and roll periods of {NUMBER} s and {NUMBER} s against the simulator's {NUMBER} s and "
               rf"{NUMBER} s \({NUMBER} % and {NUMBER} % short\)",
               [ref["heave"]["period_s"], ref["roll"]["period_s"], hull_record["simulator"]["as_built"]["heave"]["period_s"],
                hull_record["simulator"]["as_built"]["roll"]["period_s"], -gap["heave"]["period_pct"],
                -gap["roll"]["period_pct"]])


MISSION_RECORDS = ROOT / "bench" / "results" / "cpu-mission-paper"
#: (deck, lander) -> the row's label in BENCHMARKS.md's mission tables (record `{deck}_{lander}.json`).
MISSION_ROWS = {("sac", "classical"): "classical (thermal marker + LiDAR)",
                ("sac", "scripted"): "scripted (ground truth, the reference)",
                ("sac", "learned"): 'sac deck, learned (shipped, "Training the lander")',
                **{(deck, lander): f"{deck} deck, {lander}" for deck in ("locked", "pid", "feedforward", "pid_ff")
                   for lander in ("classical", "scripted", "learned")}}
#: the record of a row that lies elsewhere (the shipped lander's own evaluation)
MISSION_ROW_RECORDS = {("sac", "learned"): ROOT / "bench" / "results" / "h200-lander-offset-11min" / "paper_learned.json"}


def _mission_record(deck: str, lander: str) -> dict:
    """The paper-trial `eval.py --json` record of a lander on a deck (the mission tables' rows)."""
    return json.loads(MISSION_ROW_RECORDS.get((deck, lander), MISSION_RECORDS / f"{deck}_{lander}.json").read_text())
README_LANDED = {"classical": r"the classical lander lands {} of the 5", "scripted": r"the scripted reference {},"}
#: the references with the guidance's switch at 0.1 (session 22, CPU): their rows of the same table, and README's counts
SWITCH01_PAPER = ROOT / "bench" / "results" / "cpu-mission-paper-switch01"


@pytest.mark.parametrize("deck, lander", sorted(MISSION_ROWS))
def test_the_mission_table_is_its_record(deck: str, lander: str) -> None:
    """BENCHMARKS.md's whole-mission row of a reference lander on a deck (landed, center distance, time and Nest
    tilt, calm / moderate / rough) and, on the SAC deck, README's landed counts are the summary of the `eval.py --json`
    record beside them."""
    record = _mission_record(deck, lander)
    assert (record["run"]["controller"], record["run"]["lander"]) == (deck, lander)
    seas = record["summary"]["sea_states"]
    triple = r" / ".join([NUMBER] * 3)
    pattern = (rf"\| {re.escape(MISSION_ROWS[deck, lander])} \| {triple} of 5 \| [^|]+ \| {triple} \| {triple} \| "
               rf"{triple} \|")
    landed = [seas[s]["success"]["landed"] for s in PRESETS]
    values = [seas[s][key]["mean"] for key in ("center_distance_m", "time_s", "mean_nest_tilt_deg") for s in PRESETS]
    _check("BENCHMARKS.md", pattern, landed + values)


@pytest.mark.parametrize("lander", sorted(README_LANDED))
def test_the_mission_rows_with_the_switch_at_01_are_their_records(lander: str) -> None:
    """The 0.1-switch rows of the whole-mission table (as above) and README's landed counts of the references."""
    record = json.loads((SWITCH01_PAPER / f"sac_{lander}.json").read_text())
    assert (record["run"]["controller"], record["run"]["lander"]) == ("sac", lander)
    _switch01_row_is_its_record(record, f"{lander} with the switch at 0.1")
    landed = [record["summary"]["sea_states"][s]["success"]["landed"] for s in PRESETS]
    _check("README.md", README_LANDED[lander].format(r" / ".join([NUMBER] * 3)), landed)


def _switch01_row_is_its_record(record: dict, label: str) -> None:
    """A whole-mission row `| label | landed of 5 | ... |` (center distance, time, Nest tilt) is its record's."""
    seas = record["summary"]["sea_states"]
    triple = r" / ".join([NUMBER] * 3)
    pattern = rf"\| {re.escape(label)} \| {triple} of 5 \| [^|]+ \| {triple} \| {triple} \| {triple} \|"
    values = [seas[s][key]["mean"] for key in ("center_distance_m", "time_s", "mean_nest_tilt_deg") for s in PRESETS]
    _check("BENCHMARKS.md", pattern, [seas[s]["success"]["landed"] for s in PRESETS] + values)


@pytest.mark.parametrize("deck", ["locked", "pid", "feedforward", "pid_ff", "sac"])
def test_the_every_deck_rows_with_the_switch_at_01_are_their_records(deck: str) -> None:
    """The 0.1-switch every-deck table: each reference's row on the deck is its record's."""
    for lander in ("scripted", "classical"):
        record = json.loads((SWITCH01_PAPER / f"{deck}_{lander}.json").read_text())
        assert (record["run"]["controller"], record["run"]["lander"], record["run"]["trials"]) == (deck, lander, "paper")
        _switch01_row_is_its_record(record, f"{deck} deck, {lander} at 0.1")


def test_the_every_deck_counts_with_the_switch_at_01_are_their_records() -> None:
    """The sentence under the 0.1-switch every-deck table: landings of 15 per deck for both references."""
    decks = ("locked", "pid", "feedforward", "pid_ff", "sac")
    landed = {(deck, lander): sum(json.loads((SWITCH01_PAPER / f"{deck}_{lander}.json").read_text())["summary"]
                                  ["sea_states"][s]["success"]["landed"] for s in PRESETS)
              for deck in decks for lander in ("scripted", "classical")}
    assert all(landed[deck, "scripted"] == 15 for deck in decks)  # "15 of 15 on every deck"
    classical = [landed[deck, "classical"] for deck in decks]
    _check("BENCHMARKS.md", rf"The classical lander lands {NUMBER}-{NUMBER} of 15 \(locked {NUMBER}, pid {NUMBER}, "
           rf"feedforward {NUMBER}, pid_ff {NUMBER}, SAC {NUMBER}; with 0.5", [min(classical), max(classical), *classical])


def test_the_learned_landers_count_on_every_deck_is_its_records() -> None:
    """The sentence under the every-deck table: the learned lander's landings of 15 per deck."""
    counts = [sum(_mission_record(deck, "learned")["summary"]["sea_states"][s]["success"]["landed"] for s in PRESETS)
              for deck in ("locked", "pid", "feedforward", "pid_ff", "sac")]
    pattern = (rf"lands {NUMBER}-{NUMBER} of 15 on every deck \(locked {NUMBER}, pid {NUMBER}, feedforward {NUMBER}, "
               rf"pid_ff {NUMBER}, SAC {NUMBER}\), more than the classical")
    _check("BENCHMARKS.md", pattern, [min(counts), max(counts), *counts])


def test_the_extreme_seas_table_is_its_record(load_script) -> None:
    """README's extreme and odd seas table is what `bench/extreme_seas.py` prints of the record beside it."""
    bench = load_script("bench/extreme_seas.py", "extreme_seas_for_the_readme")
    record = json.loads((ROOT / "bench/results/cpu-extreme-seas/extreme_seas.json").read_text())
    readme = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    missing = [line for line in bench.format_table(record).splitlines() if line not in readme]
    assert not missing, f"README.md lacks these rows of bench/extreme_seas.py's table: {missing}"
    assert [(r["condition"], r["controller"]) for r in record["rows"]] == [
        (c.name, controller) for controller in record["run"]["controllers"] for c in bench.CONDITIONS]


def test_the_parser_refuses_a_drifted_number() -> None:
    assert _agrees("0.95", 0.9452) and _agrees("69.7", 69.68) and _agrees("-15", -15.4)
    assert not _agrees("98.0", 69.68) and not _agrees("2.19", 2.42) and not _agrees("0.95", 0.9562)


#: BENCHMARKS.md's Stabiliser II table of the tuned baselines: (trials, controller label) -> the eval.py --json record.
STABILISER_ROWS = {
    **{("1000 per sea state, after the heave fix", label): f"h200-trials1000-heave-fix/trials1000_{c}.json.gz"
       for c, label in (("pid_ff", "pid_ff"), ("pid", "pid"), ("feedforward", "feedforward"),
                        ("sac", "sac, shipped `weights/stabiliser.npz`"))},
    **{("1000 per sea state", c): f"h200-trials1000-tuned/trials1000_{c}.json.gz" for c in ("pid_ff", "pid", "feedforward")},
    ("1000 per sea state", "sac, 3-minute retrain learning from 40 s on (not shipped)"):
        "h100-stabiliser-learnafter-3min/trials1000_sac.json.gz",
    ("1000 per sea state", "sac, 2-minute power-on retrain (not shipped)"): "h200-stabiliser-poweron-2min/trials1000_sac.json.gz",
    ("1000 per sea state", "sac, 3-minute residual on pid_ff (not shipped)"): "h200-stabiliser-residual-3min/trials1000_sac.json.gz",
    **{("1000 per sea state, ideal IMUs", c): f"h200-ideal1000-baselines/ideal1000_{c}.json.gz" for c in ("pid_ff", "pid")},
    ("1000 per sea state, ideal IMUs", "sac, 3-minute retrain learning from 40 s on (not shipped)"):
        "h100-stabiliser-learnafter-3min/ideal1000_sac.json.gz",
    ("1000 per sea state, ideal IMUs", "sac, 3-minute residual on pid_ff (not shipped)"):
        "h200-stabiliser-residual-3min/ideal1000_sac.json.gz",
    ("the paper's 15", "sac, 3-minute residual on pid_ff (not shipped)"): "h200-stabiliser-residual-3min/paper_sac.json",
    **{("the paper's 15", c): f"cpu-paper-trials-tuned/{c}.json" for c in ("pid_ff", "pid", "feedforward")},
    ("the paper's 15", "sac, shipped `weights/stabiliser.npz`"): "cpu-paper-trials-tuned/sac.json",
    ("the paper's 15", "sac, 3-minute retrain learning from 40 s on (not shipped)"): "h100-stabiliser-learnafter-3min/paper_sac.json",
}


@functools.cache
def _eval_record(relative: str) -> dict:
    """An `eval.py --json` record under bench/results/ (gzipped where it ends in .gz)."""
    data = (ROOT / "bench" / "results" / relative).read_bytes()
    return json.loads(gzip.decompress(data) if relative.endswith(".gz") else data)


@pytest.mark.parametrize("trials, label", sorted(STABILISER_ROWS))
def test_the_tuned_baselines_table_is_its_record(trials: str, label: str) -> None:
    """A row of BENCHMARKS.md's table at the tuned gains (Nest tilt, its CI and efficacy per sea state, then the time
    below 1 deg) is the summary of the `eval.py --json` record (gzipped for the 1000 trials), run on the gains the
    tune wrote."""
    record = _eval_record(STABILISER_ROWS[trials, label])
    seas = record["summary"]["sea_states"]
    cells = r" \| ".join([rf"{NUMBER} \+- {NUMBER}, {NUMBER} %"] * 3)
    pattern = rf"\| {re.escape(trials)} \| {re.escape(label)} \| {cells} \| {NUMBER} / {NUMBER} / {NUMBER} % \|"
    values = [x for s in PRESETS for x in (seas[s]["mean_nest_tilt_deg"]["mean"], seas[s]["mean_nest_tilt_deg"]["ci95_half_width"],
                                           seas[s]["efficacy_pct"]["mean"])]
    _check("BENCHMARKS.md", pattern, values + [seas[s]["below_1deg_pct"]["mean"] for s in PRESETS])
    assert record["run"]["trials"] == (1000 if trials.startswith("1000") else "paper") and record["run"]["warmup_s"] == WARMUP_S
    assert record["run"]["sensors"] == ("ideal" if trials.endswith("ideal IMUs") else "as-built")
    tuned_at = tuned_gains_record()["commit"]
    if not record["run"]["commit"].startswith(tuned_at):  # a later CPU record: made on a descendant of the tune
        ancestor = subprocess.run(["git", "merge-base", "--is-ancestor", tuned_at, record["run"]["commit"]], cwd=ROOT,
                                  capture_output=True, timeout=10, check=False)
        assert ancestor.returncode == 0, (record["run"]["commit"], tuned_at, ancestor.stderr)


#: BENCHMARKS.md's rows of the GPU-trained landers on the paper's trials: label -> the eval.py --json record.
LANDER_ROWS = {"learned, H200 8.5 min (not shipped)": "h200-lander-8min/paper_sac.json",
               "learned, H100 13 min with the touchdown term (not shipped)": "h100-lander-touchdown-13min/paper_sac.json",
               "learned, H200 11 min with the offset term (shipped)": "h200-lander-offset-11min/paper_learned.json"}


@pytest.mark.parametrize("label", sorted(LANDER_ROWS))
def test_the_learned_landers_row_is_its_record(label: str) -> None:
    """BENCHMARKS.md's row of a GPU-trained lander on the paper's trials is its `eval.py --json` record."""
    seas = _eval_record(LANDER_ROWS[label])["summary"]["sea_states"]
    triple = r" / ".join([NUMBER] * 3)
    pattern = rf"\| {re.escape(label)} \| {triple} of 5 \| [^|]+ \| {triple} \| {triple} \| {triple} \|"
    values = [seas[s]["success"]["landed"] for s in PRESETS]
    values += [seas[s][key]["mean"] for key in ("center_distance_m", "time_s", "mean_nest_tilt_deg") for s in PRESETS]
    _check("BENCHMARKS.md", pattern, values)


def test_the_heave_fix_comparisons_are_their_records(load_script) -> None:
    """BENCHMARKS.md's paired differences after the heave fix: pid_ff against its record before it, the shipped SAC
    against pid_ff on the same seeds (`bench/paired_trials.py`), and the two controllers' rough quadrants."""
    paired = load_script("bench/paired_trials.py", "paired_trials_for_the_heave_fix")
    records = ROOT / "bench/results"
    new, old = (records / "h200-trials1000-heave-fix/trials1000_pid_ff.json.gz",
                records / "h200-trials1000-tuned/trials1000_pid_ff.json.gz")
    sac = records / "h200-trials1000-heave-fix/trials1000_sac.json.gz"
    cells = r" / ".join([rf"{NUMBER} \+- {NUMBER}"] * 3)
    for label, (a, b) in (("pid_ff's Nest tilt moved by", (new, old)), ("against pid_ff on the same seeds:", (sac, new))):
        rows = paired.paired(paired.load(a), paired.load(b))
        _check("BENCHMARKS.md", rf"{re.escape(label)} \*\*{cells} deg\*\*",
               [x for s in PRESETS for x in (rows[s]["mean_deg"], rows[s]["ci95_deg"])])
    quads = {c: _eval_record(f"h200-trials1000-heave-fix/trials1000_{c}.json.gz")["summary"]["quadrants"]["rough"]
             for c in ("sac", "pid_ff")}
    quad = r" / ".join([NUMBER] * 4)
    _check("BENCHMARKS.md", rf"worse in every rough quadrant \({quad} against {quad} deg\)",
           [q["mean_nest_tilt_deg"]["mean"] for c in ("sac", "pid_ff") for q in quads[c].values()])


def test_readme_quotes_the_tuned_baselines_records() -> None:
    """README's status paragraph: pid_ff's 1000-trial Nest tilts and rough efficacy, and the paper-trial tie."""
    def seas(relative: str) -> dict:
        return _eval_record(relative)["summary"]["sea_states"]

    triple = r" / ".join([NUMBER] * 3)
    best = seas(STABILISER_ROWS["1000 per sea state", "pid_ff"])
    _check("README.md", rf"pid_ff, holds the Nest at {triple} deg in calm / moderate / rough seas \(rough-sea efficacy {NUMBER} %\)",
           [best[s]["mean_nest_tilt_deg"]["mean"] for s in PRESETS] + [best["rough"]["efficacy_pct"]["mean"]])
    sac, pid_ff = seas("cpu-paper-trials-tuned/sac.json"), seas("cpu-paper-trials-tuned/pid_ff.json")
    _check("README.md", rf"tie \({triple} against {triple} deg, on the CPU\)",
           [sac[s]["mean_nest_tilt_deg"]["mean"] for s in PRESETS] + [pid_ff[s]["mean_nest_tilt_deg"]["mean"] for s in PRESETS])


def test_the_cpu_mujoco_peer_table_is_its_record() -> None:
    """BENCHMARKS.md's CPU MuJoCo peer rows (thousands with commas) are `bench/cpu_mujoco_peer.py --ours`'s record."""
    record = json.loads((ROOT / "bench/results/cpu-mujoco-peer/cpu_mujoco_peer.json").read_text())
    for row in record["vs"]["per_batch"]:
        count = r"([0-9,]+)"
        pattern = (rf"\| {row['batch']} \| {count} \({row['batch']}\) \| {count} \| {NUMBER} \| {NUMBER} / {NUMBER} \|")
        printed = [p.replace(",", "") for p in _quoted("BENCHMARKS.md", pattern)]
        values = [row[k] for k in ("peer_physics_steps_per_s", "ours_physics_steps_per_s", "ours_over_peer",
                                   "peer_real_time_factor", "ours_real_time_factor")]
        assert all(_agrees(p, v) for p, v in zip(printed, values)), (printed, values)


@pytest.mark.parametrize("card, folder", [("H100", "h100-landing-bench-sweep"), ("H100", "h100-landing-bench-small"),
                                          ("H200", "h200-landing-bench")])
def test_the_landing_bench_row_is_its_record(card: str, folder: str) -> None:
    """BENCHMARKS.md's `nest_landing` decisions/s row (thousands with commas) is `bench/landing_bench.py`'s record."""
    record = json.loads((ROOT / "bench/results" / folder / "landing_bench.json").read_text())
    assert card in record["device"]
    for row in record["rows"]:
        pattern = (rf"\| {card} \| {row['batch']} \| {NUMBER} \| {NUMBER} \| ([0-9,]+) \| "
                   rf"{NUMBER} % \| {NUMBER} % \| {NUMBER} % \|")
        printed = [p.replace(",", "") for p in _quoted("BENCHMARKS.md", pattern)]
        values = [row["compile_s"], row["step_ms"], row["decisions_per_s"],
                  *(100 * row[f"{part}_share"] for part in ("physics", "render", "rest"))]
        assert all(_agrees(p, v) for p, v in zip(printed, values)), (printed, values)


def _grid_rows_are_the_record(record: dict, row: Callable[[str], str]) -> None:
    """Per value of a bench/guidance_grid.py record: landed of flown, the landed trials' mean centre distance and
    mission time, and the paired count against the shipped value, as the one BENCHMARKS.md row `row(value)` matches
    (its groups in that order) prints them; the shipped value's row says so."""
    base = np.array(record["cells"][f"{record['shipped']:g}"]["outcome"]) == "landed"
    for value, cell in record["cells"].items():
        landed = np.array(cell["outcome"]) == "landed"
        shipped = " \\(shipped then\\)" if float(value) == record["shipped"] else ""
        printed = _quoted("BENCHMARKS.md", row(re.escape(value) + shipped))
        values = [landed.sum(), landed.size, np.mean(np.array(cell["center_distance_m"])[landed]),
                  np.mean(np.array(cell["time_s"])[landed]), np.sum(landed & ~base), np.sum(base & ~landed)]
        assert all(_agrees(p, v) for p, v in zip(printed, values)), (value, printed, values)


def test_the_guidance_grid_table_is_its_record() -> None:
    """BENCHMARKS.md's CPU grid of the scripted lander's FAST_BEYOND, from bench/guidance_grid.py's record."""
    record = json.loads((ROOT / "bench/results/cpu-guidance-grid/guidance_grid.json").read_text())
    assert record["best"] == 0.25 and record["seas"] == ["rough"]
    _grid_rows_are_the_record(record, lambda v: rf"\| {v} \| (\d+)/(\d+) \| {NUMBER} \| {NUMBER} \| (\d+):(\d+) \|")
    classical = json.loads((ROOT / "bench/results/cpu-guidance-grid-classical/guidance_grid.json").read_text())
    assert classical["lander"] == "classical" and classical["controller"] == "pid_ff" and classical["first"] == 32
    _grid_rows_are_the_record(
        classical, lambda v: rf"\| {v} \| (\d+) of (\d+) \| [^|]* \| {NUMBER} \| {NUMBER} \| (\d+):(\d+) \|")
    for value, cell in classical["cells"].items():  # the crashes column
        counts = [cell["outcome"].count(o) for o in ("crashed_touchdown", "crashed_hull", "lost")]
        shipped = " \\(shipped then\\)" if float(value) == classical["shipped"] else ""
        printed = _quoted("BENCHMARKS.md", rf"\| {re.escape(value)}{shipped} \| \d+ of \d+ \| (\d+) / (\d+) / (\d+) \|")
        assert [int(c) for c in printed] == counts and sum(counts) + cell["outcome"].count("landed") == 32, value
    assert classical["best"] == 0.05 and classical["cells"]["0.05"] == classical["cells"]["0.1"]  # "a tie with 0.1"
    landed = {v: np.array(c["outcome"]) == "landed" for v, c in classical["cells"].items()}
    mean_time = {v: np.mean(np.array(classical["cells"][v]["time_s"])[landed[v]]) for v in ("0.1", "0.5")}
    _check("BENCHMARKS.md", r"and land (\d+) more than 0\.5, (\d+) s sooner",
           [landed["0.1"].sum() - landed["0.5"].sum(), mean_time["0.5"] - mean_time["0.1"]])
    sac = json.loads((ROOT / "bench/results/cpu-guidance-grid-sac/guidance_grid.json").read_text())
    landed = {v: np.array(c["outcome"]) == "landed" for v, c in sac["cells"].items()}
    assert sac["controller"] == "sac" and sac["first"] == 32
    _check("BENCHMARKS.md", r"on the SAC deck, the same 32 trials, 0.25 lands (\d+) against 0.5's (\d+) \(paired (\d+) to (\d+);",
           [landed["0.25"].sum(), landed["0.5"].sum(), np.sum(landed["0.25"] & ~landed["0.5"]),
            np.sum(landed["0.5"] & ~landed["0.25"])])


def test_the_warp_backend_figures_are_their_records() -> None:
    """BENCHMARKS.md's H100 table of both MJX backends (bench/sim_bench.py's record), README's two rates, and the
    1000-trial tables' largest difference and run times (bench/backend_table.py's record)."""
    folder = ROOT / "bench/results/h100-warp-backend"
    bench = json.loads((folder / "sim_bench_warp.json").read_text())
    assert bench["settings"]["device"] == "NVIDIA H100 80GB HBM3" and bench["settings"]["hull_triangles"] == 504
    for row in bench["rows"]:
        _check("BENCHMARKS.md", rf"\| {row['backend']} \| {row['batch']} \| \**{NUMBER} M\** \| {NUMBER} \| {NUMBER} \| "
               rf"{NUMBER} \| {NUMBER} \| {NUMBER} \|",
               [row["physics_steps_per_s"] / 1e6, row["control_step_ms"], row["waves_ms_per_control_step"],
                row["wrench_ms_per_control_step"], row["mjx_step_ms_per_control_step"], row["compile_s"]])
    rate = {(r["backend"], r["batch"]): r["physics_steps_per_s"] / 1e6 for r in bench["rows"]}
    row = {(r["backend"], r["batch"]): r for r in bench["rows"]}
    mjx_ratio = [row["jax", b]["mjx_step_ms_per_control_step"] / row["warp", b]["mjx_step_ms_per_control_step"]
                 for b in (4096, 16384)]
    _check("BENCHMARKS.md", rf"Warp's `mjx.step` is {NUMBER}-{NUMBER} x faster", sorted(mjx_ratio))
    wide = row["warp", 16384]
    _check("BENCHMARKS.md", rf"the hull wrench \({NUMBER} ms, {NUMBER} %\) is now the largest part",
           [wide["wrench_ms_per_control_step"], 100 * wide["wrench_ms_per_control_step"] / wide["control_step_ms"]])
    _check("README.md", rf"the simulator runs {NUMBER} M physics steps per second at 16384 envs \(3.2 M on one H200\), "
           rf"and {NUMBER} M under MJX's Warp backend", [rate["jax", 16384], rate["warp", 16384]])
    _check("README.md", rf"On one H100 Warp steps {NUMBER} x as many physics steps per second at 16384 envs",
           [rate["warp", 16384] / rate["jax", 16384]])
    table = json.loads((folder / "backend_table.json").read_text())
    worst = max(abs(r[f"{k}_rel"]) for r in table["rows"] for k in ("mean_nest_tilt_deg", "mean_deck_tilt_deg"))
    assert table["per_sea"] == 1000 and len(table["rows"]) == 6
    _check("BENCHMARKS.md", rf"mean Nest and deck tilt within \*\*{NUMBER} %\*\* of each other", [100 * worst])
    _check("README.md", rf"table agrees with JAX's within {NUMBER} %", [100 * worst])
    times = re.findall(r"pid_ff (jax|warp): ([\d.]+) s with compile", (folder / "backend_table_output.txt").read_text())
    _check("BENCHMARKS.md", rf"the 3000 trials in {NUMBER} s under Warp against {NUMBER} s under JAX",
           [float(dict(times)["warp"]), float(dict(times)["jax"])])


def test_the_warp_training_and_landing_figures_are_their_records() -> None:
    """BENCHMARKS.md's and README's training pair (the first epoch at each efficacy, the steady rates) and landing
    rates under both backends, from their records."""
    folder = ROOT / "bench/results/h100-warp-training"
    runs = {b: list(csv.DictReader((folder / f"train_{b}" / "metrics.csv").open())) for b in ("jax", "warp")}
    assert all(json.loads((folder / f"train_{b}" / "config.json").read_text())["backend"] == b for b in runs)

    def first(rows: list[dict], level: float) -> dict:
        return next(r for r in rows if float(r["efficacy_pct"]) >= level)  # NaN compares False

    levels = (85.0, 88.0, 89.5)
    steps = [[int(first(rows, lv)["env_steps"]) for lv in levels] for rows in runs.values()]
    assert steps[0] == steps[1]  # the same curve: the same transitions reach each level
    rate = {b: float(np.median([float(r["steps_per_s"]) for r in rows[len(rows) // 2:]])) / 1e3 for b, rows in runs.items()}
    _check("BENCHMARKS.md", rf"89.5 % training efficacy at the same {NUMBER} M / {NUMBER} M / {NUMBER} M transitions",
           [v / 1e6 for v in steps[0]])
    _check("BENCHMARKS.md", rf"under Warp in {NUMBER} / {NUMBER} / {NUMBER} s, under JAX in {NUMBER} / {NUMBER} / {NUMBER} s",
           [float(first(runs[b], lv)["wall_s"]) for b in ("warp", "jax") for lv in levels])
    _check("BENCHMARKS.md", rf"{NUMBER} k against {NUMBER} k transitions per second \({NUMBER} x\)",
           [rate["warp"], rate["jax"], rate["warp"] / rate["jax"]])
    best = [max(float(r["efficacy_pct"]) for r in rows if r["efficacy_pct"] != "nan") for rows in runs.values()]
    assert max(best) < 90.0
    _check("BENCHMARKS.md", rf"\(best epochs {NUMBER} % both\)", [best[0]])
    assert _agrees(_quoted("BENCHMARKS.md", rf"\(best epochs {NUMBER} % both\)")[0], best[1])
    _check("README.md", rf"trains the stabiliser at {NUMBER} k transitions per second under Warp, {NUMBER} k under JAX",
           [rate["warp"], rate["jax"]])
    _check("README.md", rf"trains the stabiliser {NUMBER} x as fast along the same learning curve", [rate["warp"] / rate["jax"]])
    landing = {r["backend"]: r for r in json.loads((ROOT / "bench/results/h200-landing-bench-backends/landing_bench.json")
                                                   .read_text())["rows"]}
    warp, jax_row = landing["warp"], landing["jax"]
    _check("BENCHMARKS.md", rf"\*\*{COUNT} decisions/s under Warp against {COUNT} under JAX\*\* \({NUMBER} x; {NUMBER} "
           rf"against {NUMBER} ms a decision; physics {NUMBER} against {NUMBER} % of it\)",
           [warp["decisions_per_s"], jax_row["decisions_per_s"], warp["decisions_per_s"] / jax_row["decisions_per_s"],
            warp["step_ms"], jax_row["step_ms"], 100 * warp["physics_share"], 100 * jax_row["physics_share"]])
    _check("README.md", rf"steps the landing env {NUMBER} x as fast at 1024 envs",
           [warp["decisions_per_s"] / jax_row["decisions_per_s"]])
    (fixed,) = json.loads((ROOT / "bench/results/h100-landing-bench-warp/landing_bench.json").read_text())["rows"]
    assert fixed["backend"] == "warp" and fixed["batch"] == 1024
    _check("BENCHMARKS.md", rf"With it, on the H100 of the training pair: {COUNT} decisions/s at 1024 envs",
           [fixed["decisions_per_s"]])


def test_the_missions_under_both_backends_are_their_records() -> None:
    """BENCHMARKS.md's three CPU missions under JAX and Warp: the same outcomes and times, the largest differences."""
    folder = ROOT / "bench/results/cpu-warp-missions"
    jax_run, warp_run = (json.loads((folder / f"missions_{b}.json").read_text()) for b in ("jax", "warp"))
    assert (jax_run["run"]["backend"], warp_run["run"]["backend"]) == ("jax", "warp")
    pairs = list(zip(jax_run["trials"], warp_run["trials"], strict=True))
    assert all(a["outcome"] == b["outcome"] == "landed" and a["time_s"] == b["time_s"] for a, b in pairs)
    triple = r" / ".join([NUMBER] * 3)
    _check("BENCHMARKS.md", rf"all {len(pairs)} trials land under both at the same decision \({triple} s\), centre "
           rf"distances within {NUMBER} mm and mean Nest tilts within {NUMBER} deg",
           [a["time_s"] for a, _ in pairs] + [1e3 * max(abs(a["center_distance_m"] - b["center_distance_m"]) for a, b in pairs),
                                               max(abs(a["mean_nest_tilt_deg"] - b["mean_nest_tilt_deg"]) for a, b in pairs)])


def test_the_gpu_guidance_grid_table_is_its_records() -> None:
    """BENCHMARKS.md's 1000-trial H100 grid of FAST_BEYOND, from bench/guidance_grid.py's two records (each call's
    paired column against its own flight of the shipped value), the best value, and the two flights of 0.5 disagreeing."""
    folder = ROOT / "bench/results/h100-guidance-grid"
    records = [json.loads((folder / name).read_text()) for name in ("guidance_grid_005_010.json", "guidance_grid_015_035.json")]
    def stats(cell: dict, base: np.ndarray) -> list[float]:
        outcome = np.array(cell["outcome"])
        landed = outcome == "landed"
        return [landed.sum(), np.sum(outcome == "crashed_touchdown"), np.sum(outcome == "crashed_hull"),
                np.mean(np.array(cell["center_distance_m"])[landed]), np.mean(np.array(cell["time_s"])[landed]),
                np.sum(landed & ~base), np.sum(base & ~landed)]
    landed_of = {}
    for record in records:
        assert record["first"] == record["per_sea"] == 1000 and record["controller"] == "sac" and record["shipped"] == 0.5
        base = np.array(record["cells"]["0.5"]["outcome"]) == "landed"
        for value, cell in record["cells"].items():
            landed_of.setdefault(value, []).append(np.array(cell["outcome"]) == "landed")
            if value != "0.5":
                _check("BENCHMARKS.md", rf"\| {re.escape(value)} \| \**(\d+)/1000\** \| (\d+) / (\d+) \| {NUMBER} \| {NUMBER} \| "
                       rf"(\d+):(\d+) \|", stats(cell, base))
    first, second = (stats(r["cells"]["0.5"], np.zeros(1000, bool))[:5] for r in records[::-1])
    _check("BENCHMARKS.md", rf"\| 0.5 \(shipped then\) \| (\d+)/1000, again (\d+)/1000 \| (\d+) / (\d+), again (\d+) / (\d+) \| "
           rf"{NUMBER}, {NUMBER} \| {NUMBER}, {NUMBER} \|",
           [first[0], second[0], first[1], first[2], second[1], second[2], first[3], second[3], first[4], second[4]])
    best = max(landed_of, key=lambda v: landed_of[v][0].sum())
    assert best == "0.1" and records[0]["best"] == 0.1
    twice = landed_of["0.5"]
    _check("BENCHMARKS.md", r"landed 722 and 726, with \*\*(\d+) trials landing in one run and not the other\*\*",
           [np.sum(twice[0] != twice[1])])


def test_the_heave_fix_figures_are_their_records() -> None:
    """BENCHMARKS.md's before/after of the heave layer's offset fix: pid_ff's stop hits per minute per sea state and
    the largest change of a sea state's mean Nest tilt over both controllers, from bench/stop_hits.py's two records."""
    folder = ROOT / "bench/results/cpu-heave-offset-fix"
    before, after = (json.loads((folder / f"stop_hits_{name}.json").read_text()) for name in ("before", "after"))
    assert before["seeds"] == after["seeds"] and before["accel_offset_z"] == after["accel_offset_z"]
    winds = np.array(before["wind_speed"])

    def per_sea(record: dict, controller: str, key: str) -> list[float]:
        values = np.array(record["controllers"][controller][key])
        return [values[winds == w].mean() for w in sorted(set(winds))]

    hits = per_sea(before, "pid_ff", "stop_hits_per_min") + per_sea(after, "pid_ff", "stop_hits_per_min")
    _check("BENCHMARKS.md", rf"stop hits per minute fell from \*\*{NUMBER} / {NUMBER} / {NUMBER} to {NUMBER} / "
           rf"{NUMBER} / {NUMBER}\*\*", hits)
    moved = max(abs(a - b) for c in ("pid_ff", "sac") for a, b in
                zip(per_sea(after, c, "mean_nest_tilt_deg"), per_sea(before, c, "mean_nest_tilt_deg")))
    _check("BENCHMARKS.md", rf"the mean Nest tilt moved by at most {NUMBER} deg per sea state", [moved])
    _check("README.md", rf"moved no sea state's mean Nest tilt by more than {NUMBER} deg and took the legs' stop hits in "
           rf"calm seas from {NUMBER} a minute to none", [moved, hits[0]])
    assert hits[3] == 0.0


def test_the_heave_offset_figures_are_the_layers_constants() -> None:
    """The heave layer's old offset gain (heave_gain x heave_leak_tau x heave_centering_tau, s^2), the offset that
    reached the stroke's end with it, and the turn-on sigma, where BENCHMARKS.md, README.md and low_level's docstring
    quote them."""
    from nest_mjx.nest.kinematics import NestGeometry
    from nest_mjx.sensors.imu import STANDARD_GRAVITY, ImuParams
    from nest_mjx.sim.low_level import LowLevelParams

    params = LowLevelParams()
    gain = params.heave_gain * params.heave_leak_tau * params.heave_centering_tau
    sigma_mg = 1e3 * ImuParams().accel_turn_on_sigma / STANDARD_GRAVITY
    end_mg = 1e3 * NestGeometry().stroke / gain / STANDARD_GRAVITY
    _check("BENCHMARKS.md", rf"held the Nest {NUMBER} s\^2 x b away from mid-stroke, at a stroke end for the whole trial "
           rf"past about {NUMBER} mg", [gain, end_mg])
    _check("README.md", rf"the heave layer held the Nest about {NUMBER} s\^2 times", [gain])
    _check("README.md", rf"at a stroke end wherever it passed about {NUMBER} mg \(its turn-on sigma is {NUMBER} mg\)",
           [end_mg, sigma_mg])
    _check("nest_mjx/sim/low_level.py", rf"\({NUMBER} s\^2 b: {NUMBER} mm per {NUMBER} mg sigma\)",
           [gain, 1e3 * gain * sigma_mg * 1e-3 * STANDARD_GRAVITY, sigma_mg])


def test_the_landing_bench_physics_rate_is_its_record() -> None:
    """The H100 physics rates quoted under the table: at 16384 envs, envs x decisions x physics steps a decision (the
    task's physics rate over its decision rate) over the record's physics seconds; at one env, the time per step."""
    record = json.loads((ROOT / "bench/results/h100-landing-bench-sweep/landing_bench.json").read_text())
    row = next(r for r in record["rows"] if r["batch"] == 16384)
    per_decision = round(LandingTask().physics_hz / LandingTask().decision_hz)
    steps = row["batch"] * record["decisions"] * per_decision
    _check("BENCHMARKS.md", rf"the physics \({NUMBER} s for 16384 x {NUMBER} x {NUMBER} = {NUMBER} M physics steps, about "
           rf"{NUMBER} M steps per second",
           [row["physics_s"], record["decisions"], per_decision, steps / 1e6, steps / row["physics_s"] / 1e6])
    small = json.loads((ROOT / "bench/results/h100-landing-bench-small/landing_bench.json").read_text())
    one = next(r for r in small["rows"] if r["batch"] == 1)
    decision_ms = 1e3 * one["physics_s"] / small["decisions"]
    _check("BENCHMARKS.md", rf"the physics alone {NUMBER} ms a decision for one env, about {NUMBER} ms for each of its "
           rf"{NUMBER} sequential steps", [decision_ms, decision_ms / per_decision, per_decision])


def test_the_paired_sac_pid_ff_differences_are_what_the_script_prints(load_script) -> None:
    """BENCHMARKS.md's per-seed differences of the 3-minute SAC retrain against pid_ff are `bench/paired_trials.py`'s."""
    bench = load_script("bench/paired_trials.py", "paired_trials_for_benchmarks")
    records = ROOT / "bench" / "results"
    rows = bench.paired(bench.load(records / "h100-stabiliser-learnafter-3min/trials1000_sac.json.gz"),
                        bench.load(records / "h200-trials1000-tuned/trials1000_pid_ff.json.gz"))
    pattern = (rf"better in calm seas \({NUMBER} \+- {NUMBER} deg\) and worse in moderate \({NUMBER} \+- {NUMBER}\) and "
               rf"rough \({NUMBER} \+- {NUMBER}\) ones")
    _check("BENCHMARKS.md", pattern, [x for s in PRESETS for x in (rows[s]["mean_deg"], rows[s]["ci95_deg"])])
    residual = bench.paired(bench.load(records / "h200-stabiliser-residual-3min/trials1000_sac.json.gz"),
                            bench.load(records / "h200-trials1000-tuned/trials1000_pid_ff.json.gz"))
    pattern = rf"sac - pid_ff is\s+{NUMBER} \+- {NUMBER} / {NUMBER} \+- {NUMBER} / {NUMBER} \+- {NUMBER} deg"
    _check("BENCHMARKS.md", pattern, [x for s in PRESETS for x in (residual[s]["mean_deg"], residual[s]["ci95_deg"])])
    ideal = bench.paired(bench.load(records / "h200-stabiliser-residual-3min/ideal1000_sac.json.gz"),
                         bench.load(records / "h200-ideal1000-baselines/ideal1000_pid_ff.json.gz"))
    pattern = rf"calm seas \({NUMBER} \+- {NUMBER} deg\) and ties in rough ones \({NUMBER} \+- {NUMBER}\)"
    _check("BENCHMARKS.md", pattern, [ideal[s][k] for s in ("calm", "rough") for k in ("mean_deg", "ci95_deg")])


#: BENCHMARKS.md's 200-trial rows of the shipped lander and the classical one (session 16, one H200) and the
#: 1000-trial rows (session 17, one H200): label -> (record, trials per sea state).
MISSION200 = "h200-lander-offset-11min"
MISSION1000 = "h200-decks-missions1000"
SWITCH01 = "h100-fast-beyond-0.1"  # session 22, one H100: the references with FAST_BEYOND 0.1, a lander retrained on it
MEMORY = "h100-lander-memory"  # session 23, one H100: a lander trained with train.py --memory on (now --memory latent)
RANDOM_TRIAL_ROWS = {"learned (shipped), first run": (f"{MISSION200}/mission200_learned.json.gz", 200),
                "learned (shipped), second run": (f"{MISSION200}/mission200_learned_rerun.json.gz", 200),
                "classical, first run": (f"{MISSION200}/mission200_classical.json.gz", 200),
                "classical, second run": (f"{MISSION200}/mission200_classical_rerun.json.gz", 200),
                "scripted (reference: ground truth)": (f"{MISSION200}/mission200_scripted.json.gz", 200),
                "learned (shipped), 1000": (f"{MISSION1000}/mission1000_learned.json.gz", 1000),
                "classical, 1000": (f"{MISSION1000}/mission1000_classical.json.gz", 1000),
                "scripted (reference: ground truth), 1000": (f"{MISSION1000}/mission1000_scripted.json.gz", 1000),
                "scripted with the switch at 0.1 (reference: ground truth)": (f"{SWITCH01}/mission1000_scripted.json.gz", 1000),
                "classical with the switch at 0.1": (f"{SWITCH01}/mission1000_classical.json.gz", 1000),
                "learned, retrained on a 0.1 teacher (not shipped)": (f"{SWITCH01}/mission1000_learned.json.gz", 1000),
                "learned, that run at epoch 83 of 150 (not shipped)":
                    (f"{SWITCH01}/mission1000_learned_epoch83.json.gz", 1000),
                "learned with memory (not shipped)": (f"{MEMORY}/mission1000_memory.json.gz", 1000)}
TRIPLE = r" / ".join([NUMBER] * 3)


@pytest.mark.parametrize("label", sorted(RANDOM_TRIAL_ROWS))
def test_the_lander_rows_over_random_trials_are_their_records(label: str) -> None:
    """A row of the 200- or 1000-trials-per-sea-state lander tables (landed %, centre distance, time) is its record's."""
    relative, trials = RANDOM_TRIAL_ROWS[label]
    record = _eval_record(relative)
    seas = record["summary"]["sea_states"]
    assert record["run"]["trials"] == trials and record["run"]["lander"] == re.split(r"[ ,]", label)[0]
    assert record["run"]["controller"] == "sac" and record["run"]["degrade"] == "none"
    values = [seas[s]["success"]["rate_pct"] for s in PRESETS]
    values += [seas[s][key]["mean"] for key in ("center_distance_m", "time_s") for s in PRESETS]
    _check("BENCHMARKS.md", rf"\| {re.escape(label)} \| {TRIPLE} \| {TRIPLE} \| {TRIPLE} \|", values)


def _deck_record(deck: str, lander: str) -> dict:
    """Session 17's 200-trial record of a reference lander on a baseline deck; the SAC deck's is session 16's."""
    if deck == "sac":
        return _eval_record(f"{MISSION200}/mission200_{lander}.json.gz")
    return _eval_record(f"{MISSION1000}/deck_{deck}_{lander}.json.gz")


@pytest.mark.parametrize("deck", ["locked", "pid", "feedforward", "pid_ff", "sac"])
def test_the_deck_rows_are_their_records(deck: str) -> None:
    """A row of the every-deck table: both references' landed % and the Nest tilt of the scripted missions."""
    scripted, classical = _deck_record(deck, "scripted"), _deck_record(deck, "classical")
    for record, lander in ((scripted, "scripted"), (classical, "classical")):
        assert (record["run"]["controller"], record["run"]["lander"], record["run"]["trials"]) == (deck, lander, 200)
    values = [r["summary"]["sea_states"][s]["success"]["rate_pct"] for r in (scripted, classical) for s in PRESETS]
    values += [scripted["summary"]["sea_states"][s]["mean_nest_tilt_deg"]["mean"] for s in PRESETS]
    _check("BENCHMARKS.md", rf"\| {deck} \| {TRIPLE} \| {TRIPLE} \| {TRIPLE} \|", values)


def test_no_deck_changes_the_landing_rate_as_benchmarks_says(load_script) -> None:
    """The every-deck paragraph: paired against the SAC deck, no split's McNemar p is below 0.09, and its quoted two."""
    bench = load_script("bench/paired_trials.py", "paired_trials_for_decks")
    trials = lambda deck, lander: _deck_record(deck, lander)["trials"]  # noqa: E731
    splits = {(deck, lander): bench.paired_landings(trials("sac", lander), trials(deck, lander))
              for deck in ("locked", "pid", "feedforward", "pid_ff") for lander in ("scripted", "classical")}
    assert min(row["p_value"] for split in splits.values() for row in split.values()) >= 0.09
    locked, pid_ff = splits["locked", "classical"]["rough"], splits["pid_ff", "scripted"]["rough"]
    calm = splits["locked", "classical"]["calm"]
    pattern = (rf"SAC deck only {NUMBER} against locked deck only {NUMBER}, p = {NUMBER}; the smallest p, scripted, "
               rf"rough: SAC deck only {NUMBER} against pid_ff's only {NUMBER}, p = {NUMBER}\). Single outcomes do "
               rf"change with the deck \({NUMBER} of the classical")
    _check("BENCHMARKS.md", pattern, [locked["a_only"], locked["b_only"], locked["p_value"], pid_ff["a_only"],
                                      pid_ff["b_only"], pid_ff["p_value"], calm["a_only"] + calm["b_only"]])


def test_the_1000_trial_paired_landings_are_what_the_script_prints(load_script) -> None:
    """The 1000-trial paragraph's paired counts (learned vs classical with p, scripted vs learned) and outcomes."""
    bench = load_script("bench/paired_trials.py", "paired_trials_for_1000")
    trials = lambda name: _eval_record(f"{MISSION1000}/mission1000_{name}.json.gz")["trials"]  # noqa: E731
    learned = bench.paired_landings(trials("learned"), trials("classical"))
    scripted = bench.paired_landings(trials("scripted"), trials("learned"))
    pattern = (rf"learned-only against classical-only landings: calm {NUMBER} against {NUMBER} \(p = ([0-9.e+-]+)\), "
               rf"moderate {NUMBER} against {NUMBER} \(p = ([0-9.e+-]+)\), rough {NUMBER} against {NUMBER} "
               rf"\(p = ([0-9.e+-]+)\); scripted-only against learned-only: {NUMBER} against {NUMBER}, {NUMBER} against "
               rf"{NUMBER}, {NUMBER} against {NUMBER}\.")
    printed = [float(p) for p in _quoted("BENCHMARKS.md", pattern)]
    counts = [learned[s][k] for s in PRESETS for k in ("a_only", "b_only")]
    assert printed[0:2] + printed[3:5] + printed[6:8] == counts, (printed, counts)
    assert printed[2:9:3] == pytest.approx([learned[s]["p_value"] for s in PRESETS], rel=0.05)
    assert printed[9:] == [scripted[s][k] for s in PRESETS for k in ("a_only", "b_only")]
    seas = _eval_record(f"{MISSION1000}/mission1000_scripted.json.gz")["summary"]["sea_states"]
    rough, calm = seas["rough"]["outcomes"], seas["calm"]["success"]
    _check("BENCHMARKS.md", rf"The scripted reference lands \*\*{NUMBER} of {NUMBER} calm-sea trials\*\*",
           [calm["landed"], calm["trials"]])
    _check("BENCHMARKS.md", rf"\(rough: {NUMBER} hull strikes, {NUMBER} touchdowns outside the limits\)",
           [rough["crashed_hull"], rough["crashed_touchdown"]])


def test_the_switch_at_01_paragraphs_are_the_script_and_the_records(load_script) -> None:
    """The 0.1-switch paragraphs: each lander paired with its 0.5 self, the shipped lander with the classical one at
    0.1 and with its retrain (counts and p as bench/paired_trials.py prints them), the outcomes, and the training."""
    bench = load_script("bench/paired_trials.py", "paired_trials_for_switch")
    trials = lambda folder, name: _eval_record(f"{folder}/mission1000_{name}.json.gz")["trials"]  # noqa: E731
    def split(a: tuple[str, str], b: tuple[str, str], seas: tuple[str, ...]) -> tuple[list[int], list[float]]:
        rows = bench.paired_landings(trials(*a), trials(*b))
        return [rows[s][k] for s in seas for k in ("a_only", "b_only")], [rows[s]["p_value"] for s in seas]
    pairs = [split((SWITCH01, "scripted"), (MISSION1000, "scripted"), ("moderate", "rough")),
             split((SWITCH01, "classical"), (MISSION1000, "classical"), PRESETS),
             split((MISSION1000, "learned"), (SWITCH01, "classical"), PRESETS),
             split((SWITCH01, "learned"), (MISSION1000, "learned"), PRESETS)]
    p = r"\(p = ([0-9.e+-]+)\)"
    patterns = [rf"scripted, moderate (\d+) against (\d+) {p}, rough (\d+) against (\d+) {p};",
                rf"classical, calm (\d+) against (\d+) {p}, moderate (\d+) against (\d+) {p}, rough (\d+) against (\d+) \(p ="
                rf" ([0-9.e+-]+)\)\.",
                rf"classical lander at 0.1: calm (\d+) against (\d+) {p}, moderate (\d+) against (\d+) {p}, rough (\d+) "
                rf"against (\d+) {p}:",
                rf"its H200 run\): calm (\d+) against (\d+) {p}, moderate (\d+) against (\d+) {p}, rough (\d+) against "
                rf"(\d+) {p}:"]
    for pattern, (counts, p_values) in zip(patterns, pairs, strict=True):
        printed = [float(x) for x in _quoted("BENCHMARKS.md", pattern)]
        assert [printed[i] for i in range(len(printed)) if i % 3 != 2] == counts, (pattern, printed, counts)
        assert printed[2::3] == pytest.approx(p_values, rel=0.05), (pattern, printed, p_values)
    scripted = _eval_record(f"{SWITCH01}/mission1000_scripted.json.gz")["summary"]["sea_states"]["rough"]["outcomes"]
    _check("BENCHMARKS.md", rf"\(in rough seas {NUMBER} hull strikes and {NUMBER} touchdowns outside the limits\), 2-7 s sooner",
           [scripted["crashed_hull"], scripted["crashed_touchdown"]])
    learned = _eval_record(f"{SWITCH01}/mission1000_learned.json.gz")["summary"]["sea_states"]["rough"]["outcomes"]
    _check("BENCHMARKS.md", rf"of its {NUMBER} rough-sea failures {NUMBER} are touchdowns outside the limits",
           [1000 - learned["landed"], learned["crashed_touchdown"]])
    metrics = list(csv.DictReader((ROOT / "bench/results" / SWITCH01 / "metrics.csv").open()))
    last = metrics[-10:]
    episodes = sum(int(r["episodes"]) for r in last)
    landed = sum(int(r["episodes"]) * float(r["landed_pct"]) for r in last) / episodes
    _check("BENCHMARKS.md", rf"The first epoch, the compile, took {NUMBER} s, then 2.0 s an epoch alone \({NUMBER} k "
           rf"decisions per second\): epoch 83 at {NUMBER} s of the run's clock, epoch 150 \({NUMBER} M decisions\) at "
           rf"{NUMBER} s", [float(metrics[0]["wall_s"]), np.median([float(r["steps_per_s"]) for r in metrics[1:83]]) / 1e3,
                            float(metrics[82]["wall_s"]), int(metrics[-1]["env_steps"]) / 1e6, float(metrics[-1]["wall_s"])])
    _check("BENCHMARKS.md", rf"landed {NUMBER} % over the last 10 epochs \({NUMBER} episodes; the shipped", [landed, episodes])
    cpu = (ROOT / "bench/results" / SWITCH01 / "cpu_short_training_teacher01.txt").read_text()
    untrained, trained = (float(x) for x in re.search(r"'untrained_m': ([0-9.]+), 'trained_m': ([0-9.]+)", cpu).groups())
    _check("BENCHMARKS.md", rf"brought the greedy lander from {NUMBER} m to {NUMBER} m of the pad \({NUMBER} % closer",
           [untrained, trained, 100 * (1 - trained / untrained)])
    (row,) = json.loads((ROOT / "bench/results" / SWITCH01 / "cpu_short_training_teacher05.json").read_text())["rows"]
    _check("BENCHMARKS.md", rf"on the 0.5 teacher, from {NUMBER} m to {NUMBER} m \({NUMBER} % closer; commit `05103e6`, the "
           rf"same command, {NUMBER} s", [row["untrained_m"], row["trained_m"], 100 * (1 - row["trained_m"] / row["untrained_m"]),
                                         row["seconds"]])


def test_the_touchdown_breakdown_table_is_what_the_script_prints(load_script) -> None:
    """BENCHMARKS.md's rough-sea touchdown breakdown: bench/touchdown_breakdown.py's rows of the six 1000-trial
    records, verbatim, and the counts its paragraph quotes."""
    bench = load_script("bench/touchdown_breakdown.py", "touchdown_breakdown_for_docs")
    counts = {}
    for folder in (MISSION1000, SWITCH01):
        for lander in ("learned", "classical", "scripted"):
            record = _eval_record(f"{folder}/mission1000_{lander}.json.gz")
            rough = [t for t in record["trials"] if t["wind_speed"] == 6.0]
            counts[folder, lander] = bench.breakdown(rough, record["run"]["task"])
            printed = bench.row(f"{lander} ({folder}/mission1000_{lander}.json.gz)", counts[folder, lander])
            assert printed in (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8").splitlines(), printed
    shipped, retrain = counts[MISSION1000, "learned"], counts[SWITCH01, "learned"]
    off_pad = sorted(counts[folder, "classical"]["off_pad"] for folder in (MISSION1000, SWITCH01))
    _check("BENCHMARKS.md", rf"too fast across the pad\*\*: {NUMBER} of {NUMBER} for the shipped lander, {NUMBER} of "
           rf"{NUMBER} for the retrain, where about half the classical lander's end off the pad \({NUMBER}-{NUMBER} with no "
           rf"foot on it: its perception\) and the scripted reference with the switch at 0.1 has few \({NUMBER}\)",
           [shipped["too_fast_across"], shipped["crashed_touchdown"], retrain["too_fast_across"],
            retrain["crashed_touchdown"], *off_pad, counts[SWITCH01, "scripted"]["crashed_touchdown"]])


def test_the_pad_motion_blind_what_if_is_its_record(load_script) -> None:
    """BENCHMARKS.md's pad-motion-blind what-if: the rows bench/touchdown_breakdown.py makes of the record's trials,
    verbatim, and the landed counts, the paired split with its exact p, and the landed across speeds quoted."""
    bench = load_script("bench/touchdown_breakdown.py", "touchdown_breakdown_for_blind")
    record = json.loads((ROOT / "bench/results/cpu-pad-motion-blind/pad_motion_blind.json").read_text())
    assert (record["controller"], record["first"], record["per_sea"]) == ("pid_ff", 32, 1000)
    lines = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8").splitlines()
    counts = {name: bench.breakdown(trials, record["task"]) for name, trials in record["trials"].items()}
    for name, split in counts.items():
        assert bench.row(name, split) in lines, bench.row(name, split)
    scripted, blind = ([t["outcome"] == "landed" for t in record["trials"][n]] for n in ("scripted", "pad-motion-blind"))
    blind_only = sum(b and not a for a, b in zip(scripted, blind))
    scripted_only = sum(a and not b for a, b in zip(scripted, blind))
    n, k = blind_only + scripted_only, min(blind_only, scripted_only)
    p_value = min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2**n)
    _check("BENCHMARKS.md", rf"it lands {NUMBER} of 32 against {NUMBER} \(paired {NUMBER} against {NUMBER}, McNemar p = "
           rf"{NUMBER}\); all its extra failures are touchdowns \({NUMBER}, none for the scripted lander, whose {NUMBER} "
           rf"failures are hull strikes\), and it lands moving faster across the pad \(median {NUMBER} against {NUMBER}",
           [sum(blind), sum(scripted), blind_only, scripted_only, p_value, counts["pad-motion-blind"]["crashed_touchdown"],
            len(scripted) - sum(scripted), counts["pad-motion-blind"]["landed_horizontal_mps"][0],
            counts["scripted"]["landed_horizontal_mps"][0]])
    assert counts["scripted"]["crashed_touchdown"] == 0
    assert all(t["outcome"] in ("landed", "crashed_hull") for t in record["trials"]["scripted"])


def test_the_pad_motion_blind_on_1000_rough_trials_is_its_record(load_script) -> None:
    """The GPU what-if: the rows of the 1000-trial record verbatim, and the landed counts, the paired split with its
    exact p, the touchdowns and hull strikes, and both rates beside the shipped lander's quoted."""
    bench = load_script("bench/touchdown_breakdown.py", "touchdown_breakdown_for_blind_gpu")
    record = json.loads((ROOT / "bench/results/h100-pad-motion-blind/pad_motion_blind.json").read_text())
    assert (record["controller"], record["first"], record["per_sea"]) == ("sac", 1000, 1000)
    lines = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8").splitlines()
    trials = record["trials"]
    counts = {name: bench.breakdown(rows, record["task"]) for name, rows in trials.items()}
    for name, split in counts.items():
        assert bench.row(name, split) in lines, bench.row(name, split)
    landed = {name: [t["outcome"] == "landed" for t in rows] for name, rows in trials.items()}
    pairs = list(zip(landed["pad-motion-blind"], landed["scripted"], strict=True))
    blind_only, scripted_only = pairs.count((True, False)), pairs.count((False, True))
    n, k = blind_only + scripted_only, min(blind_only, scripted_only)
    split = {"a_only": blind_only, "b_only": scripted_only,
             "p_value": min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2**n)}
    hull = {name: sum(t["outcome"] == "crashed_hull" for t in rows) for name, rows in trials.items()}
    shipped = _eval_record(f"{MISSION1000}/mission1000_learned.json.gz")["summary"]["sea_states"]["rough"]["success"]
    _check("BENCHMARKS.md", rf"lands \*\*{NUMBER} of 1000 against {NUMBER}\*\* \(paired {NUMBER} against {NUMBER}, McNemar "
           rf"p =", [sum(landed["pad-motion-blind"]), sum(landed["scripted"]), split["a_only"], split["b_only"]])
    (p_value,) = _quoted("BENCHMARKS.md", r"against 203, McNemar p =\s+([0-9.e+-]+)\):")
    assert float(p_value) == pytest.approx(split["p_value"], rel=0.05)
    _check("BENCHMARKS.md", rf"\): {NUMBER} failed touchdowns against {NUMBER}, most of the extra ones too fast across "
           rf"\({NUMBER} against {NUMBER}\) or partly on the pad\s+\({NUMBER} against {NUMBER}\), and {NUMBER} hull strikes "
           rf"against {NUMBER}\. Knowing how the pad moves is worth {NUMBER} points",
           [counts["pad-motion-blind"]["crashed_touchdown"], counts["scripted"]["crashed_touchdown"],
            counts["pad-motion-blind"]["too_fast_across"], counts["scripted"]["too_fast_across"],
            counts["pad-motion-blind"]["partly_on_pad"], counts["scripted"]["partly_on_pad"],
            hull["pad-motion-blind"], hull["scripted"],
            round((sum(landed["scripted"]) - sum(landed["pad-motion-blind"])) / 10)])
    _check("BENCHMARKS.md", rf"still lands more often than the learned one \({NUMBER} against {NUMBER} %\)",
           [sum(landed["pad-motion-blind"]) / 10, shipped["rate_pct"]])


def test_the_memory_paragraph_is_the_script_and_the_records(load_script) -> None:
    """The lander with memory: its rough touchdowns' row, paired with the shipped lander (counts and p as
    bench/paired_trials.py prints them), its failures, and its training's figures against the shipped run's."""
    bench = load_script("bench/touchdown_breakdown.py", "touchdown_breakdown_for_memory")
    paired = load_script("bench/paired_trials.py", "paired_trials_for_memory")
    memory = _eval_record(f"{MEMORY}/mission1000_memory.json.gz")
    shipped = _eval_record(f"{MISSION1000}/mission1000_learned.json.gz")
    rough = [t for t in memory["trials"] if t["wind_speed"] == 6.0]
    split = bench.breakdown(rough, memory["run"]["task"])
    printed = bench.row(f"learned ({MEMORY}/mission1000_memory.json.gz)", split)
    assert printed in (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8").splitlines(), printed
    rows = paired.paired_landings(shipped["trials"], memory["trials"])
    p = r"\(p = ([0-9.e+-]+)\)"
    pattern = (rf"the shipped lander against the one with memory: calm (\d+) against (\d+) {p}, moderate (\d+)\s+"
               rf"against (\d+) {p}, rough (\d+) against (\d+) {p}:")
    quoted = [float(x) for x in _quoted("BENCHMARKS.md", pattern)]
    assert [quoted[i] for i in range(9) if i % 3 != 2] == [rows[s][k] for s in PRESETS for k in ("a_only", "b_only")]
    assert quoted[2::3] == pytest.approx([rows[s]["p_value"] for s in PRESETS], rel=0.05)
    assert all(rows[s]["a_only"] > rows[s]["b_only"] for s in PRESETS)  # "less often in every sea state"
    shipped_rough = bench.breakdown([t for t in shipped["trials"] if t["wind_speed"] == 6.0], shipped["run"]["task"])
    outcomes = memory["summary"]["sea_states"]["rough"]["outcomes"]
    _check("BENCHMARKS.md", rf"Of its\s+{NUMBER} rough-sea failures {NUMBER} are touchdowns outside the limits: fewer too "
           rf"fast across \({NUMBER}, against the shipped\s+lander's {NUMBER} of {NUMBER}\), more with no foot on the pad "
           rf"\({NUMBER} against {NUMBER}\)",
           [1000 - outcomes["landed"], outcomes["crashed_touchdown"], split["too_fast_across"],
            shipped_rough["too_fast_across"], shipped_rough["crashed_touchdown"], split["off_pad"], shipped_rough["off_pad"]])

    def last_ten(path: Path) -> tuple[float, int]:
        rows = list(csv.DictReader(path.open()))[-10:]
        episodes = sum(int(r["episodes"]) for r in rows)
        return sum(int(r["episodes"]) * float(r["landed_pct"]) for r in rows) / episodes, episodes

    metrics = list(csv.DictReader((ROOT / "bench/results" / MEMORY / "metrics.csv").open()))
    shipped_metrics = list(csv.DictReader((ROOT / "weights/lander_metrics.csv").open()))
    (landed, episodes), (shipped_landed, _) = last_ten(ROOT / "bench/results" / MEMORY / "metrics.csv"), \
        last_ten(ROOT / "weights/lander_metrics.csv")
    _check("BENCHMARKS.md", rf"landed {NUMBER} % over the last\s+10 epochs \({NUMBER} episodes, against the shipped run's {NUMBER} %\), "
           rf"though it learned faster at first \({NUMBER} against {NUMBER} % at epoch\s+60\)",
           [landed, episodes, shipped_landed, float(metrics[59]["landed_pct"]), float(shipped_metrics[59]["landed_pct"])])
    _check("BENCHMARKS.md", rf"the first \(the compile\) {NUMBER} s, then 2.0 s \({NUMBER} k decisions\s+per second\)",
           [float(metrics[0]["wall_s"]), np.median([float(r["steps_per_s"]) for r in metrics[1:]]) / 1e3])
    config = json.loads((ROOT / "bench/results" / MEMORY / "config.json").read_text())
    assert config["memory"] == "on" and (config["envs"], config["seed"], len(metrics)) == (2048, 0, 150), config


FRAMES = "h200-lander-frames"  # session 24, one H200: a lander trained with train.py --memory frames, to epoch 112


def test_the_frames_lander_training_windows_are_what_the_script_prints(load_script) -> None:
    """The frames memory's training, epoch for epoch against the shipped run and the latent memory's: every row
    bench/training_windows.py prints for the windows BENCHMARKS.md names is in it, and the run is the shipped recipe."""
    bench = load_script("bench/training_windows.py", "training_windows_for_frames")
    lines = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8").splitlines()
    runs = {"weights/lander_metrics.csv": ROOT / "weights/lander_metrics.csv"} | {
        f"{name}/metrics.csv": ROOT / "bench/results" / name / "metrics.csv" for name in (MEMORY, FRAMES)}
    for lo, hi in ((61, 80), (81, 100), (101, 112)):
        for name, path in runs.items():
            printed = bench.row(name, list(csv.DictReader(path.open())), lo, hi)
            assert printed in lines, printed
    config = json.loads((ROOT / "bench/results" / FRAMES / "config.json").read_text())
    metrics = list(csv.DictReader((ROOT / "bench/results" / FRAMES / "metrics.csv").open()))
    assert (config["memory"], config["envs"], config["seed"], config["sea"], len(metrics)) == ("frames", 2048, 0, "mixed", 112)
    _check("BENCHMARKS.md", rf"ran {NUMBER} s for 15 epochs, the first\s+epoch ending at {NUMBER} s of the run's clock",
           [float(re.search(r"done in (\d+) s", (ROOT / "bench/results" / FRAMES / "train_log.txt").read_text())[1]),
            float(metrics[0]["wall_s"])])
    paired = load_script("bench/paired_trials.py", "paired_trials_for_frames")
    frames, shipped = (_eval_record(f"{FRAMES}/cpu_mission32_{name}.json.gz") for name in ("frames", "shipped"))
    landed = [frames["summary"]["sea_states"][s]["outcomes"]["landed"] for s in PRESETS]
    landed += [shipped["summary"]["sea_states"][s]["outcomes"]["landed"] for s in PRESETS]
    _check("BENCHMARKS.md", rf"the frames lander at epoch 112 landed {NUMBER} / {NUMBER} / {NUMBER} of 32 against the "
           rf"shipped lander's {NUMBER} / {NUMBER} / {NUMBER}\.", landed)
    rows = paired.paired_landings(shipped["trials"], frames["trials"])
    _check("BENCHMARKS.md", rf"shipped only against frames only: calm {NUMBER} against {NUMBER}, moderate {NUMBER} against "
           rf"{NUMBER}, rough {NUMBER}\s+against {NUMBER} \(p = {NUMBER}, {NUMBER}, {NUMBER}\)",
           [rows[s][k] for s in PRESETS for k in ("a_only", "b_only")] + [rows[s]["p_value"] for s in PRESETS])


def test_the_200_trial_forced_out_rates_are_their_records() -> None:
    """The 200-trial sentence on one modality forced out: each run's landed % per sea state."""
    values = []
    for modality in ("visual", "thermal", "lidar"):
        record = _eval_record(f"{MISSION1000}/degrade200_{modality}.json.gz")
        assert (record["run"]["degrade"], record["run"]["trials"], record["run"]["lander"]) == (modality, 200, "learned")
        values += [record["summary"]["sea_states"][s]["success"]["rate_pct"] for s in PRESETS]
    pattern = (rf"without the RGB camera {TRIPLE} % landed, without the thermal camera {TRIPLE} %, without the LiDAR "
               rf"{TRIPLE} %")
    _check("BENCHMARKS.md", pattern, values)


def test_the_paired_landing_counts_are_what_the_script_prints(load_script) -> None:
    """The learned-only and classical-only landings and McNemar's p in BENCHMARKS.md are `bench/paired_trials.py`'s."""
    bench = load_script("bench/paired_trials.py", "paired_trials_for_landings")
    records = ROOT / "bench" / "results" / MISSION200
    first = bench.paired_landings(bench.load(records / "mission200_learned.json.gz"),
                                  bench.load(records / "mission200_classical.json.gz"))
    second = bench.paired_landings(bench.load(records / "mission200_learned_rerun.json.gz"),
                                   bench.load(records / "mission200_classical_rerun.json.gz"))
    pattern = (rf"calm {NUMBER} against {NUMBER} \(p = {NUMBER}\), moderate {NUMBER} against {NUMBER} \(p = ([0-9.e+-]+)\), "
               rf"rough {NUMBER} against {NUMBER} \(p = {NUMBER}\); second runs:\s+{NUMBER} against {NUMBER}, "
               rf"{NUMBER} against {NUMBER}, {NUMBER} against {NUMBER}\.")
    printed = [float(p) for p in _quoted("BENCHMARKS.md", pattern)]
    counts = [run[s][k] for run in (first, second) for s in PRESETS for k in ("a_only", "b_only")]
    assert printed[0:2] + printed[3:5] + printed[6:8] + printed[9:] == counts, (printed, counts)
    p_values = [first[s]["p_value"] for s in PRESETS]
    assert printed[2::3][:3] == pytest.approx(p_values, rel=0.02), (printed, p_values)  # printed to 2 significant digits


def test_mcnemar_exact_p_on_known_splits(load_script) -> None:
    """`paired_landings`' p: two-sided exact binomial on the discordant pairs (5 to 0: 2 / 2^5; a tie: 1)."""
    bench = load_script("bench/paired_trials.py", "paired_trials_for_mcnemar")
    def trials(landed: list[bool]) -> list[dict]:
        return [{"wind_speed": 6.0, "wind_direction_deg": float(i), "landed": x} for i, x in enumerate(landed)]
    rough = lambda a, b: bench.paired_landings(trials(a), trials(b))["rough"]  # noqa: E731
    row = rough([True] * 5 + [True, False], [False] * 5 + [True, False])
    assert (row["both"], row["a_only"], row["b_only"], row["neither"]) == (1, 5, 0, 1)
    assert row["p_value"] == pytest.approx(2 / 32)
    assert rough([True, False, True], [False, True, True])["p_value"] == 1.0
    assert rough([True] * 3 + [False] * 7, [False] * 3 + [True] * 7)["p_value"] == pytest.approx(2 * (1 + 10 + 45 + 120) / 1024)


def test_readme_quotes_the_shipped_landers_records() -> None:
    """README's status (200-trial rates of the shipped and the classical lander, first runs) and its paper-trial count."""
    triple = r" / ".join([NUMBER] * 3)
    rates = [_eval_record(f"{MISSION200}/mission200_{name}.json.gz")["summary"]["sea_states"][s]["success"]["rate_pct"]
             for name in ("learned", "classical") for s in PRESETS]
    _check("README.md", rf"{triple} % against the classical lander's {triple} % on the same seeds", rates)
    rates = [_eval_record(f"{folder}/mission1000_{name}.json.gz")["summary"]["sea_states"][s]["success"]["rate_pct"]
             for folder, name in ((MISSION1000, "learned"), (SWITCH01, "classical"), (SWITCH01, "scripted")) for s in PRESETS]
    _check("README.md", rf"shipped lander lands {triple} % \(one H200\) against {triple} %, the scripted reference {triple} %",
           rates)
    paper = _eval_record(LANDER_ROWS["learned, H200 11 min with the offset term (shipped)"])["summary"]["sea_states"]
    landed = [paper[s]["success"]["landed"] for s in PRESETS]
    _check("README.md", rf"lands {NUMBER} of the\s+paper's 15 against", [sum(landed)])
    _check("README.md", rf"\(the default, commit `88539d3`, 262 s on the shared box\) {triple}\.", landed)


@pytest.mark.parametrize("modality, label", [("visual", "visual (RGB)"), ("thermal", "thermal"), ("lidar", "LiDAR")])
def test_the_forced_out_modality_rows_are_their_records(modality: str, label: str) -> None:
    """BENCHMARKS.md's landed counts with one modality forced out are the `eval.py --degrade` records'."""
    record = _eval_record(f"cpu-lander-degrade-paper/paper_degrade_{modality}.json")
    assert record["run"]["degrade"] == modality and record["run"]["lander"] == "learned"
    seas = record["summary"]["sea_states"]
    triple = r" / ".join([NUMBER] * 3)
    _check("BENCHMARKS.md", rf"\| {re.escape(label)} \| {triple} \| crashed_touchdown {triple}",
           [seas[s]["success"]["landed"] for s in PRESETS] + [seas[s]["outcomes"]["crashed_touchdown"] for s in PRESETS])


def test_the_lander_compile_figures_are_the_records() -> None:
    """BENCHMARKS' before / after compile of the lander's epoch (CPU) is what bench/lander_compile.py wrote."""
    records = [json.loads((ROOT / "bench/results/cpu-lander-compile" / f"{name}.json").read_text())
               for name in ("before", "after")]
    assert all((r["envs"], r["sea"], r["memory"], r["device"]) == (16, "rough", "off", "cpu") for r in records)
    _check("BENCHMARKS.md", rf"The epoch's XLA compile went from {NUMBER} s to {NUMBER} s",
           [r["epoch_compile_s"] for r in records])
    _check("README.md", rf"so it compiles in {NUMBER} % less time",
           [100 * (1 - records[1]["epoch_compile_s"] / records[0]["epoch_compile_s"])])
