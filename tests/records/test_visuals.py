"""The URDF's visuals, per body, as the MCAP file draws them."""

import numpy as np
import pytest

from pipeline.records.visuals import urdf_visuals

from specs import ROOT, read_mcap

TOOL = """<?xml version="1.0"?>
<robot name="tool_arm">
  <material name="steel"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="base"><visual><geometry><sphere radius="0.3"/></geometry></visual></link>
  <link name="link1"><visual><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.1 0.1"/></geometry></visual></link>
  <link name="tool">
    <visual><origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.1"/></geometry><material name="steel"/></visual>
    <visual><geometry><mesh filename="tool.stl"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="mount" type="fixed"><parent link="link1"/><child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 1.5707963267948966"/></joint>
</robot>
"""


def rotate(q, v):
    """v rotated by the unit quaternion q = (x, y, z, w): v + 2w(u × v) + 2u × (u × v)."""
    u, w = np.array(q[:3]), q[3]
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


def test_a_fixed_tool_is_drawn_on_the_body_that_carries_it(tmp_path):
    path = tmp_path / "tool.urdf"
    path.write_text(TOOL)
    visuals = urdf_visuals(path, ["base", "link1"])
    assert [v.shape for v in visuals["base"]] == ["sphere"] and visuals["base"][0].size == (0.6, 0.6, 0.6)
    box, cylinder = visuals["link1"]  # the mesh is skipped
    assert box.shape == "box" and box.position == (0.25, 0.0, 0.0) and box.rgba is None
    assert cylinder.shape == "cylinder" and cylinder.size == pytest.approx((0.04, 0.04, 0.1))
    # the tool's frame is link1's turned 90° about z at x = 0.3: its x axis is link1's y
    np.testing.assert_allclose(cylinder.position, (0.3, 0.05, 0.0), atol=1e-15)
    # the cylinder's axis (its z) lies along the tool's x, which is link1's y
    np.testing.assert_allclose(rotate(cylinder.quaternion, np.array([0.0, 0.0, 1.0])), [0, 1, 0], atol=1e-12)
    assert cylinder.rgba == (0.5, 0.5, 0.5, 1.0)


def test_the_mcap_arm_has_the_urdfs_own_boxes(short_run):
    """The paper arm's link 1 is 1.0 × 0.08 × 0.08 m in robots/paper_2link.urdf, link 2 1.0 × 0.06 × 0.06 m."""
    _, run, _ = short_run
    _, _, (messages, _) = read_mcap(run / "run.mcap")
    entities = {e.id: e for e in messages["/tracking/C_W/arm"][0].entities}
    assert set(entities) == {"base", "link1", "link2"}
    for name, size, x in (("link1", (1.0, 0.08, 0.08), 0.5), ("link2", (1.0, 0.06, 0.06), 0.5)):
        (cube,) = entities[name].cubes
        assert (cube.size.x, cube.size.y, cube.size.z) == pytest.approx(size)
        assert cube.pose.position.x == pytest.approx(x)
    assert 'box size="1.0 0.08 0.08"' in (ROOT / "robots" / "paper_2link.urdf").read_text().replace("'", '"')


def test_a_loop_that_leaves_the_map_is_drawn_to_its_edge():
    """Fig. 2 in Rerun keeps a loop's points inside the image: each run of points inside is a strip, the
    points outside are dropped (a loop leaving the map is not drawn over the tick values)."""
    from pipeline.records.loop_search_tab import inside_runs

    angle = np.pi / 2 + np.linspace(0, 2 * np.pi, 33)  # from the top, through the excursion at angle 0 (x > 100)
    ring = np.column_stack([95 + 10 * np.cos(angle), 50 + 10 * np.sin(angle)])
    runs = inside_runs(ring, 100.0)
    kept = np.vstack(runs)
    assert np.all((kept >= 0) & (kept <= 100))
    assert len(kept) == int(np.sum(ring[:, 0] <= 100)) and len(runs) == 2  # before and after the excursion
