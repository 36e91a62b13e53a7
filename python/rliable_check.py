"""Cross-checks the statistics of docs/table5.md against the `rliable` package (Agarwal et al.,
NeurIPS 2021) on the same numbers: the committed runs' per-track gym scores (docs/runs/). For
every row, the interquartile mean and its stratified bootstrap interval, and the probability of
improvement over the sensor baseline with its interval, as rliable computes them, beside what
the Rust report printed. Point estimates must agree to the printed digit; interval ends, drawn
by two different random generators, to within a tenth of the interval's width (plus the printed
rounding). Writes docs/bench/rliable-check.json and exits 1 on any mismatch.

    make rliable-check    # installs rliable into target/rliable/venv, then runs this
"""

import json
import pathlib
import re
import sys

import numpy as np
from rliable import library as rly
from rliable import metrics

ROOT = pathlib.Path(__file__).resolve().parent.parent
RUNS = ROOT / "docs" / "runs"
BASELINE = "sensor"


def scores(key):
    """The [seed][track] gym scores of row `key`: seeds 0, 1, … while their record exists."""
    rows = []
    while (RUNS / f"{key}-seed{len(rows)}.json").exists():
        record = json.loads((RUNS / f"{key}-seed{len(rows)}.json").read_text())
        rows.append([e["gym_score"] for e in record["eval"]["per_episode"]])
    tracks = min(len(r) for r in rows)
    return np.array([r[:tracks] for r in rows])


def printed():
    """Row label → (IQM, lo, hi, P or None, lo, hi) from docs/table5.md's per-seed table."""
    out = {}
    number = r"(-?[\d.]+) \[(-?[\d.]+), (-?[\d.]+)\]"
    for line in (ROOT / "docs" / "table5.md").read_text().splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) != 5 or not re.fullmatch(number, cells[2]):
            continue
        iqm = [float(x) for x in re.fullmatch(number, cells[2]).groups()]
        p = re.fullmatch(number, cells[4])
        out[cells[0]] = (iqm, [float(x) for x in p.groups()] if p else None)
    return out


def close(ours, theirs, digits):
    point, lo, hi = ours
    t_point, t_lo, t_hi = theirs
    rounding = 0.5 * 10 ** -digits + 1e-9
    slack = 0.1 * abs(t_hi - t_lo) + rounding
    return abs(point - t_point) <= rounding and abs(lo - t_lo) <= slack and abs(hi - t_hi) <= slack


def main():
    report = printed()
    # The rows in table5.md's order, matched to their keys by that order.
    keys = ["cnn", "sensor", "bootstrap", "multistage", "ensemble", "ensemble-td3",
            "ensemble-learned", "ensemble-td3-lookahead", "laps"]
    rows = list(report.items())
    assert len(rows) == len(keys), (len(rows), keys)
    baseline = scores(BASELINE)
    results, bad = [], []
    for key, (label, (iqm, improvement)) in zip(keys, rows):
        s = scores(key)
        point, ci = rly.get_interval_estimates({key: s}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=2000)
        theirs = [float(np.ravel(point[key])[0]), *(float(v) for v in np.ravel(ci[key]))]
        entry = {"row": label, "key": key, "seeds": int(s.shape[0]), "iqm_rust": iqm, "iqm_rliable": theirs}
        ok = close(iqm, theirs, 1)
        if improvement is not None:
            pair = f"{key},{BASELINE}"
            p_point, p_ci = rly.get_interval_estimates(
                {pair: (s, baseline)}, metrics.probability_of_improvement, reps=2000)
            p_theirs = [float(np.ravel(p_point[pair])[0]), *(float(v) for v in np.ravel(p_ci[pair]))]
            entry.update({"improvement_rust": improvement, "improvement_rliable": p_theirs})
            ok = ok and close(improvement, p_theirs, 2)
        entry["agrees"] = ok
        results.append(entry)
        if not ok:
            bad.append(key)
        print(f"{key:24} IQM rust {iqm} rliable {[round(x, 1) for x in theirs]} {'ok' if ok else 'MISMATCH'}")
    out = ROOT / "docs" / "bench" / "rliable-check.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"reps": 2000, "rows": results}, indent=1) + "\n")
    if bad:
        print(f"rliable disagrees on: {', '.join(bad)}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
