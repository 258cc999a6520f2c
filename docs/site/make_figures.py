"""Write the user guide's pictures into docs/site/_generated/.

The pictures are the demo's (``chromaseg.cli.demo.run_demo``): the three
pipelines on photos shipped by scikit-image or on inputs made from them
(see each guide page), so that the documentation shows what the installed
package computes. Run by ``scripts/build-docs`` before Sphinx.

Usage::

    python docs/site/make_figures.py [OUTPUT]   # default docs/site/_generated
"""

from __future__ import annotations

import sys
from pathlib import Path

from chromaseg.cli.demo import run_demo


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent / "_generated"
    lines: list[str] = []
    run_demo(out, log=lines.append)
    (out / "demo-output.txt").write_text("\n".join(lines) + "\n")
    print(f"make_figures: wrote the guide's pictures to {out}")


if __name__ == "__main__":
    main()
