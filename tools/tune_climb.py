#!/usr/bin/env python3
"""Random search over the climbing gait's parameters (`configs/gait/climb.yaml`).

By default, two stages (docs/results/README.md has the searches behind the tuned values in
`configs/gait/climb.yaml`):

1. ``--samples`` random configurations, each parameter drawn from its list in ``SPACE``
   (the others keep their `configs/` values), climb the rises of ``--rises`` (nominal
   robot); each line of the output names the rises climbed;
2. the ``--top`` configurations that climb the most rises (then the least energy per metre
   at 1 h_t) are climbed again at ``--dr`` robots drawn as the environments' domain
   randomisation draws them (masses and motor constants within ±10 %, friction within ±20 %)
   at 1, 1.3 and 1.5 h_t, and their success counts printed.

With ``--around '{"body_height_m": 0.28, ...}'`` step 1 instead tries every one-parameter change
of that configuration (the neighbours of a finalist), and step 2 takes the best of them.

With ``--hill '{...}'`` (the search behind the ``step_up`` values) a coordinate search runs
from that configuration instead: every one-parameter change is climbed, a change that raises
the score is kept, and the search repeats until none does. The score is 2 × the clean nominal
climbs of ``--rises``, plus the clean climbs of ``--dr`` randomised robots at 1 h_t, plus half
of theirs at 2 h_t; a climb is clean if it succeeds with a margin above 0.003 m and no body
contact.

Each climb is `cargo run --release --example climb` on a copy of `configs/` in a temporary
folder (``CRICKET_GYM_CONFIG_DIR``), two at a time. Results go to ``--out`` as JSON lines.

    cargo build --release --example climb
    python tools/tune_climb.py --samples 150 --seed 2 --out /tmp/tune.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
CLIMB = ROOT / "target" / "release" / "examples" / "climb"

#: The values tried for each parameter (`step_up.` names a key of the `step_up` mapping).
SPACE: dict[str, list] = {
    "rear_first": [False, True],
    "front_lift_margin_m": [0.0, 0.01, 0.02, 0.03, 0.05],
    "max_side_shift_m": [0.05, 0.08, 0.12],
    "clearance_m": [0.04, 0.05, 0.07, 0.09],
    "body_height_m": [0.22, 0.24, 0.26, 0.27, 0.28, 0.30],
    "lift_margin_m": [0.03, 0.06],
    "min_foot_gap_m": [0.6, 0.66, 0.72],
    "max_span_m": [1.1, 1.2, 1.3],
    "step_up.body_height_m": [0.20, 0.22, 0.24, 0.25, 0.26, 0.27, 0.28, 0.29],
    "step_up.lift_margin_m": [0.0, 0.005, 0.01, 0.015, 0.02],
    "step_up.max_side_shift_m": [0.07, 0.10, 0.12, 0.15, 0.18],
    "step_up.body_ahead_m": [0.08, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20],
    "step_up.front_reach_m": [0.26, 0.28, 0.30, 0.33, 0.35, 0.38, 0.40, 0.45],
    "step_up.foot_y_m": [0.18, 0.20, 0.21, 0.23, 0.25, 0.27],
}
# (Each list holds every value the searches behind configs/gait/climb.yaml tried.)

LINE = re.compile(
    r"rise ([\d.]+): success (\w+) .*? t ([\d.]+)s E [\d.]+ J E/m ([\d.]+) margin (-?[\d.]+)"
    r" bodyc (\d+)"
)


def write_config(changes: dict, folder: Path) -> None:
    """A copy of `configs/` in `folder` with `changes` applied to `gait/climb.yaml`."""
    shutil.copytree(ROOT / "configs", folder, dirs_exist_ok=True)
    path = folder / "gait" / "climb.yaml"
    data = yaml.safe_load(path.read_text())
    for key, value in changes.items():
        if key.startswith("step_up."):
            data["step_up"][key.split(".", 1)[1]] = value
        else:
            data[key] = value
    path.write_text(yaml.safe_dump(data))


def climb(folder: Path, rises: list[float], scales=(1.0, 1.0, 1.0)) -> list[dict]:
    """Climb each rise once with the configs in `folder` and robot scales (mass, friction,
    motor); one dict per rise: rise_ht, success, time_s, energy_per_m, clean (success with a
    margin above 0.003 m and no body contact)."""
    env = dict(
        os.environ,
        CRICKET_GYM_CONFIG_DIR=str(folder),
        CRICKET_CLIMB_SCALES=" ".join(str(s) for s in scales),
    )
    out = subprocess.run(
        [str(CLIMB), *map(str, rises)], env=env, capture_output=True, text=True, check=False
    ).stdout
    return [
        {
            "rise_ht": float(m[1]),
            "success": m[2] == "true",
            "time_s": float(m[3]),
            "energy_per_m": float(m[4]),
            "clean": m[2] == "true" and float(m[5]) > 0.003 and m[6] == "0",
        }
        for m in LINE.finditer(out)
    ]


def draw_robots(rng: random.Random, n: int) -> list[tuple[float, float, float]]:
    """`n` robots' (mass, friction, motor) scales, drawn as the environments' domain
    randomisation draws them (masses and motor constants within ±10 %, friction within ±20 %)."""
    return [(rng.uniform(0.9, 1.1), rng.uniform(0.8, 1.2), rng.uniform(0.9, 1.1)) for _ in range(n)]


def hill(start: dict, rises: list[float], robots: list, pool, out, tmp: Path) -> dict:
    """The ``--hill`` coordinate search from `start` (see the module doc); the best found."""
    n = [0]

    def score(config: dict) -> tuple[float, tuple]:
        n[0] += 1
        folder = tmp / f"h{n[0]}"
        write_config(config, folder)
        jobs = [(None, rises)] + [(r, [1.0, 2.0]) for r in robots]
        runs = list(pool.map(lambda j: climb(folder, j[1], j[0] or (1.0, 1.0, 1.0)), jobs))
        nom = sum(r["clean"] for r in runs[0])
        at = {
            h: sum(r["clean"] for rr in runs[1:] for r in rr if r["rise_ht"] == h) for h in (1, 2)
        }
        return 2 * nom + at[1] + 0.5 * at[2], (nom, at[1], at[2])

    best, parts = score(start)
    print(f"start {best} (nominal, at 1 h_t, at 2 h_t: {parts}) {start}", flush=True)
    seen = {json.dumps(start, sort_keys=True)}
    improved = True
    while improved:
        improved = False
        for k, values in SPACE.items():
            for v in values:
                config = {**start, k: v}
                key = json.dumps(config, sort_keys=True)
                if key in seen:
                    continue
                seen.add(key)
                s, parts = score(config)
                out.write(json.dumps({"config": config, "score": s, "parts": parts}) + "\n")
                print(f"{s:5.1f} {parts} {k}={v}", flush=True)
                if s > best:
                    best, start, improved = s, config, True
                    print(f"best {best}: {start}", flush=True)
    return start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rises", type=float, nargs="+", default=[1.0, 1.5, 2.0, 2.5, 3.0])
    parser.add_argument("--top", type=int, default=5)
    parser.add_argument("--dr", type=int, default=20, help="randomised robots per finalist")
    parser.add_argument("--out", type=Path, default=Path("tune_climb.jsonl"))
    parser.add_argument("--around", type=json.loads, help="a configuration (JSON mapping)")
    parser.add_argument("--hill", type=json.loads, help="a configuration (JSON mapping)")
    args = parser.parse_args()
    if not CLIMB.exists():
        parser.error(f"{CLIMB} is missing: run `cargo build --release --example climb` first")
    rng = random.Random(args.seed)
    for name, given in (("--around", args.around), ("--hill", args.hill)):
        unknown = sorted(set(given or {}) - set(SPACE))
        if unknown:
            parser.error(f"{name}: unknown parameters {unknown}; expected some of {list(SPACE)}")
    if args.hill is not None:
        robots = draw_robots(rng, args.dr)
        tmp = Path(tempfile.mkdtemp(prefix="tune_climb_"))
        with ThreadPoolExecutor(2) as pool, args.out.open("w") as out:
            print("final:", hill(args.hill, args.rises, robots, pool, out, tmp))
        shutil.rmtree(tmp, ignore_errors=True)
        return
    if args.around is not None:
        configs = [dict(args.around)] + [
            {**args.around, k: v}
            for k, values in SPACE.items()
            for v in values
            if v != args.around.get(k)
        ]
    else:
        configs = [{k: rng.choice(v) for k, v in SPACE.items()} for _ in range(args.samples)]
    tmp = Path(tempfile.mkdtemp(prefix="tune_climb_"))

    def nominal(i: int) -> dict:
        folder = tmp / f"c{i}"
        write_config(configs[i], folder)
        return {"config": configs[i], "nominal": climb(folder, args.rises)}

    rows = []
    with ThreadPoolExecutor(2) as pool, args.out.open("w") as out:
        for row in pool.map(nominal, range(len(configs))):
            rows.append(row)
            out.write(json.dumps(row) + "\n")
            print("climbed", [r["rise_ht"] for r in row["nominal"] if r["success"]], flush=True)

        def score(row: dict) -> tuple:
            ok = [r for r in row["nominal"] if r["success"]]
            at_1 = [r["energy_per_m"] for r in ok if r["rise_ht"] == 1.0]
            return (-len(ok), at_1[0] if at_1 else float("inf"))

        robots = draw_robots(rng, args.dr)
        for k, row in enumerate(sorted(rows, key=score)[: args.top]):
            folder = tmp / f"top{k}"
            write_config(row["config"], folder)
            runs = list(pool.map(lambda s, f=folder: climb(f, [1.0, 1.3, 1.5], s), robots))
            counts = {
                r: sum(c["success"] for rr in runs for c in rr if c["rise_ht"] == r)
                for r in (1.0, 1.3, 1.5)
            }
            out.write(json.dumps({"config": row["config"], "randomised_successes": counts}) + "\n")
            print(f"finalist {k}: {row['config']}\n  of {args.dr} randomised robots: {counts}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
