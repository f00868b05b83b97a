#!/usr/bin/env python3
"""`tmqa analyze`'s ANOVA against statsmodels (dev script; not needed by the tests).

  analyze_vs_statsmodels.py [--tmqa PATH] [--write-golden]

For the synthetic table of crates/tmqa-analysis/tests/golden/synthetic.csv (made by the test
`the_synthetic_table_is_the_one_statsmodels_saw`) and the paper's MOS table
(../shared/data/tmqa/tmqa_mos.csv, quality mos_raw_1to5), with and without the source model
as a factor: fits `quality ~ (C(lod) + C(qp) + C(qt) + C(ts) + C(tq))**2 [+ C(model)]` with
statsmodels' ols, takes `anova_lm(fit, typ=2)`, runs `tmqa analyze --json [--source-factor]`
on the same table and prints each model's largest relative difference of sum_sq, F and p and
the wall time of both. --write-golden writes statsmodels' numbers to
crates/tmqa-analysis/tests/golden/anova_{synthetic,tmqa_mos}.json, which the tests check.

Needs pandas, scipy and statsmodels, e.g. python3 -m venv /tmp/venv-analysis &&
/tmp/venv-analysis/bin/pip install statsmodels pandas scipy, then
/tmp/venv-analysis/bin/python bench/analyze_vs_statsmodels.py --write-golden
"""
import argparse
import json
import os
import subprocess
import tempfile
import time

import pandas as pd
import scipy
import statsmodels
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
GOLDEN = os.path.join(REPO, "crates/tmqa-analysis/tests/golden")
PARAMETERS = ["lod", "qp", "qt", "ts", "tq"]
TABLES = [
    ("synthetic", os.path.join(GOLDEN, "synthetic.csv"), "quality"),
    ("tmqa_mos", os.path.join(REPO, "../shared/data/tmqa/tmqa_mos.csv"), "mos_raw_1to5"),
]


def tmqa_name(term):
    """statsmodels' `C(lod):C(qp)` is tmqa's `lod:qp`, `C(model)` its `source`."""
    names = [t[2:-1] for t in term.split(":")]
    return ":".join("source" if n == "model" else n for n in names)


def statsmodels_anova(frame, quality, source):
    formula = f"{quality} ~ ({' + '.join(f'C({p})' for p in PARAMETERS)})**2"
    if source:
        formula += " + C(model)"
    start = time.perf_counter()
    table = anova_lm(smf.ols(formula, data=frame).fit(), typ=2)
    seconds = time.perf_counter() - start
    terms = {}
    for term, row in table.iterrows():
        if term == "Residual":
            continue
        terms[tmqa_name(term)] = {
            "df": int(round(row["df"])),
            "sum_sq": float(row["sum_sq"]),
            "F": float(row["F"]),
            "p": float(row["PR(>F)"]),
        }
    residual = table.loc["Residual"]
    model = {
        "formula": formula,
        "terms": terms,
        "residual": {"df": int(round(residual["df"])), "sum_sq": float(residual["sum_sq"])},
    }
    return model, seconds


def tmqa_anova(tmqa, table, quality, source):
    with tempfile.TemporaryDirectory() as out:
        command = [tmqa, "analyze", table, "--quality", quality, "--direction",
                   "higher-is-better", "-o", out, "--json"]
        if source:
            command.append("--source-factor")
        start = time.perf_counter()
        result = subprocess.run(command, check=True, capture_output=True, text=True)
        seconds = time.perf_counter() - start
    anova = json.loads(result.stdout)["analysis"]["anova"]
    return {e["term"]: e for e in anova["effects"]}, anova, seconds


def relative(a, b):
    return 0.0 if a == b else abs(a - b) / max(abs(b), 1e-300)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tmqa", default=os.path.join(REPO, "target/release/tmqa"))
    parser.add_argument("--write-golden", action="store_true")
    args = parser.parse_args()
    print(f"statsmodels {statsmodels.__version__}, scipy {scipy.__version__}, pandas {pd.__version__}")
    for name, path, quality in TABLES:
        if not os.path.isfile(path):
            print(f"{name}: skipped, {path} is absent")
            continue
        frame = pd.read_csv(path)
        models = {}
        for source in (False, True):
            key = "parameters+source" if source else "parameters"
            model, sm_seconds = statsmodels_anova(frame, quality, source)
            models[key] = model
            if not os.access(args.tmqa, os.X_OK):
                print(f"{name:9} {key:18} statsmodels {sm_seconds:.2f} s; no tmqa at {args.tmqa}: not compared")
                continue
            ours, anova, our_seconds = tmqa_anova(args.tmqa, path, quality, source)
            worst = {"sum_sq": 0.0, "F": 0.0, "p": 0.0}
            for term, want in model["terms"].items():
                got = ours[term]
                assert got["df"] == want["df"], (term, got["df"], want["df"])
                for k, ours_key in (("sum_sq", "sum_sq"), ("F", "f"), ("p", "p")):
                    if k == "p" and want[k] < 1e-290:
                        continue
                    worst[k] = max(worst[k], relative(got[ours_key], want[k]))
            res = relative(anova["residual_sum_sq"], model["residual"]["sum_sq"])
            print(f"{name:9} {key:18} n={len(frame)} terms={len(model['terms'])}: max relative "
                  f"difference sum_sq {worst['sum_sq']:.2e}, F {worst['F']:.2e}, p {worst['p']:.2e}, "
                  f"residual SS {res:.2e}; statsmodels {sm_seconds:.2f} s (fit + anova_lm), "
                  f"tmqa analyze {our_seconds:.2f} s (whole command with report)")
        if args.write_golden:
            golden = {
                "command": "/tmp/venv-analysis/bin/python bench/analyze_vs_statsmodels.py --write-golden",
                "versions": {"statsmodels": statsmodels.__version__, "scipy": scipy.__version__,
                             "pandas": pd.__version__},
                "table": os.path.relpath(path, REPO),
                "quality": quality,
                "sum_of_squares": "anova_lm(ols(formula).fit(), typ=2)",
                "models": models,
            }
            out = os.path.join(GOLDEN, f"anova_{name}.json")
            with open(out, "w") as f:
                json.dump(golden, f, indent=1)
                f.write("\n")
            print(f"wrote {out}")


if __name__ == "__main__":
    main()
