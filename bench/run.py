"""One benchmark command: every stage of the suite on whatever device JAX sees, resumable, with one summary.

    python -m bench [--out DIR] [--stages waves sim env landing train peer] [--train-minutes 3]
    python bench/run.py ...  (the same)

Each stage runs one script of `bench/` (or `train.py`) as a child process that writes its JSON
record into DIR; a stage whose record is already there is skipped, so a run cut short (a device
call's time limit) resumes where it stopped when the same command runs again. Stages:
- `waves`: wave field steps/s (`waves_bench.py`);
- `sim`: vessel + Nest physics steps/s and its split (`sim_bench.py`);
- `env`: `nest_stabiliser` env steps/s and SAC updates/s (`sac_bench.py`);
- `landing`: `nest_landing` decisions/s with the rendered sensors, split (`landing_bench.py`);
- `train`: `train.py --agent stabiliser --sea mixed --max-minutes M`, and the wall time (compile
  included) at which the training efficacy first reaches 85 % and 90 %;
- `peer`: Brax's own SAC on the same env at equal settings, beside ours (`brax_sac_peer.py`).
Batch sizes run 1 to 16384 on an accelerator, 1 to 64 on a CPU. At the end DIR/summary.md
(a markdown table per record) and DIR/summary.json hold every record with the card, versions,
commit and the commands that made them.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

CHILD_ENV = dict(os.environ)  # the children measure with JAX's usual GPU memory; this parent only names the device,
os.environ["XLA_PYTHON_CLIENT_PREALLOCATE"] = "false"  # so it must not hold the 75 % of the GPU that JAX takes by default
import jax  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from eval import git_commit  # noqa: E402  (the repository's own record of the checkout)
STAGES = ("waves", "sim", "env", "landing", "train", "peer")
BATCHES = {"cpu": ["1", "16", "64"], "accelerator": ["1", "256", "1024", "4096", "16384"]}
THRESHOLDS_PCT = (85.0, 90.0)


def commands(stage: str, out: Path, batches: list[str], train_minutes: float) -> list[list[str]]:
    """The child processes of one stage (each writes the record named by its `--json` or `--out`)."""
    script = lambda name, *args: [sys.executable, str(ROOT / "bench" / name), *args]  # noqa: E731
    if stage == "waves":
        return [script("waves_bench.py", "--batches", *batches, "--json", str(out / "waves.json"))]
    if stage == "sim":
        return [script("sim_bench.py", "--batches", *batches, "--json", str(out / "sim.json"))]
    if stage == "env":
        return [script("sac_bench.py", "--envs", *batches, "--json", str(out / "env.json"))]
    if stage == "landing":
        return [script("landing_bench.py", "--batches", *batches, "--json", str(out / "landing.json"))]
    if stage == "train":
        return [[sys.executable, str(ROOT / "train.py"), "--agent", "stabiliser", "--sea", "mixed", "--quiet",
                 "--max-minutes", str(train_minutes), "--out", str(out / "train")]]
    if stage == "peer":
        return [script("brax_sac_peer.py", "--minutes", str(train_minutes), "--json", str(out / "peer.json"))]
    raise ValueError(f"unknown stage {stage!r}; choose from {', '.join(STAGES)}")


def record_path(stage: str, out: Path) -> Path:
    """The file whose presence marks the stage done."""
    return out / "train" / "policy.npz" if stage == "train" else out / f"{stage}.json"


def time_to_efficacy(metrics_csv: Path) -> dict[str, float | None]:
    """Wall seconds (compile included) at the first epoch whose training efficacy reaches each threshold."""
    rows = list(csv.DictReader(metrics_csv.open()))
    reached: dict[str, float | None] = {}
    for threshold in THRESHOLDS_PCT:
        hits = [float(r["wall_s"]) for r in rows if not math.isnan(float(r["efficacy_pct"]))
                and float(r["efficacy_pct"]) >= threshold]
        reached[f"wall_s_to_{threshold:g}pct"] = hits[0] if hits else None
    reached["final_efficacy_pct"] = float(rows[-1]["efficacy_pct"]) if rows else None
    reached["transitions"] = int(rows[-1]["env_steps"]) if rows else 0
    return reached


def markdown_tables(name: str, record: object) -> list[str]:
    """A markdown table for every list of flat dicts in a record (its scalars as one line above them)."""
    if not isinstance(record, dict):
        return []
    lines = [f"## {name}", ""]
    scalars = {k: v for k, v in record.items() if not isinstance(v, (dict, list))}
    if scalars:
        lines += [", ".join(f"{k} {v}" for k, v in scalars.items()), ""]
    for key, rows in record.items():
        if isinstance(rows, list) and rows and all(isinstance(r, dict) for r in rows):
            columns = list(dict.fromkeys(c for r in rows for c in r))
            fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
            lines += [f"{key}:", "", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
            lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in columns) + " |" for r in rows]
            lines.append("")
        elif isinstance(rows, dict):
            lines += [f"{key}: " + ", ".join(f"{k} {v}" for k, v in rows.items()), ""]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="record folder (default bench/results/run-<device kind>)")
    parser.add_argument("--stages", nargs="+", default=list(STAGES), choices=STAGES)
    parser.add_argument("--batches", nargs="+", help="batch sizes of the batched stages (default by device)")
    parser.add_argument("--train-minutes", type=float, default=3.0, help="training wall time of train and peer")
    args = parser.parse_args()
    device = jax.devices()[0]
    out = args.out or ROOT / "bench" / "results" / f"run-{device.device_kind.replace(' ', '-').lower()}"
    out.mkdir(parents=True, exist_ok=True)
    batches = args.batches or BATCHES["cpu" if device.platform == "cpu" else "accelerator"]
    done: dict[str, list[str]] = {}
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {"commands": {}}
    for stage in args.stages:
        if record_path(stage, out).exists():
            print(f"=== {stage}: recorded already ({record_path(stage, out)}), skipped", flush=True)
            continue
        stage_commands = commands(stage, out, batches, args.train_minutes)
        for cmd in stage_commands:
            print(f"=== {stage}: {' '.join(cmd)}", flush=True)
            status = subprocess.run(cmd, cwd=ROOT, env=CHILD_ENV).returncode
            if status != 0:
                print(f"=== {stage}: exit {status}; the other stages go on", flush=True)
        done[stage] = [" ".join(c) for c in stage_commands]
    summary["commands"].update(done)
    head, dirty = git_commit()
    summary.update(device=device.device_kind, platform=device.platform, jax=jax.__version__, commit=head, dirty=dirty,
                   python=sys.version.split()[0])
    records = {p.stem: json.loads(p.read_text()) for p in sorted(out.glob("*.json")) if p.name != "summary.json"}
    if (out / "train" / "metrics.csv").exists():
        records["train"] = time_to_efficacy(out / "train" / "metrics.csv")
    summary["records"] = records
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    lines = [f"# Benchmarks on {device.device_kind} ({device.platform}), jax {jax.__version__}, commit {summary['commit']}",
             ""]
    for name, record in records.items():
        lines += markdown_tables(name, record)
    (out / "summary.md").write_text("\n".join(lines))
    print(f"wrote {out / 'summary.md'} and {summary_path}")


if __name__ == "__main__":
    main()
