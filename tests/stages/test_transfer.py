"""mftool transfer: the geometric correspondence on synthetic tools, the stage on the sample logs, its plug-in
points and its errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mftool import backends
from mftool.errors import ConfigError, InputError, LogError
from mftool.geometry import se3, so3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.perception import registration
from mftool.perception.correspondence import transfer_point
from mftool.perception.keypoints import Keypoint
from mftool.perception.segment import scene_clouds
from mftool.stages.extract import run_extract
from mftool.stages.transfer import TransferConfig, read_scene, run_transfer
from mftool.stages.transfer.stage import tool_mask

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_logs"
TRANSFER_TOPICS = {"/transfer/target_frame", "/transfer/points", "/transfer/keypoints", "/transfer/tool_mask"}


# --- synthetic tools (target frame: z up, resting on z = 0) -------------------------------------------------


def _shell(rng: np.random.Generator, r: float, h: float, n: int) -> np.ndarray:
    """The side wall of an upright cylinder of radius ``r`` and height ``h`` at the origin."""
    a, z = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, h, n)
    return np.stack([r * np.cos(a), r * np.sin(a), z], axis=-1)


def _bar(a: np.ndarray, b: np.ndarray, r: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points on a thin bar from ``a`` to ``b``."""
    t = rng.uniform(0, 1, (n, 1))
    return a + t * (b - a) + rng.normal(0, r / 2, (n, 3))


def mug(rng: np.random.Generator) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A mug: r 4 cm, h 9.5 cm, a handle 3 cm out at -x; the lip over +x and the handle's middle."""
    body = _shell(rng, 0.04, 0.095, 1500)
    handle = _bar(np.array([-0.07, 0, 0.02]), np.array([-0.07, 0, 0.075]), 0.006, 200, rng)
    stubs = [_bar(np.array([-0.04, 0, z]), np.array([-0.07, 0, z]), 0.006, 60, rng) for z in (0.02, 0.075)]
    kp = {"p_func": np.array([0.038, 0, 0.095]), "p_grasp": np.array([-0.07, 0, 0.048])}
    return np.concatenate([body, handle, *stubs]), kp


def teapot(rng: np.random.Generator) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A teapot: r 6 cm, h 10 cm, a handle at -x, a spout rising 35 degrees from +x; its spout tip and
    handle."""
    body = _shell(rng, 0.06, 0.10, 2500)
    lid = np.concatenate([rng.uniform(-0.055, 0.055, (600, 2)), np.full((600, 1), 0.104)], axis=1)
    lid = lid[np.linalg.norm(lid[:, :2], axis=1) < 0.055]
    tip = np.array([0.06 + 0.08 * np.cos(np.radians(35)), 0, 0.04 + 0.08 * np.sin(np.radians(35))])
    spout = _bar(np.array([0.06, 0, 0.04]), tip, 0.015, 300, rng)
    handle = _bar(np.array([-0.095, 0, 0.025]), np.array([-0.095, 0, 0.08]), 0.007, 250, rng)
    stubs = [_bar(np.array([-0.06, 0, z]), np.array([-0.095, 0, z]), 0.007, 80, rng) for z in (0.025, 0.08)]
    return np.concatenate([body, lid, spout, handle, *stubs]), {"p_func": tip, "p_grasp": handle.mean(axis=0)}


def _slab(lo: np.ndarray, hi: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points on the top face of the box from ``lo`` to ``hi`` (3,)."""
    xy = rng.uniform(lo[:2], hi[:2], (n, 2))
    return np.concatenate([xy, np.full((n, 1), hi[2])], axis=1)


def knife(rng: np.random.Generator, blade_half_width: float, blade_length: float) -> tuple[np.ndarray, dict]:
    """A knife lying flat: a 2.2 cm wide handle 11 cm long at -x, a blade ``blade_length`` long and twice
    ``blade_half_width`` wide at +x; its handle's middle and its blade's middle."""
    handle = _slab(np.array([-0.11, -0.011, 0.0]), np.array([0.0, 0.011, 0.022]), 400, rng)
    blade = _slab(
        np.array([0.0, -blade_half_width, 0.0]), np.array([blade_length, blade_half_width, 0.004]), 900, rng
    )
    kp = {"p_func": np.array([blade_length / 2, 0.0, 0.004]), "p_grasp": np.array([-0.055, 0.0, 0.022])}
    return np.concatenate([handle, blade]), kp


