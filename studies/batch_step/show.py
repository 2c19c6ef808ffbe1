"""Print the eval JSONs of studies/batch_step (out/batch_step/*.json) as one table."""

import json
import sys
from pathlib import Path

for path in sorted(Path(sys.argv[1] if len(sys.argv) > 1 else "out/batch_step").glob("*.json")):
    d = json.loads(path.read_text())
    cells = [f"{r['goals_for']}:{r['goals_against']} {r['goal_diff_per_match']:+.2f} "
             f"[{r['goal_diff_ci95'][0]:+.2f}, {r['goal_diff_ci95'][1]:+.2f}]"
             for r in d["opponents"].values()]
    print(f"| {path.stem} | " + " | ".join(cells) + " |")
