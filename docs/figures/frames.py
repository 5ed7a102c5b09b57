"""A docs picture of rendered frames, each with the detector's ROI enlarged
under it, the ray-cast truth of every beam and the detector's dots
(:func:`slsim.scoring.figures.frames_figure`).

    slsim render scenes/lunar_polar_day.yaml -o out/fig/lunar_polar_day --expose
    slsim render scenes/lunar_polar_night.yaml -o out/fig/lunar_polar_night --expose
    python docs/figures/frames.py out/fig/lunar_polar_day out/fig/lunar_polar_night docs/lunar_day_night.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slsim.scoring.figures import frames_figure, render_frame_panel


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="slsim render --expose folders, one per panel")
    parser.add_argument("out", type=Path, help="the PNG to write")
    parser.add_argument("--threshold-dn", type=float, default=50.0, help="the detector's threshold (DN)")
    args = parser.parse_args(argv)
    panels = [render_frame_panel(folder, threshold_dn=args.threshold_dn) for folder in args.folders]
    print(frames_figure(panels, args.out))


if __name__ == "__main__":
    main()
