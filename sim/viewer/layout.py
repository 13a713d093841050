"""The Foxglove layout shipped with heeltoe, made with the SDK's layout types.

``heeltoe_layout.json`` (next to this module, :data:`LAYOUT_PATH`) is :func:`layout` as JSON;
``python -m sim.viewer.layout [OUT.json]`` writes it again. It arranges:

- a 3D panel following the robot's base (``base_link``, position only) with the static scene
  (``/scene``) and the markers (``/scene/markers``: ZMPs, CoM, push arrow);
- plots of each foot's ZMP x in its sole frame, reference (dashed) and measured
  (``/ts.zmp_*_ref_foot[0]``, ``/ts.zmp_*_meas_foot[0]``);
- the weight ratio of each foot, reference and measured (``/ts.w_*_ref``, ``/ts.w_*_meas``);
- the base speed (``/sim/state.qvel[0]``, the free joint's world-frame x velocity) with the
  reference and measured CoM x velocity (``/ts.com_vel_*[0]``).

In Foxglove: Layouts menu > Import from file... > this file.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from foxglove.layouts import Layout, PlotPanel

LAYOUT_PATH = Path(__file__).with_name("heeltoe_layout.json")
#: The body the 3D panel follows.
FOLLOW_FRAME = "base_link"
RIGHT, LEFT = "#d62728", "#1f77b4"


def _plot(title: str, ylabel: str, series: Sequence[tuple[str, str, str, bool]]) -> PlotPanel:
    """A time plot: ``series`` of (message path, label, colour, dashed)."""
    import foxglove.layouts as fl

    return fl.PlotPanel(
        title=title,
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(
                    value=value,
                    label=label,
                    color=color,
                    enabled=True,
                    line_style="dashed" if dashed else "solid",
                    timestamp_method="receiveTime",
                )  # fmt: skip
                for value, label, color, dashed in series
            ],
            show_legend=True,
            legend_display="floating",
            x_axis_val="timestamp",
            is_synced=True,
            y_axis_label=ylabel,
        ),
    )


def layout() -> Layout:
    """The layout (``foxglove.layouts.Layout``)."""
    import foxglove.layouts as fl

    scene = fl.ThreeDeePanel(
        title="robot and scene",
        config=fl.ThreeDeeConfig(
            follow_tf=FOLLOW_FRAME,
            follow_mode="follow-position",
            camera_state=fl.ThreeDeeCameraState(
                distance=3.5,
                phi=70.0,
                theta_offset=90.0,
                perspective=True,
                target_offset=(0.0, 0.0, 0.0),
            ),  # fmt: skip
            topics={
                "/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                "/scene/markers": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            },
        ),
    )
    zmp = [
        _plot(
            f"{foot} foot: ZMP x in its sole frame",
            "m",
            [
                (f"/ts.zmp_{s}_ref_foot[0]", "reference", "#000000", True),
                (f"/ts.zmp_{s}_meas_foot[0]", "measured", color, False),
            ],
        )
        for foot, s, color in (("right", "r", RIGHT), ("left", "l", LEFT))
    ]
    weights = _plot(
        "weight ratio",
        "1",
        [
            ("/ts.w_r_ref", "right reference", RIGHT, True),
            ("/ts.w_r_meas", "right measured", RIGHT, False),
            ("/ts.w_l_ref", "left reference", LEFT, True),
            ("/ts.w_l_meas", "left measured", LEFT, False),
        ],
    )
    speed = _plot(
        "base speed",
        "m/s",
        [
            ("/sim/state.qvel[0]", "base x velocity", "#2ca02c", False),
            ("/ts.com_vel_ref[0]", "CoM x velocity reference", "#000000", True),
            ("/ts.com_vel_meas[0]", "CoM x velocity measured", "#9467bd", False),
        ],
    )
    plots = fl.SplitContainer(
        direction="column",
        items=[fl.SplitItem(content=p) for p in (*zmp, weights, speed)],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=3, content=scene),
                fl.SplitItem(proportion=2, content=plots),
            ],
        )  # fmt: skip
    )


def layout_json() -> str:
    """The layout as the JSON text of the shipped file (indented, one trailing newline)."""
    import json

    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    out = Path(args[0]) if args else LAYOUT_PATH
    out.write_text(layout_json(), encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
