"""``foxglove_layout.json``: a Foxglove layout for a run.mcap's own topics (import it in Foxglove:
Layouts → Import from file).

Left, two 3D panels: the arm of one motion (tracking of C_W where there is one, else the last
motion) in ``world``, seen from straight above (the joint plane is the view's plane, as in the note's
Fig. 4), and the joint-plane map in its own scene (display frame ``maps``). Right: the joint angles,
the tracking error (or the base angle) and the events. Data only: the topics and fields the file
holds, nothing computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: a camera on the +z axis looking down (Foxglove's phi is the angle from +z), orthographic
_FROM_ABOVE = {
    "perspective": False,
    "distance": 8.0,
    "phi": 0.0,
    "thetaOffset": 0.0,
    "targetOffset": [0.0, 0.0, 0.0],
    "target": [0.0, 0.0, 0.0],
    "targetOrientation": [0.0, 0.0, 0.0, 1.0],
    "fovy": 45.0,
    "near": 0.01,
    "far": 5000.0,
}


def _plot(paths: list[tuple[str, str]], title: str) -> dict[str, Any]:
    return {
        "foxglovePanelTitle": title,  # the key Foxglove reads a panel's title from
        "paths": [
            {"value": value, "label": label, "enabled": True, "timestampMethod": "receiveTime"}
            for value, label in paths
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "top",
        "isSynced": True,
        "xAxisVal": "timestamp",
    }


def layout(stages: Sequence[str], joints: int, tracked: bool) -> dict[str, Any]:
    """The layout document for motions ``stages`` (``tracking/C_W``, …) of an arm with ``joints`` joints;
    ``tracked``: whether the featured motion has a reference (a tracking error to plot)."""
    shown = next((s for s in stages if s == "tracking/C_W"), stages[-1] if stages else None)
    arm_topics = {} if shown is None else {f"/{shown}/tf": {"visible": True}, f"/{shown}/arm": {"visible": True}}
    state = f"/{shown}/state" if shown is not None else "/events"
    angles = [(f"{state}.theta0", "θ0 (base)")] + [(f"{state}.theta[{k}]", f"θ{k + 1}") for k in range(joints)]
    second = [(f"{state}.tracking_error", "‖x_E − x_d‖ [m]")] if tracked else [(f"{state}.theta0", "θ0 [rad]")]
    config = {
        "3D!arm": {
            "followTf": "world",
            "cameraState": _FROM_ABOVE,
            "topics": arm_topics,
            "scene": {"enableStats": False},
        },
        "3D!map": {
            "followTf": "maps",
            "cameraState": {**_FROM_ABOVE, "distance": 12.0},
            "topics": {
                "/maps/tf": {"visible": True},
                "/maps/grid": {"visible": True},
                "/maps/contours": {"visible": True},
            },
            "scene": {"enableStats": False},
        },
        "Plot!angles": _plot(angles, f"{shown}: angles [rad]"),
        "Plot!second": _plot(second, f"{shown}: tracking error" if tracked else f"{shown}: base angle"),
        "RosOut!events": {"topicToRender": "/events", "minLogLevel": 1, "searchTerms": []},
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "direction": "row",
            "splitPercentage": 55,
            "first": {"direction": "column", "first": "3D!arm", "second": "3D!map", "splitPercentage": 60},
            "second": {
                "direction": "column",
                "first": "Plot!angles",
                "second": {"direction": "column", "first": "Plot!second", "second": "RosOut!events"},
            },
        },
    }


def topics_of(document: dict[str, Any]) -> set[str]:
    """Every topic a layout document names (in its 3D panels, its plots' message paths and its log panel)."""
    out: set[str] = set()
    for panel in document["configById"].values():
        out.update(panel.get("topics", {}))
        out.update(path["value"].split(".", 1)[0] for path in panel.get("paths", []))
        if "topicToRender" in panel:
            out.add(panel["topicToRender"])
    return out
