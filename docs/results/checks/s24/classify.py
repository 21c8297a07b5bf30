"""Sort the collisions of collisions.txt by what the drone was doing in the last second before
the hit (its last 10 decision steps).

    python docs/results/checks/s24/classify.py docs/results/checks/s24/collisions.txt

A hit with a track older than 0.5 s at the last step is *stale track* (*never seen* if the drone
never detected the obstacle); otherwise *reverted* when at least 3 of the 10 plans were reverted
by deconfliction (CONFLICT), *kept* when at least 3 decisions found no feasible candidate and kept
the committed plan, and *committed* when the drone flew plans that it had committed.
"""

import sys
from collections import Counter

cell, kinds = None, Counter()
for block in open(sys.argv[1]).read().split("\n== ")[1:]:
    cell = block.split(" (")[0]
    for part in block.split("seed ")[1:]:
        lines = part.strip().splitlines()
        seed = lines[0].split(":")[0]
        if "no drone-obstacle collision" in lines[0]:
            kind, detail = "none when flown again", ""
        else:
            rows = [line.split() for line in lines[2:]]
            last = rows[-10:]
            reverted = sum(r[4] == "CONFLICT" for r in last)
            kept = sum(r[-1] == "yes" for r in last)
            age, err = float(rows[-1][1]), float(rows[-1][2])
            if age > 0.5:
                kind = "never seen" if age == float("inf") else "stale track"
            elif reverted >= 3:
                kind = "reverted"
            elif kept >= 3:
                kind = "kept"
            else:
                kind = "committed"
            detail = (
                f"age {age:4.2f} s, prediction error {err:4.2f} m; last 1 s: {reverted} reverted, {kept} kept"
            )
        kinds[cell, kind] += 1
        print(f"{cell:16s} {seed:>6s}  {kind:22s} {detail}")
print()
for (cell, kind), n in sorted(kinds.items()):
    print(f"{cell:16s} {kind:22s} {n}")
