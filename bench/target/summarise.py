"""The table of bench/target/run.sh: for each model and target, the smallest setting of the
exhaustive grid that meets it (same margin as the search) beside what tmqa target chose, with
sizes, evaluations and times."""

import csv
import json
import sys
from pathlib import Path

TARGETS = ["4.0", "4.5", "4.8", "4.8_margin0"]


def main(out: Path) -> None:
    print("| model | target + margin | exhaustive: smallest | flags | tmqa target | flags | size vs exhaustive | evaluations (target / grid) | time s (target / grid) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for grid_csv in sorted(out.glob("*_grid.csv")):
        name = grid_csv.name[: -len("_grid.csv")]
        with grid_csv.open() as f:
            rows = [r for r in csv.DictReader(f)]
        grid = json.loads((out / f"{name}_exhaustive.json").read_text())
        for t in TARGETS:
            search = json.loads((out / f"{name}_mos{t}.json").read_text())
            goal = search["goal"]["mos"]
            need = goal["mos"] + goal["margin"]
            meeting = [r for r in rows if float(r["mos"]) >= need]
            best = min(meeting, key=lambda r: int(r["bytes"])) if meeting else None
            chosen = search["chosen"]
            if best is None and chosen is None:
                sizes = "none meets it | | none | | both agree"
            elif best is None or chosen is None:
                sizes = f"{best and best['bytes']} | | {chosen and chosen['bytes']} | | DISAGREE"
            else:
                gap = 100.0 * (chosen["bytes"] / int(best["bytes"]) - 1.0)
                sizes = (
                    f"{int(best['bytes'])} (MOS {float(best['mos']):.3f}) | `{best['flags'].replace(';', ',')}` | "
                    f"{chosen['bytes']} (MOS {chosen['mos']:.3f}) | `{chosen['flags']}` | {gap:+.1f}%"
                )
            print(
                f"| {name} | {goal['mos']} + {goal['margin']} = {need:.1f} | {sizes} | {search['evaluations']} / {grid['evaluations']} | "
                f"{search['seconds']:.1f} / {grid['seconds']:.0f} |"
            )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