def test_a_demo_function_point_slipped_onto_the_handle_still_gives_a_cleavers_blade_and_handle() -> None:
    rng = np.random.default_rng(7)
    demo_pts, demo_kp = _placed(*knife(rng, 0.014, 0.15), 0.7, (0.1, 0.0))
    test_pts, _ = knife(rng, 0.045, 0.18)
    good_func = transfer_point("func", demo_kp, demo_pts, test_pts)
    # An extract whose tracking slipped puts p_func beyond the hand, at the handle's end: a1 taken from
    # p_grasp to p_func pointed the wrong way, and q_grasp went onto the blade.
    slipped = dict(demo_kp, p_func=_placed(np.array([[-0.10, 0.0, 0.022]]), {}, 0.7, (0.1, 0.0))[0][0])
    q_grasp = transfer_point("grasp", slipped, demo_pts, test_pts)
    q_func = transfer_point("func", slipped, demo_pts, test_pts)
    assert -0.09 < q_grasp.p[0] < -0.02  # on the handle, near its middle
    assert q_func.p[0] > 0.02  # on the blade, not on the handle where the demo's point slipped
    assert q_func.confidence < good_func.confidence


def _placed(points: np.ndarray, kp: dict[str, np.ndarray], yaw: float, at) -> tuple[np.ndarray, dict]:
    T = se3.make(so3.exp(np.array([0.0, 0.0, yaw])), np.array([*at, 0.0]))
    return se3.apply(T, points), {k: se3.apply(T, v) for k, v in kp.items()}


@pytest.mark.parametrize("yaw", [0.3, 2.0, -2.6])
def test_a_mugs_lip_goes_to_the_teapots_spout_tip_and_handle_to_handle(yaw: float) -> None:
    rng = np.random.default_rng(0)
    demo_pts, demo_kp = _placed(*mug(rng), 1.1, (0.1, -0.2))
    test_pts, truth = _placed(*teapot(rng), yaw, (-0.3, 0.05))
    q_func = transfer_point("func", demo_kp, demo_pts, test_pts)
    q_grasp = transfer_point("grasp", demo_kp, demo_pts, test_pts)
    assert np.linalg.norm(q_func.p - truth["p_func"]) < 0.02  # the spout tip, not the lid or the body's rim
    assert np.linalg.norm(q_grasp.p - truth["p_grasp"]) < 0.035  # on the handle, 13 cm from the spout
    assert 0.05 <= q_func.confidence <= 0.8 and q_func.source == "geometric"


def test_a_mug_onto_itself_keeps_its_keypoints_and_trusts_them_more_than_a_teapot() -> None:
    rng = np.random.default_rng(1)
    demo_pts, demo_kp = _placed(*mug(rng), 0.0, (0.0, 0.0))
    same_pts, truth = _placed(*mug(rng), 2.5, (0.2, 0.1))
    pot_pts, _ = _placed(*teapot(rng), 2.5, (0.2, 0.1))
    for k in ("func", "grasp"):
        q = transfer_point(k, demo_kp, demo_pts, same_pts)
        assert np.linalg.norm(q.p - truth[f"p_{k}"]) < 0.012, k
    same = transfer_point("func", demo_kp, demo_pts, same_pts).confidence
    assert same > transfer_point("func", demo_kp, demo_pts, pot_pts).confidence


def test_a_region_limits_where_the_point_may_go() -> None:
    rng = np.random.default_rng(2)
    demo_pts, demo_kp = mug(rng)
    test_pts, _ = teapot(rng)
    allowed = test_pts[:, 0] < 0  # a region over the handle half only
    q = transfer_point("func", demo_kp, demo_pts, test_pts, allowed)
    assert q.p[0] < 0 and q.source == "geometric-region"


def test_too_few_points_is_an_input_error() -> None:
    rng = np.random.default_rng(3)
    demo_pts, demo_kp = mug(rng)
    with pytest.raises(InputError, match="the tool has 5 points"):
        transfer_point("func", demo_kp, demo_pts, demo_pts[:5])


# --- the registered correspondence ----------------------------------------------------------------------------


@pytest.mark.parametrize("yaw", [0.4, 2.9, -1.7])
def test_registration_carries_a_mugs_keypoints_onto_it_turned_moved_and_resized(yaw: float) -> None:
    rng = np.random.default_rng(4)
    demo_pts, demo_kp = mug(rng)
    test_pts, truth = _placed(*mug(rng), yaw, (0.25, -0.1))
    big, big_truth = 1.25 * test_pts, {k: 1.25 * v for k, v in truth.items()}
    for pts, want in ((test_pts, truth), (big, big_truth)):
        q_func = registration.transfer_point("func", demo_kp, demo_pts, pts)
        q_grasp = registration.transfer_point("grasp", demo_kp, demo_pts, pts)
        assert np.linalg.norm(q_func.p - want["p_func"]) < 0.015  # the lip over the side away from the handle
        assert np.linalg.norm(q_grasp.p - want["p_grasp"]) < 0.015  # the handle, 11 cm from the lip
        assert q_func.source == "registered" and 0.05 <= q_func.confidence <= 0.9


