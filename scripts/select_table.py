"""Successes per terrain of each checkpoint in an ``rl.select`` JSON (``--out``), as a Markdown table:
python scripts/select_table.py select.json [more.json ...]"""

from __future__ import annotations

import json
import sys
from collections import Counter


def main(paths: list[str]) -> int:
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    terrains: list[str] = []
    rows: list[tuple[str, Counter, Counter]] = []
    for path in paths:
        with open(path) as f:
            results = json.load(f)["results"]
        for checkpoint, episodes in results.items():
            won, total = Counter(), Counter()
            for e in episodes:
                if e["terrain"] not in terrains:
                    terrains.append(e["terrain"])
                total[e["terrain"]] += 1
                won[e["terrain"]] += bool(e["success"])
            rows.append((checkpoint, won, total))
    print("| checkpoint | " + " | ".join(terrains) + " | all |")
    print("|---|" + "---|" * (len(terrains) + 1))
    for checkpoint, won, total in rows:
        cells = [f"{won[t]}/{total[t]}" if total[t] else "-" for t in terrains]
        print(f"| {checkpoint} | " + " | ".join(cells) + f" | {sum(won.values())}/{sum(total.values())} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
