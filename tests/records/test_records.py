"""The records of a short run read back with independent readers: mcap + protobuf, Rerun's RRD reader."""

import json

import numpy as np
import pytest

from specs import read_mcap, replay_matches, rrd_verify


def test_mcap_reads_back_to_the_results(short_run):
    _, run, res = short_run
    counts, schemas, (messages, metadata) = read_mcap(run / "run.mcap")
    samples = 2 * 20 + 1
    for stage in ("simulation/initial", "simulation/converged", "tracking/C_W"):
        assert counts[f"/{stage}/tf"] == counts[f"/{stage}/state"] == samples
        assert schemas[f"/{stage}/tf"] == "foxglove.FrameTransforms"
        assert schemas[f"/{stage}/arm"] == "foxglove.SceneUpdate"
        assert schemas[f"/{stage}/state"] == "pipeline.ArmState"
    assert schemas["/maps/contours"] == "foxglove.SceneUpdate"
    states = messages["/simulation/initial/state"]
    theta0 = np.array([m.theta0 for m in states])
    per_cycle = np.diff(theta0[::20])
    np.testing.assert_allclose(per_cycle, res["simulation"]["initial"]["theta0_change_per_cycle"], rtol=0, atol=1e-15)
    assert max(abs(m.angular_momentum_z) for m in states) == pytest.approx(0.0, abs=1e-5)
    iterates = messages["/loop_search/newton"]
    assert iterates[-1].zeta == res["loop_search"]["first"]["converged"]["zeta"]
    assert metadata["/loop_search/newton"]["parameters"] == "a,b,phi"
    c = res["loop_search"]["first"]["converged"]
    assert list(iterates[-1].params) == [c["a"], c["b"], c["phi"]]
    assert len(iterates) == len({m.iteration for m in iterates})
    tf = messages["/tracking/C_W/tf"][-1].transforms
    assert {t.child_frame_id for t in tf} >= {"tracking/C_W/base", "tracking/C_W/link1", "tracking/C_W/end_effector"}


def test_rrd_verifies_and_holds_the_story(short_run):
    _, run, _ = short_run
    proc = rrd_verify(run / "run.rrd")
    assert proc.returncode == 0, proc.stderr
    from rerun.chunk import RrdReader

    summary = str(RrdReader(run / "run.rrd").store().summary())
    for entity in ("simulation_initial", "tracking_C_W", "series", "loop_search", "maps"):
        assert entity in summary, entity


