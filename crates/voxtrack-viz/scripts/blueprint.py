#!/usr/bin/env python3
"""Writes a rerun blueprint (.rbl) laying out a voxtrack recording: the 3D scene, two camera
views with their masks, and the per-stage timings.

    python3 crates/voxtrack-viz/scripts/blueprint.py OUT.rbl [CAMERA ...]

Open with `rerun FILE.rrd OUT.rbl`. Cameras default to the synthetic rig's cam00 and cam01.
"""
import sys

import rerun.blueprint as rrb


def main(path: str, cameras: list[str]) -> None:
    views = [rrb.Spatial2DView(origin=f"/world/cameras/{c}/image", name=c) for c in cameras]
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="voxtrack 3D"),
            rrb.Vertical(
                *views,
                rrb.TimeSeriesView(origin="/timings", name="timings (ms)"),
            ),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )
    blueprint.save("voxtrack", path)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:] or ["cam00", "cam01"])
