"""Summarise a `cargo bench --bench color` run as a Markdown table.

Reads criterion's estimates (target/criterion/**/new/estimates.json) and
prints, per kernel and size, the median time, the throughput and the ratio
to a plain copy of the same image (criterion group `copy/assign`).

    cargo bench --bench color && python benches/criterion_table.py > table.md
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

SIZES = {"640x480": 640 * 480, "1920x1080": 1920 * 1080}


def main(root: str = "target/criterion") -> int:
    rows: dict[str, dict[str, float]] = defaultdict(dict)
    for f in sorted(Path(root).glob("**/new/estimates.json")):
        bench = f.parent.parent
        size = bench.name
        if size not in SIZES:
            continue
        meta = json.loads((f.parent / "benchmark.json").read_text())
        name = meta["group_id"] + ("/" + meta["function_id"] if meta.get("function_id") else "")
        rows[name][size] = json.loads(f.read_text())["median"]["point_estimate"] / 1e3  # µs
    copy = rows.get("copy/assign", {})
    print("| kernel | " + " | ".join(f"{s} µs | {s} Mpx/s | {s} ×copy" for s in SIZES) + " |")
    print("|---|" + "---:|" * (3 * len(SIZES)))
    for name in sorted(rows, key=lambda n: (not n.startswith("copy"), n)):
        cells = []
        for s, px in SIZES.items():
            t = rows[name].get(s)
            if t is None:
                cells += ["—", "—", "—"]
                continue
            ratio = f"{t / copy[s]:.1f}" if s in copy else "—"
            cells += [f"{t:.1f}", f"{px / t:.0f}", ratio]
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