def test_registration_is_deterministic_and_a_region_limits_the_snap() -> None:
    rng = np.random.default_rng(5)
    demo_pts, demo_kp = mug(rng)
    test_pts, _ = _placed(*mug(rng), 1.0, (0.0, 0.0))
    a = registration.transfer_point("func", demo_kp, demo_pts, test_pts)
    b = registration.transfer_point("func", demo_kp, demo_pts, test_pts)
    assert a.p.tobytes() == b.p.tobytes() and a.confidence == b.confidence
    allowed = test_pts[:, 2] < 0.03  # a region over the mug's bottom only
    q = registration.transfer_point("func", demo_kp, demo_pts, test_pts, allowed)
    assert q.p[2] < 0.03 and q.source == "registered-region"


def test_a_mapped_point_no_test_point_is_near_stays_where_it_maps() -> None:
    rng = np.random.default_rng(6)
    demo_pts, demo_kp = mug(rng)
    seen = demo_pts[demo_pts[:, 0] > -0.045]  # the camera does not see the handle
    q = registration.transfer_point("grasp", demo_kp, demo_pts, seen)
    assert q.source == "registered-unseen" and np.linalg.norm(q.p - demo_kp["p_grasp"]) < 0.02


# --- the stage on the sample logs -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pour_extract(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("transfer") / "pour.extract.mcap"
    run_extract(SAMPLES / "pour_demo.mcap", out)
    return out


@pytest.mark.slow
def test_transfer_writes_k_r_in_the_scenes_target_frame_and_carries_its_inputs(
    pour_extract: Path, tmp_path: Path
) -> None:
    scene, out = SAMPLES / "pour_scene.mcap", tmp_path / "pour.transfer.mcap"
    summary = run_transfer(pour_extract, scene, out)
    assert summary.function == "pour"
    with LogReader(out) as log, LogReader(scene) as sc:
        counts = log.message_counts()
        assert TRANSFER_TOPICS <= set(counts) and not any(t.startswith("/gt/") for t in counts)
        for t in ("/camera/color", "/camera/depth", "/camera/extrinsics", "/masks", "/task"):
            assert counts[t] == sc.message_counts()[t], t
        for t in (
            "/extract/function_plan",
            "/extract/keypoints",
            "/extract/function_frames",
            "/extract/tool_pose",
        ):
            assert counts[t] >= 1, t
        # The scene's target frame is built as extract builds the demo's, from the refined tool mask, which
        # holds the scene's and is written forward for plan.
        s = read_scene(sc)
        refined = convert.from_mask(log.read("/transfer/tool_mask")[0].proto)
        np.testing.assert_array_equal(refined, tool_mask(s))
        assert (refined >= s.masks["tool"]).all() and not (refined & s.masks["target"]).any()
        clouds = scene_clouds(s.K, s.depth_m, refined, s.masks["target"])
        T = convert.from_frame_transform(log.read("/transfer/target_frame")[0].proto)
        np.testing.assert_allclose(T, clouds.T_cam_from_target, atol=1e-9)
        tool = convert.from_role_cloud(log.read("/transfer/points")[0].proto)[0]
        (kp,) = [m.proto for m in log.read("/transfer/keypoints")]
    assert kp.frame_id == "target" and kp.frame_index == 0
    assert kp.source_func.startswith("geometric") and kp.source_center == "bbox-support"
    for k in ("p_func", "p_grasp"):  # on the test tool's points
        p = convert.from_vec3(getattr(kp, k))
        assert np.min(np.linalg.norm(tool - p, axis=1)) < 1e-6, k
    assert all(0.0 < c <= 1.0 for c in (kp.confidence_func, kp.confidence_grasp, kp.confidence_center))
    again = tmp_path / "again.mcap"
    run_transfer(pour_extract, scene, again)
    assert again.read_bytes() == out.read_bytes()


