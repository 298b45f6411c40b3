#!/usr/bin/env python3
"""Learning curves of IVG / SVG(0) runs side by side: episode return against environment
steps and wall time.

Example:
  python scripts/plot_learning_curves.py runs/ivg5_reach runs/svg0_reach --out curves.png
"""

from __future__ import annotations

import sys
from pathlib import Path

from diagrams.cli import positive_int, script_parser, writable_file
from learned_systems.ivg.training import plot_learning_curves


def main(argv=None) -> int:
    p = script_parser(__doc__)
    p.add_argument("runs", nargs="+", type=Path, help="run folders of scripts/train_ivg.py")
    p.add_argument("--out", type=writable_file, required=True, help="PNG to write")
    p.add_argument("--smooth", type=positive_int, default=20, help="episodes in the running mean")
    args = p.parse_args(argv)
    missing = [str(r) for r in args.runs if not (r / "episodes.csv").exists()]
    if missing:
        print(
            f"error: not IVG run folders (no episodes.csv): {', '.join(missing)}", file=sys.stderr
        )
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    print(plot_learning_curves(args.runs, args.out, args.smooth))
    return 0


if __name__ == "__main__":
    sys.exit(main())
