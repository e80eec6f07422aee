"""Summarize the shaping.py logs beside this file: per setting and seed, the best and mean fraction seated over the iterations, and the first iteration at 90 %."""

import re
import sys
from collections import defaultdict
from pathlib import Path

logs = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent / "logs")
table: dict[str, dict[int, list[float]]] = defaultdict(dict)
per_iteration: dict[str, int] = {}  # rollouts per iteration, N: the rollout lines under each "it" line
for f in sorted(logs.glob("*-s[0-9].log")):
    name, seed = re.fullmatch(r"(.*)-s(\d)\.log", f.name).groups()
    lines = f.read_text().splitlines()
    table[name][int(seed)] = [float(line.split()[5]) for line in lines if line.startswith("it ")]
    per_iteration[name] = sum(line.startswith("   d") for line in lines) // len(table[name][int(seed)])
print("| setting | best seated, seeds 0 / 1 / 2 | mean seated over the iterations | iterations at >= 0.6 | first 90 % (rollouts) |")
print("|---|---|---|---|---|")
for name, seeds in table.items():
    runs = [seeds[s] for s in sorted(seeds)]
    first = [next(((i + 1) * per_iteration[name] for i, v in enumerate(r) if v >= 0.9), None) for r in runs]
    print(
        f"| {name} | {' / '.join(f'{max(r):.1f}' for r in runs)} | {' / '.join(f'{sum(r) / len(r):.2f}' for r in runs)}"
        f" | {' / '.join(str(sum(v >= 0.6 for v in r)) for r in runs)} | {' / '.join('-' if f is None else str(f) for f in first)} |"
    )