@pytest.mark.slow
def test_plugged_in_region_and_correspondence_backends_are_used_and_recorded(
    pour_extract: Path, tmp_path: Path
) -> None:
    class LeftHalf:
        """A region proposer: the left half of the scene's tool mask."""

        def __call__(self, *, keypoint, function, demo, scene):
            cols = np.nonzero(scene.mask.any(axis=0))[0]
            region = scene.mask.copy()
            region[:, (cols.min() + cols.max()) // 2 :] = False
            self.answer = {"keypoint": keypoint, "pixels": int(region.sum())}
            return region

    class Lowest:
        """A correspondence: the scene's lowest tool point for q_grasp, its highest for q_func."""

        answer = None

        def __call__(self, *, keypoint, demo_keypoints, demo, scene, region):
            self.answer = {
                "keypoint": keypoint,
                "demo_pixel": demo.pixels(demo_keypoints[f"p_{keypoint}"]).tolist(),
            }
            z = scene.points[:, 2] if keypoint == "grasp" else -scene.points[:, 2]
            return Keypoint(scene.points[int(np.argmin(z))], 0.5, "lowest")

    backends.register("region", "test-left", LeftHalf)
    backends.register("keypoint_transfer", "test-lowest", Lowest)
    try:
        out = tmp_path / "plug.mcap"
        run_transfer(
            pour_extract, SAMPLES / "pour_scene.mcap", out, TransferConfig("test-lowest", "test-left")
        )
        geometric = tmp_path / "geometric-left.mcap"
        run_transfer(pour_extract, SAMPLES / "pour_scene.mcap", geometric, TransferConfig(region="test-left"))
    finally:
        backends.unregister("region", "test-left")
        backends.unregister("keypoint_transfer", "test-lowest")
    with LogReader(out) as log:
        (kp,) = [m.proto for m in log.read("/transfer/keypoints")]
        answers = [m.proto for m in log.read("/transfer/backend_answers")]
    assert kp.source_func == kp.source_grasp == "lowest"
    assert [(a.step, a.backend) for a in answers] == [
        ("region", "test-left"),
        ("keypoint_transfer", "test-lowest"),
    ] * 2
    assert json.loads(answers[0].answer_json)["pixels"] > 0
    with LogReader(geometric) as log:
        (kp,) = [m.proto for m in log.read("/transfer/keypoints")]
    assert kp.source_func == "geometric-region"


def test_no_learned_correspondence_is_registered_unless_plugged_in() -> None:
    with pytest.raises(ConfigError, match="registered: geometric, registered\\."):
        backends.create("keypoint_transfer", "dinov2")


def _copy(src: Path, dst: Path, drop: set[str]) -> Path:
    with LogReader(src) as r, LogWriter(dst) as w:
        for raw in r.iter_raw():
            if raw.channel.topic not in drop:
                w.copy(raw)
    return dst


def test_an_extract_log_is_required_and_the_error_is_one_line(tmp_path: Path) -> None:
    scene, out = SAMPLES / "pour_scene.mcap", tmp_path / "o.mcap"
    with pytest.raises(LogError, match=r"\[/extract/function_plan\]: channel missing"):
        run_transfer(scene, scene, out)
    done = subprocess.run(
        [sys.executable, "-m", "mftool.cli.main", "transfer", str(scene), str(scene), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and not out.exists()
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "/extract/function_plan" in done.stderr


@pytest.mark.slow
def test_a_scene_without_masks_or_for_another_function_is_refused(pour_extract: Path, tmp_path: Path) -> None:
    bare = _copy(SAMPLES / "pour_scene.mcap", tmp_path / "nomasks.mcap", {"/masks"})
    with pytest.raises(LogError, match=r"\[/masks\]: channel missing"):
        run_transfer(pour_extract, bare, tmp_path / "o.mcap")
    with pytest.raises(InputError, match="the demo performs pour but the scene's task asks for cut"):
        run_transfer(pour_extract, SAMPLES / "cut_scene.mcap", tmp_path / "o.mcap")
    assert not (tmp_path / "o.mcap").exists()


def test_coincident_q_func_and_q_grasp_are_refused_not_written(pour_extract: Path, tmp_path: Path) -> None:
    backends.register(
        "keypoint_transfer",
        "test-one-point",
        lambda: lambda **kw: Keypoint(kw["scene"].points[0], 0.5, "one"),
    )
    try:
        with pytest.raises(InputError, match=r"put q_func and q_grasp 0\.0 cm apart .*\(need 1 cm"):
            run_transfer(
                pour_extract,
                SAMPLES / "pour_scene.mcap",
                tmp_path / "o.mcap",
                TransferConfig("test-one-point"),
            )
    finally:
        backends.unregister("keypoint_transfer", "test-one-point")
    assert not (tmp_path / "o.mcap").exists()