def test_the_replay_of_run_mcap_is_run_rrd(short_run, tmp_path):
    """``replay`` decodes run.mcap with its own schemas back into the run's record items and draws them
    again: the .rrd it writes holds the same data as the run's own run.rrd (``rerun rrd compare`` after
    both are compacted the same way, since the SDK's batching splits live-logged rows at random)."""
    _, run, _ = short_run
    proc = replay_matches(run, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_the_report_follows_the_numbers(short_run):
    _, run, res = short_run
    report = (run / "report.md").read_text()
    c = res["loop_search"]["converged"]
    assert f"a = {c['a']:.5f}, b = {c['b']:.5f}, φ = {c['phi']:.5f}" in report
    assert "negligible, as the note says" in report
    cells = None  # no table row broken by an unescaped '|': every row has its header's cells
    for line in report.splitlines():
        if not line.startswith("|"):
            cells = None
            continue
        count = line.replace("\\|", "").count("|")
        cells = cells if cells is not None else count
        assert count == cells, line


def test_mcap_holds_a_chain_of_frames_times_metadata_and_attachments(short_run):
    """What Foxglove needs: the run's own clock, a kinematic chain, a defined joint plane, joint states,
    deletions when a stage ends, events, and the spec, URDF and versions inside the file."""
    import datetime as dt

    from mcap.reader import make_reader

    _, run, res = short_run
    _, schemas, (messages, _) = read_mcap(run / "run.mcap")
    started = dt.datetime.fromisoformat(json.loads((run / "manifest.json").read_text())["started"])
    with open(run / "run.mcap", "rb") as f:
        reader = make_reader(f)
        first = min(m.log_time for _, _, m in reader.iter_messages())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    assert abs(first / 1e9 - started.timestamp()) < 60  # the run's date, not 1970
    assert metadata["run"]["experiment"] == "paper_short" and metadata["run"]["package.pin"]
    assert b"[experiment]" in attachments["spec.toml"] and b"<robot" in attachments["paper_2link.urdf"]
    attached = json.loads(attachments["results.json"])  # the run's results, as results.json says
    assert attached["status"] == res["status"] == "complete" and attached["loop_search"] == res["loop_search"]
    tf = {t.child_frame_id: t.parent_frame_id for t in messages["/tracking/C_W/tf"][-1].transforms}
    assert tf["tracking/C_W/base"] == "world" and tf["tracking/C_W/link1"] == "tracking/C_W/base"
    assert tf["tracking/C_W/end_effector"] == "tracking/C_W/link2"
    assert messages["/maps/tf"][0].transforms[0].child_frame_id == "joint_plane"
    joints = messages["/simulation/initial/joint_states"]
    states = messages["/simulation/initial/state"]
    assert [j.position for j in joints[7].joints] == list(states[7].theta)
    assert schemas["/simulation/initial/joint_states"] == "foxglove.JointStates"
    assert {d.id for d in messages["/simulation/initial/arm"][-1].deletions} == {"base", "link1", "link2"}
    events = [e.message for e in messages["/events"]]
    motions = [e for e in events if " samples over " in e]
    assert "simulation/initial: 41 samples over 2.000 s" in motions and len(motions) == 4  # one per motion
    selected = [e for e in events if e.startswith("selected (nearest) ellipse a = ")]
    clearance = res["loop_search"]["converged"]["clearance"]
    assert len(selected) == 1 and f"safe: clearance {clearance:.3g} rad ≥ the 0.05 rad margin" in selected[0]
    assert res["tracking"]["circle"]["stop"] is None  # (a stop would add a warning event)


def test_the_chain_of_frames_composes_to_the_world_poses(short_run):
    """The relative transforms, composed along the chain, give back the world poses of the ArmState."""
    _, run, _ = short_run
    _, _, (messages, _) = read_mcap(run / "run.mcap")
    for tf, state in zip(messages["/simulation/initial/tf"][::9], messages["/simulation/initial/state"][::9]):
        frames = {t.child_frame_id: t for t in tf.transforms}
        x = y = yaw = 0.0
        for name in ("base", "link1", "link2", "end_effector"):
            t = frames[f"simulation/initial/{name}"]
            c, s = np.cos(yaw), np.sin(yaw)
            x, y = x + c * t.translation.x - s * t.translation.y, y + s * t.translation.x + c * t.translation.y
            yaw += 2 * np.arctan2(t.rotation.z, t.rotation.w)
        assert (x, y) == pytest.approx((state.ee_x, state.ee_y), abs=1e-12)


def test_the_foxglove_layout_names_only_topics_the_file_holds(short_run):
    """foxglove_layout.json: the arm from straight above in ``world``, the map in its own scene, and plots of
    fields run.mcap's messages have."""
    from pipeline.records.foxglove_layout import topics_of

    _, run, _ = short_run
    layout = json.loads((run / "foxglove_layout.json").read_text())
    counts, _, (messages, _) = read_mcap(run / "run.mcap")
    assert topics_of(layout) <= set(counts)
    arm, plane = layout["configById"]["3D!arm"], layout["configById"]["3D!map"]
    assert arm["followTf"] == "world" and arm["cameraState"]["phi"] == 0.0  # looking down the +z axis
    assert plane["followTf"] == "maps"
    state = messages["/tracking/C_W/state"][0]
    for panel in ("Plot!angles", "Plot!second"):
        for path in layout["configById"][panel]["paths"]:
            field = path["value"].split(".", 1)[1].split("[")[0]
            assert field in state.DESCRIPTOR.fields_by_name, field  # a field ArmState has
    # the joint plane is a scene of its own, not under the arm's world
    plane_tf = messages["/maps/tf"][0].transforms[0]
    assert (plane_tf.parent_frame_id, plane_tf.child_frame_id) == ("maps", "joint_plane")


def test_the_overview_says_what_ran(short_run):
    """run.mcap's overview metadata and run.rrd's overview document: the experiment, the arm, a line per stage."""
    from mcap.reader import make_reader
    from rerun.chunk import RrdReader

    _, run, res = short_run
    with open(run / "run.mcap", "rb") as f:
        overview = {m.name: m.metadata for m in make_reader(f).iter_metadata()}["overview"]
    lines = [overview[k] for k in sorted(overview) if not k.endswith(".t")]
    times = [float(overview[k]) for k in sorted(overview) if k.endswith(".t")]
    assert len(times) == len(lines) and times == sorted(times)  # each line when it was added
    assert lines[0].startswith("paper_short") and "paper_2link, 2 joints (joint1, joint2)" in lines[0]
    assert [line.split(":")[0] for line in lines[1:]] == [
        "maps",
        "loop search",
        "cycle simulation",
        "workspace tracking",
        "robustness",
    ]
    zeta = res["loop_search"]["first"]["initial"]["zeta"]
    assert f"ζ {zeta:.4e}" in lines[2]
    summary = str(RrdReader(run / "run.rrd").store().summary())
    assert "/overview" in summary and "TextDocument" in summary


def test_check_finite_names_the_first_number_that_is_not():
    import math

    import numpy as np

    from pipeline.records.results_json import check_finite

    check_finite({"a": [1.0, np.float64(2.0), {"b": -0.0}], "c": None, "d": "nan"})  # all finite (a string is text)
    for bad, where in (
        ({"a": [1.0, {"b": math.nan}]}, r"results\.a\[1\]\.b"),
        ({"x": {"y": [0.0, 0.0, -math.inf]}}, r"results\.x\.y\[2\]"),
        ({"z": np.float64("inf")}, r"results\.z"),
    ):
        with pytest.raises(ValueError, match=where + " is not a finite number"):
            check_finite(bad)


def test_a_row_is_flat_and_finite_or_names_the_number():
    """A sweep row: dotted keys, lists as JSON text; a NaN or an infinity anywhere, at the top, nested or
    inside a list, is the ValueError that names it, never a row."""
    import math

    import numpy as np

    from pipeline.sweep.task import finite_row

    row = finite_row({"a": {"b": 1.5, "c": [1.0, 2.0]}, "d": None, "e": np.float64(3.0)})
    assert row == {"a.b": 1.5, "a.c": "[1.0,2.0]", "d": None, "e": 3.0}
    # a list's text reads back as the list: numpy's numbers, nulls, text, nested dicts, and what the
    # standard library writes in orjson's place (a key that is not a string, an integer past 64 bits)
    listed = [np.float64(0.1), None, "ä", {"x": [1e-7, -0.0, 1e300]}, True, 3]
    assert json.loads(finite_row({"l": listed})["l"]) == [0.1, None, "ä", {"x": [1e-7, -0.0, 1e300]}, True, 3]
    assert finite_row({"l": [{1: 2.5}, 2**70, np.array([0.5])]})["l"] == '[{"1":2.5},1180591620717411303424,[0.5]]'
    for bad, where in (
        ({"a": {"b": math.nan}}, r"results\.a\.b"),
        ({"a": {"c": [1.0, {"d": -math.inf}]}}, r"results\.a\.c\[1\]\.d"),
        ({"a": {"c": [None, np.float64("nan")]}}, r"results\.a\.c\[1\]"),
        ({"a": [{1: math.inf}]}, r"results\.a\[0\]\.1"),
        ({"a": [None, np.array([1.0, np.nan])]}, r"results\.a\[1\]\[1\]"),
        ({"a": [np.float32("-inf"), "x"]}, r"results\.a\[0\]"),
        ({"e": np.float64("inf")}, r"results\.e"),
    ):
        with pytest.raises(ValueError, match=where + " is not a finite number"):
            finite_row(bad)
