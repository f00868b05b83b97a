"""Reference Bjontegaard deltas for `tmqa rd` (dev-only): numpy's polyfit/polyint (the
cubic of VCEG-M33) and scipy's PchipInterpolator, and, when installed, the `bjontegaard`
package (PyPI) as a third opinion.

    python bench/rd/bd_reference.py                     # the unit test's fixture
    python bench/rd/bd_reference.py rd.csv A B [rd.json]  # a `tmqa rd` run: its Pareto
        fronts recomputed from its points (the CSV's, or the JSON's when given), the BD of
        B against A, and the difference to what `tmqa rd --json` (saved in rd.json) printed

BD-rate: log10(bytes) as a function of MOS, integrated over the overlapping MOS interval,
mean difference d, 100 (10^d - 1). BD-quality: MOS as a function of log10(bytes), over the
overlapping log-size interval, mean difference.
"""

import csv
import json
import sys

import numpy as np
from scipy.interpolate import PchipInterpolator

FIXTURE_ANCHOR = (
    [120_000, 210_000, 390_000, 700_000, 1_300_000],
    [1.8, 2.6, 3.3, 3.9, 4.3],
)
FIXTURE_TEST = (
    [90_000, 170_000, 260_000, 520_000, 1_000_000],
    [1.9, 2.8, 3.2, 4.0, 4.5],
)


def mean_difference(xa, ya, xt, yt, method):
    low, high = max(min(xa), min(xt)), min(max(xa), max(xt))
    if low >= high:
        return float("nan")  # the curves do not overlap on this axis
    if method == "cubic":
        pa, pt = np.polyint(np.polyfit(xa, ya, 3)), np.polyint(np.polyfit(xt, yt, 3))
        ia = np.polyval(pa, high) - np.polyval(pa, low)
        it = np.polyval(pt, high) - np.polyval(pt, low)
    else:
        oa, ot = np.argsort(xa), np.argsort(xt)
        ia = PchipInterpolator(np.asarray(xa)[oa], np.asarray(ya)[oa]).integrate(
            low, high
        )
        it = PchipInterpolator(np.asarray(xt)[ot], np.asarray(yt)[ot]).integrate(
            low, high
        )
    return (it - ia) / (high - low)


def delta(anchor, test, method):
    (ra, qa), (rt, qt) = anchor, test
    la, lt = np.log10(ra), np.log10(rt)
    rate = mean_difference(qa, la, qt, lt, method)
    quality = mean_difference(la, qa, lt, qt, method)
    return 100.0 * (10.0**rate - 1.0), quality


def package_delta(anchor, test, method):
    try:
        import bjontegaard
    except ImportError:
        return None
    (ra, qa), (rt, qt) = anchor, test
    options = {"method": method, "require_matching_points": False, "min_overlap": 0}
    return (
        bjontegaard.bd_rate(ra, qa, rt, qt, **options),
        bjontegaard.bd_psnr(ra, qa, rt, qt, **options),
    )


def pareto_front(points):
    """(bytes, mos) points no other point beats: as small or smaller and as good or
    better, and strictly one of the two; sorted by bytes."""
    front = [
        p
        for p in points
        if not any(
            q[0] <= p[0] and q[1] >= p[1] and (q[0] < p[0] or q[1] > p[1])
            for q in points
        )
    ]
    front = sorted(set(front))
    return [b for b, _ in front], [m for _, m in front]


def report(anchor, test):
    for method in ("cubic", "pchip"):
        rate, quality = delta(anchor, test, method)
        line = f"{method}: BD-rate {rate:.12f} %  BD-quality {quality:.12f}"
        package = package_delta(anchor, test, method)
        if package is not None:
            line += f"  (bjontegaard package: {package[0]:.12f} %, {package[1]:.12f})"
        print(line)


def main():
    if len(sys.argv) == 1:
        report(FIXTURE_ANCHOR, FIXTURE_TEST)
        return
    path, a, b = sys.argv[1:4]
    if len(sys.argv) > 4:
        # The JSON's points carry the MOS at full precision, the CSV's at 6 decimals.
        with open(sys.argv[4]) as f:
            rows = json.load(f)["points"]
    else:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    series = {}
    for row in rows:
        series.setdefault(row["series"], []).append(
            (float(row["bytes"]), float(row["mos"]))
        )
    anchor, test = pareto_front(series[a]), pareto_front(series[b])
    print(f"{a}: {len(anchor[0])} points on the front; {b}: {len(test[0])}")
    report(anchor, test)
    if len(sys.argv) > 4:
        with open(sys.argv[4]) as f:
            bd = json.load(f)["bd"]
        reference = dict(
            zip(("rate_percent", "quality"), delta(anchor, test, bd["method"]))
        )
        for key, want in reference.items():
            got = bd[key]
            if got is None:
                agree = "agrees (both n/a)" if np.isnan(want) else "DIFFERS"
                print(f"tmqa rd ({bd['method']}) {key}: n/a, reference {want}: {agree}")
            else:
                print(
                    f"tmqa rd ({bd['method']}) {key}: {got:.12f}, reference {want:.12f}, difference {abs(got - want):.2e}"
                )


if __name__ == "__main__":
    main()
