"""The benchmark command runs and reports every figure the README names (no timing asserted)."""

import json
import math

import pytest

from pipeline.cli import main

from specs import ROOT

pytestmark = pytest.mark.slow

KEYS = (
    "model_batched_us_per_config",
    "model_loop_us_per_config",
    "model_single_path_us_per_config",
    "zeta_us_per_eval",
    "search_fast_ms",
    "search_paper_ms",
    "paper_run_s",
    "paper_run_cpu_s",
    "paper_run_peak_mb",
    "mcap_samples_per_s",
    "rerun_samples_per_s",
    "search_curve_ms",
    "refine_regula_falsi_ms",
    "refine_scipy_ms",
    "model_pinocchio_us_per_config",
    "model_closed_form_us_per_config",
    "sweep_tasks_per_s_1_workers",
    "sweep_tasks_per_s_2_workers",
    "sweep_scaling_efficiency",
    "atlas_s",
    "imports_s",
    "cycle_kinematic_s",
    "cycle_mujoco_s",
    "atlas_tasks_per_s",
    "atlas_tasks_per_s_per_task",
    "atlas_block_speedup",
    "atlas_block_speedup_median",
    "atlas_plane_tables_s",
    "atlas_block_peak_mb",
    "mcap_writer_ms",
    "mcap_sdk_channel_ms",
    "pipe_pickles_ms",
    "pipe_connection_ms",
    "spatial_rotation_gradient_ms",
    "spatial_rotation_gradient_pinocchio_ms",
    "spatial_rotation_gradient_speedup",
    "spatial_search_s",
    "spatial_reorient_search_s",
)


def test_bench_reports_every_figure(tmp_path, capsys):
    path = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(path)]) == 0
    out = json.loads(path.read_text())
    for key in KEYS:
        assert math.isfinite(out[key]) and out[key] > 0, key
    assert out["paper_run_status"] == "complete"
    assert set(out["stage_s"]) == {"maps", "loop_search", "simulation", "tracking", "records"}
    parts = out["paper_run_cpu_parts_s"]
    assert set(parts) == {"run", "figures", "mcap", "rerun", "imports"} and min(parts.values()) > 0
    assert sum(parts.values()) == pytest.approx(out["paper_run_cpu_s"], rel=1e-9)
    for key in ("mujoco_cycle_ms", "mujoco_bare_steps_ms", "mujoco_cycle_over_bare"):  # planar and spatial
        assert set(out[key]) == {"planar", "spatial"} and all(math.isfinite(v) and v > 0 for v in out[key].values())
    assert set(out["tracking_s"]) == {"stage", "integration", "integrator_floor"}
    assert all(math.isfinite(v) and v > 0 for v in out["tracking_s"].values())
    assert 2 <= out["zeta_nodes"] <= 64
    assert set(out["scaling"]["links"]) == {"2", "3", "5"}
    assert out["atlas_tasks"] == 64
    assert out["atlas_rows_max_rel_diff"] == 0.0  # a block's rows are its tasks' rows one by one
    assert 0 < out["sweep_in_task_share_2_workers"] <= 1
    assert out["spatial_rotation_gradient_difference"] <= 1e-12  # the batched net rotation is Pinocchio's
    assert f"{out['paper_run_s']:.2f} s" in capsys.readouterr().out
    reference = (ROOT / "docs" / "performance.md").read_text()  # the reference names every figure the bench gives
    assert not [key for key in out if f"`{key}`" not in reference]
