"""`mftool plan` on an align log built from the pour sample (tests/stages/plan_logs.py): the channels it writes are
the form `mftool sim check` reads, the plan passes the execution gates that do not depend on the tool's model,
the same input gives the same bytes, and bad input is one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from plan_logs import SAMPLES, align_log

from mftool.cli.main import main
from mftool.geometry import se3
from mftool.log import convert
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log.convert import from_pose
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.sim import gates
from mftool.sim.checks import ee_samples
from mftool.stages.plan import read_inputs, run_plan


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("plan")
    src = align_log(folder / "pour.align.mcap", "pour")
    run_plan(src, folder / "pour.plan.mcap")
    return src, folder / "pour.plan.mcap"


def test_plan_log_has_the_form_sim_check_reads(logs):
    src, out = logs
    with LogReader(src) as r:
        inputs = read_inputs(r)
        carried = set(r.topics())
    with LogReader(out) as r:
        assert carried | {
            "/plan/grasp",
            "/plan/ee_trajectory",
            "/plan/tool_trajectory",
            "/plan/grasp_candidates",
        } == set(r.topics())
        grasp = r.read("/plan/grasp")[0].proto
        ee = r.read("/plan/ee_trajectory")[0].proto
        tool = r.read("/plan/tool_trajectory")[0].proto
        ranked = [m.proto for m in r.read("/plan/grasp_candidates")]
    assert (grasp.frame_id, ee.frame_id, ee.body) == ("base", "base", "end_effector")
    assert (tool.frame_id, tool.body) == ("target", "tool_function_frame")
    t_f = inputs.t_f - inputs.t_g
    assert list(ee.keyframes) == list(tool.keyframes) == [0, 0, t_f]
    t_s, T_ee = ee_samples(ee)
    assert np.all(np.diff(t_s) > 0) and t_s[0] == 0
    Pi = np.array([from_pose(p.pose) for p in tool.points])
    np.testing.assert_allclose(Pi[0], inputs.T_init, atol=1e-9)
    np.testing.assert_allclose(Pi[t_f], inputs.T_func, atol=1e-9)
    # The tool is rigid: a_t = T_base_from_target Pi_R^t (Pi_R^0)^-1 T_target_from_ee^0.
    T_target_ee0 = se3.inverse(inputs.T_base_from_target) @ T_ee[0]
    expected = inputs.T_base_from_target @ Pi @ se3.inverse(Pi[0]) @ T_target_ee0
    np.testing.assert_allclose(T_ee, expected, atol=1e-9)
    np.testing.assert_allclose(from_pose(grasp.ee_pose), T_ee[0], atol=1e-12)
    np.testing.assert_allclose(from_pose(grasp.tool_from_ee), se3.inverse(Pi[0]) @ T_target_ee0, atol=1e-9)
    scores = [g.score for g in ranked]
    assert scores[0] == pytest.approx(grasp.score) and scores == sorted(scores, reverse=True)


def test_plan_passes_the_limit_and_grasp_pose_gates(logs):
    _, out = logs
    with LogReader(out) as r:
        grasp = r.read("/plan/grasp")[0].proto
        t_s, T_ee = ee_samples(r.read("/plan/ee_trajectory")[0].proto)
    x = gates.Execution(tool=None, T_base_from_tool=np.eye(4), grasp=grasp, t_s=t_s, T_base_from_ee=T_ee)
    for gate in (gates.limits, gates.planned_grasp):
        reason, _ = gate(x)
        assert reason is None


def test_same_align_log_same_plan_bytes(logs, tmp_path):
    src, out = logs
    again = tmp_path / "again.mcap"
    assert main(["plan", str(src), "-o", str(again), "--json"]) == 0
    assert again.read_bytes() == out.read_bytes()


def test_the_plan_sees_the_tool_mask_through_the_logs_lens_distortion(logs, tmp_path):
    """The grasp's far-edge reading projects through the log's camera model, distortion included (the
    stages' one camera model), not through K alone."""
    src, _ = logs
    out = tmp_path / "distorted.align.mcap"
    with LogReader(src) as r, LogWriter(out) as w:
        for raw in r.iter_raw():
            if raw.channel.topic != "/camera/calibration":
                w.copy(raw)
        calibration = r.read("/camera/calibration")[0]
        calibration.proto.D[:] = [0.3, 0.0, 0.0, 0.0, 0.0]
        calibration.proto.distortion_model = "plumb_bob"
        w.write("/camera/calibration", calibration.proto, calibration.log_time_ns)
    with LogReader(out) as r:
        view = read_inputs(r).view
    np.testing.assert_array_equal(view.camera.D, [0.3, 0.0, 0.0, 0.0, 0.0])


def test_the_plan_reads_transfers_refined_tool_mask_over_the_scenes(logs, tmp_path):
    """Where the log has /transfer/tool_mask (transfer's refined mask), the plan's view is that mask, not the
    detector's /masks tool mask."""
    src, _ = logs
    out = tmp_path / "refined.align.mcap"
    with LogReader(src) as r, LogWriter(out) as w:
        for raw in r.iter_raw():
            w.copy(raw)
        scene = next(m for m in r.read("/masks") if m.proto.role == "tool")
        refined = convert.from_mask(scene.proto).copy()
        refined[:3, :3] = True  # a corner the scene's mask leaves out
        pb = ObjectMask()
        pb.CopyFrom(scene.proto)
        pb.mask = refined.astype(np.uint8).tobytes()
        w.write("/transfer/tool_mask", pb, scene.log_time_ns)
    with LogReader(out) as r:
        np.testing.assert_array_equal(read_inputs(r).view.tool_mask, refined)
    with LogReader(src) as r:
        assert not read_inputs(r).view.tool_mask[:3, :3].any()


def test_a_scene_log_is_not_an_align_log(capsys, tmp_path):
    code = main(["plan", str(SAMPLES / "pour_scene.mcap"), "-o", str(tmp_path / "x.mcap")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "[/align/function_keyframe]" in err
    assert not (tmp_path / "x.mcap").exists()


def test_json_summary(logs, tmp_path, capsys):
    src, _ = logs
    assert main(["plan", str(src), "-o", str(tmp_path / "p.mcap"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] > summary["keyframes"]["t_f"] > 0 and summary["relaxations"] == []
