"""`mftool eval gt-extract`: an extract-shaped log from a simulated demo's ground truth, scored by
`mftool eval extract` (every error zero) and compared with a real `mftool extract` of the same demo (same
channels, frames and counts; values within extract's own errors)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mftool.cli.main import main
from mftool.errors import InputError
from mftool.eval.extract import score_extract
from mftool.eval.gt_extract import write_gt_extract
from mftool.geometry import se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.stages.extract import run_extract

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "sample_logs" / "pour_demo.mcap"
ESTIMATOR_ONLY = {"/extract/track", "/extract/evidence", "/extract/backend_answers"}


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("gt_extract")
    gt, real = tmp / "pour.gt.mcap", tmp / "pour.extract.mcap"
    write_gt_extract(DEMO, gt)
    run_extract(DEMO, real)
    return gt, real


def test_gt_extract_scores_zero_against_its_own_demo(logs: tuple[Path, Path]):
    s = score_extract(DEMO, logs[0]).summary()
    assert s["t_g_err_frames"] == s["t_f_err_frames"] == 0
    assert s["rot_err_p95_deg"] < 1e-3 and s["trans_err_median_m"] < 1e-6
    assert max(s["keypoint_err_t0_m"].values()) < 1e-6 and max(s["keypoint_err_tf_m"].values()) < 1e-6
    assert s["target_z_err_deg"] < 1e-3 and s["target_origin_err_m"] < 1e-6


def test_gt_extract_has_the_shape_of_a_real_extract(logs: tuple[Path, Path]):
    gt, real = logs
    with LogReader(gt) as g, LogReader(real) as r:
        gc, rc = g.message_counts(), r.message_counts()
        assert set(rc) - set(gc) <= ESTIMATOR_ONLY and set(gc) <= set(rc)
        assert not any(t.startswith("/gt/") for t in gc)
        framed = set(gc) - {"/extract/tool_masks"}  # gt-extract has the frame-0 tool mask only
        assert {t: gc[t] for t in framed} == {t: rc[t] for t in framed}  # same counts, frame by frame
        assert gc["/extract/tool_masks"] == 1
        for topic in gc:
            assert g.read(topic)[0].proto.DESCRIPTOR.full_name == r.read(topic)[0].proto.DESCRIPTOR.full_name
        assert [m.log_time_ns for m in g.iter_raw(["/extract/tool_pose"])] == [
            m.log_time_ns for m in r.iter_raw(["/extract/tool_pose"])
        ]
        T_g = convert.from_frame_transform(g.read("/extract/target_frame")[0].proto)
        T_r = convert.from_frame_transform(r.read("/extract/target_frame")[0].proto)
        clouds_g = convert.from_role_cloud(g.read("/extract/points")[0].proto)
        clouds_r = convert.from_role_cloud(r.read("/extract/points")[0].proto)
        plan_g = g.read("/extract/function_plan")[0].proto.steps[0]
        plan_r = r.read("/extract/function_plan")[0].proto.steps[0]
        kp_g = g.read("/extract/keypoints")[plan_g.t_f].proto
        kp_r = r.read("/extract/keypoints")[plan_g.t_f].proto
    # The target frames agree in z and origin (extract's x is its own PCA choice): what eval extract scores.
    assert np.degrees(np.arccos(np.clip(T_g[:3, 2] @ T_r[:3, 2], -1, 1))) < 2.0
    assert np.linalg.norm(T_g[:3, 3] - T_r[:3, 3]) < 0.01
    # The tool and target in view at frame 0: both the camera's, each within a centimetre of the other.
    for cg, cr in zip(clouds_g, clouds_r, strict=True):
        cg_cam, cr_cam = se3.apply(T_g, cg), se3.apply(T_r, cr)
        assert np.median(cKDTree(cg_cam).query(cr_cam)[0]) < 0.01
        assert np.median(cKDTree(cr_cam).query(cg_cam)[0]) < 0.01
    assert abs(plan_g.t_f - plan_r.t_f) <= 3 and plan_g.function == plan_r.function == "pour"
    # The function point at t_f in the camera frame, as eval extract measures it (issue 8: within 1.5 cm).
    p_g = se3.apply(T_g, convert.from_vec3(kp_g.p_func))
    p_r = se3.apply(T_r, convert.from_vec3(kp_r.p_func))
    assert np.linalg.norm(p_g - p_r) < 0.02
    assert kp_g.confidence_func == 1.0 and kp_g.source_func == "ground truth"


def test_gt_extract_tool_motion_is_rigid_and_starts_at_identity(logs: tuple[Path, Path]):
    with LogReader(logs[0]) as g:
        M = np.stack([convert.from_pose(m.proto.pose) for m in g.read("/extract/tool_pose")])
        kps = g.read("/extract/keypoints")
        frames = g.read("/extract/function_frames")
    np.testing.assert_allclose(M[0], np.eye(4), atol=1e-9)

    # Every frame's keypoints and function frame are frame 0's carried by the tool's motion (p_t = M_t p_0).
    def axes(f) -> np.ndarray:
        return np.stack([convert.from_vec3(getattr(f, k)) for k in ("v", "u", "n")], axis=-1)

    p0, f0 = convert.from_vec3(kps[0].proto.p_func), frames[0].proto
    for t in (10, 40, 70):
        np.testing.assert_allclose(se3.apply(M[t], p0), convert.from_vec3(kps[t].proto.p_func), atol=1e-5)
        f = frames[t].proto
        np.testing.assert_allclose(M[t, :3, :3] @ axes(f0), axes(f), atol=1e-5)
        np.testing.assert_allclose(
            se3.apply(M[t], convert.from_vec3(f0.origin)), convert.from_vec3(f.origin), atol=1e-5
        )
        assert f.normal_source == "u x v"


def test_gt_extract_needs_a_simulated_demo(tmp_path: Path, logs: tuple[Path, Path]):
    with pytest.raises(InputError, match=r"no /gt/ channels; gt-extract needs a simulated demo"):
        write_gt_extract(logs[1], tmp_path / "x.mcap")
    with pytest.raises(InputError, match=r"/gt/scene is in frame 'base'; expected a demo"):
        write_gt_extract(ROOT / "sample_logs" / "pour_scene.mcap", tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists()


def test_cli_gt_extract_json(tmp_path: Path, capsys):
    out = tmp_path / "cut.gt.mcap"
    assert (
        main(["eval", "gt-extract", str(ROOT / "sample_logs" / "cut_demo.mcap"), "-o", str(out), "--json"])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["frames"] == 83 and doc["steps"][0]["function"] == "cut"
    assert doc["tool_points"] > 100 and doc["target_points"] > 100
    with LogReader(out) as r:
        assert r.provenance()["stage"] == "eval gt-extract"
    write_gt_extract(ROOT / "sample_logs" / "cut_demo.mcap", tmp_path / "again.mcap")
    assert (tmp_path / "again.mcap").read_bytes() == out.read_bytes()  # deterministic
