#!/usr/bin/env python3
"""Agreement between ngdf's shaking labels and the PyBullet reference's, grasp by grasp.

    python compare.py NAME OURS_DIR REFERENCE.csv [NAME OURS_DIR REFERENCE.csv ...]

OURS_DIR is an ngdf grasp table folder (grasps.parquet), REFERENCE.csv what shake.py wrote for
the same candidates. Prints one markdown row per object and one for all of them together:
n, agreement, Cohen's kappa, each simulator's positive rate, the failures by stage of each, and
per stage, of the grasps both simulators brought to it, the share on whose failing there they
agree.
"""

import csv
import sys

import pyarrow.parquet as pq

STAGES = ["close", "linear", "roll", "slow_linear"]


def kappa(a, b):
    n = len(a)
    if n == 0:
        return float("nan")
    po = sum(x == y for x, y in zip(a, b)) / n
    pa, pb = sum(a) / n, sum(b) / n
    pe = pa * pb + (1 - pa) * (1 - pb)
    return (po - pe) / (1 - pe) if pe < 1 else float("nan")


def load(ours_dir, ref_csv):
    t = pq.read_table(f"{ours_dir}/grasps.parquet").to_pydict()
    ours = {i: (bool(s), st or "") for i, s, st in zip(t["id"], t["success"], t["failed_stage"])}
    ref = {}
    with open(ref_csv) as fh:
        for row in csv.DictReader(fh):
            ref[int(row["id"])] = (row["success"] == "1", row["failed_stage"])
    ids = sorted(set(ours) & set(ref))
    return [(ours[i], ref[i]) for i in ids]


def row(name, pairs):
    a = [o[0] for o, _ in pairs]
    b = [r[0] for _, r in pairs]
    n = len(pairs)
    agree = sum(x == y for x, y in zip(a, b)) / max(n, 1)
    fails = lambda which, k: sum(1 for p in pairs if p[which][1] == k)
    stages = " / ".join(f"{fails(0, s)}:{fails(1, s)}" for s in STAGES)
    # Per stage: of the grasps both simulators brought to it, the share on whose failing there
    # they agree.
    per_stage = []
    for k, st in enumerate(STAGES):
        reached = [p for p in pairs if all(p[w][1] not in STAGES[:k] for w in (0, 1))]
        same = sum((p[0][1] == st) == (p[1][1] == st) for p in reached)
        per_stage.append(f"{same / len(reached):.2f}" if reached else "-")
    return (
        f"| {name} | {n} | {agree:.3f} | {kappa(a, b):.3f} | {sum(a) / max(n, 1):.3f} | {sum(b) / max(n, 1):.3f} "
        f"| {stages} | {' / '.join(per_stage)} |"
    )


def main():
    args = sys.argv[1:]
    if len(args) == 0 or len(args) % 3:
        sys.exit(__doc__)
    print(
        "| object | n | agreement | kappa | positive rate (ngdf) | positive rate (PyBullet) "
        "| failures ngdf:PyBullet (close / linear / roll / slow_linear) | agreement per stage |"
    )
    print("|---|---|---|---|---|---|---|---|")
    everything = []
    for k in range(0, len(args), 3):
        pairs = load(args[k + 1], args[k + 2])
        everything += pairs
        print(row(args[k], pairs))
    if len(args) > 3:
        print(row("all", everything))


if __name__ == "__main__":
    main()
