"""6-DoF tool tracking through an RGB-D video, one frame at a time, relative to frame 0.

Each frame: a constant-velocity prediction; pyramidal LK feature tracks (forward-backward checked, on a crop
round the tool) whose frame-0 3D points are paired with the current depth and fitted by pycolmap's LO-RANSAC
rigid estimator; then point-to-plane ICP (Open3D, Tukey loss; with ``TrackConfig.icp_lambda_geometric`` < 1,
coloured ICP, whose photometric term keeps a textured tool from sliding along a symmetric surface) of the
frame's points inside the predicted silhouette (minus ``exclude``, e.g. the hand) against the tool's frame-0
cloud. Features are re-seeded on the tool when they thin out. A frame where neither the features nor ICP give a trustworthy fit is lost; ``finish``
bridges lost frames (carried by the holding hand's palm, else interpolated in SE(3) between tracked
neighbours, held at the end) and says so. Options and results: :mod:`mftool.perception.track_config`.

Poses: ``M`` (4, 4) is the tool's rigid motion in the camera frame, p_t = M p_0 for tool points p_0 at
frame 0 (so M = T_cam_from_tool(t) @ T_cam_from_tool(0)^-1).
"""

from __future__ import annotations

import cv2
import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.perception import track_fit as fit
from mftool.perception.hands import hand_distance
from mftool.perception.segment import SupportPlane, fit_support_plane
from mftool.perception.track_config import TrackConfig, TrackStep
from mftool.perception.track_features import FeatureTracks, box
from mftool.perception.track_scene import SceneChange


def _gray(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb


def _disk(px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))


def _colours(rgb: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Colours (N, 3) in [0, 1] of the pixels ``uv`` (N, 2) int of an RGB (or grey) image."""
    c = rgb[uv[:, 1], uv[:, 0]].astype(float) / 255.0
    return c if c.ndim == 2 else np.repeat(c[:, None], 3, axis=1)


def _subsample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    return points if len(points) <= n else points[np.sort(rng.choice(len(points), n, replace=False))]


class ToolTracker:
    """Streaming 6-DoF tracker of the tool given its frame-0 mask; ``update`` once per later frame, then
    ``finish`` for every step with lost frames bridged."""

    def __init__(
        self,
        K: pinhole.Intrinsics,
        rgb0: np.ndarray,
        depth0_m: np.ndarray,
        tool_mask0: np.ndarray,
        config: TrackConfig | None = None,
    ) -> None:
        self.K = pinhole.camera(K)
        self.config = c = config or TrackConfig()
        self._rng = np.random.default_rng(c.seed)
        self._shape = depth0_m.shape
        mask0 = np.asarray(tool_mask0, dtype=bool)
        if mask0.shape != self._shape:
            raise InputError(f"tool mask: expected shape {self._shape}, found {mask0.shape}")
        core = cv2.erode(mask0.astype(np.uint8), _disk(c.mask_erode_px)).astype(bool)
        if np.count_nonzero(core & (depth0_m > 0)) < 20:
            core = mask0  # a tiny tool: erosion would leave nothing
        points, uv = pinhole.depth_points(self.K, depth0_m, core)
        if len(points) < 10:
            raise InputError(f"tool mask: only {len(points)} pixels with depth on frame 0; need at least 10")
        # Pixels of the mask that bleed onto the background lie far behind the tool's median depth.
        z = points[:, 2]
        near = np.abs(z - np.median(z)) < max(0.05, 3 * np.median(np.abs(z - np.median(z))) + 0.02)
        self._points, self._uv0 = points[near], uv[near]
        self._model = self._model_cloud(self._points, _colours(rgb0, self._uv0))
        # A long, narrow tool (a knife, a spoon, a hammer's handle) is judged with slack: seen edge-on, a
        # one-pixel misalignment puts it on the background. A compact one (a mug) keeps the exact per-pixel
        # test, which tells its rotations apart better (the slack cost the pour sample's mug 4 degrees).
        half_width = cv2.distanceTransform(mask0.astype(np.uint8), cv2.DIST_L2, 3)[mask0]
        rows, cols = np.nonzero(mask0)
        length = 4.0 * np.sqrt(np.linalg.eigvalsh(np.cov(np.stack([cols, rows]).astype(float)))[-1])
        thin = np.percentile(half_width, 90) <= c.thin_width_ratio * length
        self._slack_px = c.depth_slack_px if thin else 0
        try:
            self._plane: SupportPlane | None = fit_support_plane(
                self.K, depth0_m, cv2.dilate(mask0.astype(np.uint8), _disk(15)).astype(bool), seed=c.seed
            )
        except InputError:
            self._plane = None
        self._kd = cKDTree(np.asarray(self._model.points))
        self._check = _subsample(np.asarray(self._model.points), c.check_points_max, self._rng)
        self._palm_prev: np.ndarray | None = None
        self._palm_before: np.ndarray | None = None  # the previous frame's palm joints, during an update
        self._grip: tuple[np.ndarray, np.ndarray] | None = None  # (palm joints, tool motion) at the grasp
        self._grip_away = 0
        self._joints: dict[int, np.ndarray | None] = {}  # the holding hand's joints per frame, for bridging
        self._sides: dict[int, str | None] = {}  # ... and its handedness
        self._side_last: str | None = None  # the handedness of the last hand seen
        self._held: dict[int, bool] = {}  # whether a hand held the tool at each frame
        self._gray_prev = _gray(rgb0)
        self._scene = SceneChange(depth0_m, mask0, c.change_tol_m, c.change_grow_px, rgb0)
        self._tracks = FeatureTracks(self.K, self._shape, c)
        self._tracks.seed(self._gray_prev, depth0_m, mask0, np.eye(4))
        self._steps: list[TrackStep] = [
            TrackStep(0, np.eye(4), "reference", len(self._tracks), 1.0, 0.0, 1.0, mask0, "frame 0")
        ]
        self._excludes: dict[int, np.ndarray] = {}
        self._good: list[tuple[int, np.ndarray]] = [(0, np.eye(4))]

    @property
    def last_pose(self) -> np.ndarray:
        """The motion M (4, 4) of the last frame where the tool was tracked (identity before any)."""
        return self._good[-1][1]

    @property
    def model_points(self) -> np.ndarray:
        """The tool's points (M, 3) in the camera frame at frame 0, from the frame-0 mask and depth."""
        return self._points

    def _model_cloud(self, points: np.ndarray, colours: np.ndarray) -> o3d.geometry.PointCloud:
        pc = fit.cloud(points, colours)
        extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
        voxel = max(extent / 80.0, 0.001)
        while True:
            down = pc.voxel_down_sample(voxel)
            if len(down.points) <= self.config.model_points_max:
                break
            voxel *= 1.3
        down.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(12))
        down.orient_normals_towards_camera_location(np.zeros(3))
        return down

    # -- ICP -------------------------------------------------------------------------------------------

    def _silhouette(self, M: np.ndarray, dilate_px: int, close_px: int) -> np.ndarray:
        """The tool's model pixels under the motion ``M``, closed by ``close_px`` and grown by ``dilate_px``."""
        h, w = self._shape
        p = se3.apply(M, self._points)
        front = p[:, 2] > 1e-3
        uv = np.round(pinhole.project(self.K, p[front])).astype(int)
        ok = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        img = np.zeros((h, w), np.uint8)
        img[uv[ok, 1], uv[ok, 0]] = 1
        if not ok.any():
            return img.astype(bool)
        x0, y0, x1, y1 = box(uv[ok], dilate_px + close_px + 2, (h, w))
        sub = img[y0:y1, x0:x1]
        if close_px:
            sub = cv2.morphologyEx(sub, cv2.MORPH_CLOSE, _disk(close_px))
        if dilate_px:
            sub = cv2.dilate(sub, _disk(dilate_px))
        img[y0:y1, x0:x1] = sub
        return img.astype(bool)

    def _source(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        exclude: np.ndarray | None,
        starts: list[np.ndarray],
        fg: np.ndarray,
        static: np.ndarray,
    ) -> o3d.geometry.PointCloud | None:
        """The frame's foreground points ``fg`` inside the union of the silhouettes predicted by ``starts``,
        minus ``exclude`` and the support as this frame shows it (:meth:`_off_support`), subsampled and coloured
        from ``rgb``, as ICP's source cloud; None when there are too few."""
        c = self.config
        region = fg & np.logical_or.reduce(
            [self._silhouette(M, c.silhouette_dilate_px, c.mask_close_px) for M in starts]
        )
        if exclude is not None:
            region &= ~exclude
        pts, uv = pinhole.depth_points(self.K, depth_m, region)
        off = self._off_support(pts, depth_m, static)
        pts, uv = pts[off], uv[off]
        if len(pts) < 10:
            return None
        keep = _subsample(np.arange(len(pts)), c.frame_points_max, self._rng)
        return fit.cloud(pts[keep], _colours(rgb, uv[keep]))

    # -- per frame -------------------------------------------------------------------------------------

    def _predict(self) -> np.ndarray:
        """Constant velocity from the last two tracked frames, extrapolated in SE(3) over the frames since (held
        when the last tracked frame is more than 5 frames back)."""
        i_a, M_a = self._good[-2] if len(self._good) > 1 else self._good[-1]
        i_b, M_b = self._good[-1]
        n = len(self._steps)
        if i_a == i_b or n - i_b > 5 or i_b - i_a > 5:
            return M_b
        return se3.interpolate(M_a, M_b, (n - i_a) / (i_b - i_a))

    def _hand_prediction(
        self, hand: np.ndarray | None, M_last: np.ndarray
    ) -> tuple[np.ndarray | None, float]:
        """Update the grip from this frame's ``hand`` joints (21, 3) and return the tool's motion predicted by
        the holding hand (None when no hand holds the tool) and the palm's motion since the previous frame (m,
        0 without a hand). The grip is anchored (palm joints, tool motion) when a hand first comes within
        ``hold_distance_m`` of the tool, re-anchored on each frame whose pose the depth confirms (``update``),
        and released after ``release_frames`` frames away from it."""
        c = self.config
        prev, self._palm_prev = self._palm_prev, hand
        side = self._sides.get(len(self._steps))
        if hand is not None and self._side_last is not None and side != self._side_last:
            # Another hand than the last one seen (the nearest hand changed sides): a palm fit across the two is
            # no motion (a left palm fits a right one turned 180 degrees). The new hand's grip starts here.
            prev = None
            if self._grip is not None:
                self._grip = (hand, M_last)
        if hand is not None:
            self._side_last = side
        self._palm_before = prev
        if hand is None:
            self._grip_away += 1
            if self._grip_away >= c.release_frames:
                self._grip = None
            return None, 0.0
        moved = 0.0
        near = hand_distance(hand, se3.apply(M_last, self._check)) < c.hold_distance_m
        if self._grip is not None and self._good[-1][0] != len(self._steps) - 1:
            near = True  # the tool was lost last frame: its last pose says nothing about the grip now
        self._grip_away = 0 if near else self._grip_away + 1
        if self._grip is None and near:
            # The tool has not moved yet at first contact: anchor on the previous frame's palm when known.
            self._grip = (prev if prev is not None else hand, M_last)
        elif self._grip is not None and self._grip_away >= c.release_frames:
            self._grip = None
        if self._grip is None:
            return None, moved
        moved = fit.palm_shift(self._grip[0], hand)
        T = fit.hand_motion(self._grip[0], hand, c.hand_max_error_m, c.seed)
        return (None if T is None else T @ self._grip[1]), moved

    def update(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        exclude: np.ndarray | None = None,
        hand: np.ndarray | None = None,
        hand_side: str | None = None,
    ) -> TrackStep:
        """Track the tool into the next frame: colour (H, W, 3) uint8 RGB, depth (H, W) m (0 = invalid),
        ``exclude`` (H, W) bool pixels known not to be the tool (the hand), or None; ``hand`` (21, 3) the
        camera-frame joints (NaN where unknown) of the hand nearest the tool, or None, and ``hand_side`` its
        handedness ("left" | "right"; None when unknown: then every hand is taken to be the same one)."""
        c = self.config
        if depth_m.shape != self._shape:
            raise InputError(
                f"frame {len(self._steps)}: expected a {self._shape} image, found {depth_m.shape}"
            )
        excl = None if exclude is None else np.asarray(exclude, bool)
        joints = None if hand is None else np.asarray(hand, float).reshape(21, 3)
        self._joints[len(self._steps)] = joints
        self._sides[len(self._steps)] = None if joints is None else hand_side
        gray = _gray(rgb)
        index = len(self._steps)
        M_last = self._good[-1][1]
        M_pred = self._predict()
        M_hand, palm_moved = self._hand_prediction(joints, M_last)
        self._held[index] = self._grip is not None
        static = self._scene.static(depth_m)
        fg = self._scene.foreground(depth_m)
        uv_before = self._tracks.uv.copy()
        ok = self._tracks.flow(self._gray_prev, gray)
        if len(ok):  # a track that landed on the unchanged frame-0 scene is on the background, not the tool
            ui = self._tracks.pixels()
            ok &= ~static[ui[:, 1], ui[:, 0]]
        flow = self._tracks.motion(uv_before, ok, excl)
        self._tracks.keep(ok)
        self._gray_prev = gray
        still = self._is_still(flow, palm_moved, joints, M_last, excl)
        # Where the tracks cannot say (too few on a textureless tool) whether a hand near the tool moved it, the
        # tool's frame-0 view can; tracks that moved outweigh it (a large tool's first small steps keep most of
        # its view). With no hand near, nothing pulls a resting tool: the fits judge as before.
        rest = (
            not still
            and joints is not None
            and (flow is None or flow < c.still_px)
            and self._at_rest(rgb, depth_m, excl)
        )
        if still or rest:
            # Nothing moved: keep the pose (no ICP jitter; the frames before the grasp stay at identity), and
            # re-anchor the grip here, since a hand that has not moved the tool yet does not hold it yet.
            if self._grip is not None and joints is not None:
                self._grip = (joints, M_last)
            note = "at rest: its frame-0 view unchanged" if rest else "still"
            return self._accept(index, M_last, depth_m, excl, fg, 0, 1.0, 0.0, 1.0, gray, note, 1.0)
        M_feat, k, ratio = self._tracks.fit(depth_m, excl)
        starts = [(M_pred, "prediction")]
        if M_feat is not None:
            starts.append((M_feat, "features"))
        if M_hand is not None:
            # The palm's rotation follows a tool's loosely (fingers roll a knife's handle); its translation
            # is the stronger cue: also try the last rotation moved with the hand.
            shift = se3.apply(M_hand, self._centre()) - se3.apply(M_last, self._centre())
            starts.append((M_hand, "hand"))
            starts.append((se3.make(np.eye(3), shift) @ M_last, "hand translation"))
        src = self._source(rgb, depth_m, excl, [M for M, _ in starts], fg, static)
        cands = [(M, 0.0, 0.0, f"{how} alone") for M, how in starts if how != "prediction"]
        if src is not None:
            cands += [(*self._icp(src, M, M_last), f"ICP from {how}") for M, how in self._distinct(starts)]
        best, notes = None, []
        # The hand holds the tool now when it is at the tool's last pose: one that drew back from a tool it
        # had touched but not closed on (a hand hovering over a resting knife) does not pull the fits to it.
        held = self._grip is not None and joints is not None and self._grip_away == 0
        grasped = self._grasped() if held else self._check
        for M, f, r, how in cands:
            chk = fit.depth_check(
                self.K, M, self._check, depth_m, excl, c.depth_tol_m, static, self._slack_px
            )
            if chk.contradiction > c.max_contradiction:
                continue
            hidden = chk.hand >= 0.3 * chk.n
            if chk.support < c.min_depth_support and not (how.startswith("hand") and hidden):
                continue  # no fit without depth evidence, unless the held tool is hidden in the hand
            if how.endswith("alone") and chk.support < c.alone_support and not hidden:
                continue  # an unrefined fit needs more evidence than ICP's
            if held and hand_distance(joints, se3.apply(M, grasped)) > c.held_gate_m:
                continue  # a held tool stays in the hand, by the part it is held by
            if how.startswith("ICP") and r > c.icp_max_rmse_m:
                continue
            score = chk.score + 0.5 * self._tracks.agree(M) - (1.0 if how == "features alone" else 0.0)
            if M_hand is not None:
                ang, dist = fit.pose_gap(M, M_hand, self._centre())
                score -= c.hand_prior_weight * min(
                    1.0, (ang / c.hand_prior_deg) ** 2 + (dist / c.hand_prior_m) ** 2
                )
            ang = fit.pose_gap(M, M_pred, self._centre())[0]
            score -= c.turn_prior_weight * min(1.0, (ang / c.turn_prior_deg) ** 2)
            if best is None or score > best[0]:
                best = (score, M, f, r, how, chk)
        if best is None:
            self._excludes[index] = excl
            note = f"lost: {k} feature inliers" + ("" if M_hand is None else ", hand held")
            step = TrackStep(index, M_pred, "bridged", k, ratio, 0.0, 0.0, np.zeros(self._shape, bool), note)
            self._steps.append(step)
            return step
        _, M, f, r, how, chk = best
        if self._grip is not None and joints is not None and chk.support >= c.reseed_support:
            # Re-anchor the grip on every pose the depth confirms: the hand then predicts the tool's motion
            # since the last such frame. An anchor kept from first contact goes stale while the hand slides
            # along a resting tool before closing on it (a knife: 10 cm between touching the blade and
            # lifting by the handle), and its prediction, 10 cm off, pulled the fits along the blade.
            self._grip = (joints, M)
        notes.append(f"from {how}; depth support {chk.support:.2f}")
        return self._accept(index, M, depth_m, excl, fg, k, ratio, r, f, gray, "; ".join(notes), chk.support)

    def _accept(
        self,
        index: int,
        M: np.ndarray,
        depth_m,
        excl,
        fg,
        k: int,
        ratio: float,
        rmse: float,
        fitness: float,
        gray,
        note: str,
        support: float,
    ) -> TrackStep:
        c = self.config
        self._good.append((index, M))
        mask = self.mask(M, depth_m, excl)
        if len(self._tracks) < c.reseed_below and support >= c.reseed_support:
            # Only from a pose the depth confirms, and only on the foreground: features seeded from a wrong
            # pose would hold it.
            core = cv2.erode(mask.astype(np.uint8), _disk(2)).astype(bool) & fg
            self._tracks.seed(gray, depth_m, core, M)
        step = TrackStep(index, M, "tracked", k, ratio, rmse, fitness, mask, note)
        self._steps.append(step)
        return step

    def _grasped(self) -> np.ndarray:
        """The model points (K, 3), frame 0, that the grip's hand touched when it was anchored (within
        ``hold_distance_m`` of its joints; the nearest one when none is): a knife swung about the hand keeps a
        point of its 20 cm blade near some joint, but not its handle in the fist."""
        J, M = self._grip
        J = J[np.isfinite(J).all(axis=1)]
        if len(J) == 0:
            return self._check
        d = np.linalg.norm(se3.apply(M, self._check)[:, None] - J[None], axis=-1).min(axis=1)
        near = d < self.config.hold_distance_m
        return self._check[near] if near.any() else self._check[[int(np.argmin(d))]]

    def _distinct(self, starts: list[tuple[np.ndarray, str]]) -> list[tuple[np.ndarray, str]]:
        """``starts`` without those within 1 mm and 0.5 degrees of an earlier one (ICP from there lands on
        the same fit: half the ICP time on a steadily tracked frame)."""
        kept: list[tuple[np.ndarray, str]] = []
        for M, how in starts:
            gaps = [fit.pose_gap(M, K, self._centre()) for K, _ in kept]
            if all(ang > 0.5 or dist > 0.001 for ang, dist in gaps):
                kept.append((M, how))
        return kept

    def _icp(self, src: o3d.geometry.PointCloud, M0: np.ndarray, M_last: np.ndarray):
        """ICP from ``M0``: (M, fitness, rmse). A start far from the last pose (a coarse video, a fast tool)
        first gets a coarse pass with a reach of up to ``icp_coarse_m``, grown with the predicted step."""
        c = self.config
        step = fit.pose_gap(M0, M_last, self._centre())[1]
        if step > c.icp_max_distance_m / 2:
            reach = min(c.icp_coarse_m, max(c.icp_max_distance_m, 1.5 * step))
            M0 = fit.icp(src, self._model, M0, reach, c.icp_iterations // 2)[0]
        return fit.icp(src, self._model, M0, c.icp_max_distance_m, c.icp_iterations, c.icp_lambda_geometric)

    def _is_still(
        self,
        flow: float | None,
        palm_moved: float,
        joints: np.ndarray | None,
        M_last: np.ndarray,
        excl: np.ndarray | None,
    ) -> bool:
        """Whether the tool kept still since the previous (tracked) frame: the live tracks off the hand moved
        less than ``still_px`` and most of them lie on the tool's silhouette at its last pose (tracks left on
        the background say nothing about the tool), and, unless ``still_trusted_tracks`` of them lie on the
        tool, no holding hand's palm moved more than ``still_hand_m`` from the grip or ``still_palm_step_m``
        since the previous frame (a hand reaching over a resting tool does not move it; a textureless tool's
        few tracks are not enough to say so)."""
        c = self.config
        if self._good[-1][0] != len(self._steps) - 1 or flow is None or flow >= c.still_px:
            return False
        ui = self._tracks.pixels()
        if excl is not None:
            ui = ui[~excl[ui[:, 1], ui[:, 0]]]
        on = self._silhouette(M_last, c.silhouette_dilate_px, c.mask_close_px)[ui[:, 1], ui[:, 0]]
        if not len(on) or on.mean() < c.still_on_tool:
            return False
        if self._grip is not None and joints is not None and on.sum() < c.still_trusted_tracks:
            step = 0.0 if self._palm_before is None else fit.palm_shift(self._palm_before, joints)
            if palm_moved >= c.still_hand_m or step >= c.still_palm_step_m:
                return False
        return True

    def _at_rest(self, rgb: np.ndarray, depth_m: np.ndarray, excl: np.ndarray | None) -> bool:
        """Whether the tool, not moved since frame 0, still lies there: its frame-0 view is unchanged where
        visible (:meth:`SceneChange.unchanged`)."""
        c = self.config
        if len(self._good) != len(self._steps) or not np.array_equal(self._good[-1][1], np.eye(4)):
            return False
        share = self._scene.unchanged(rgb, depth_m, excl, c.rest_colour_tol, c.rest_visible)
        return share is not None and share >= c.rest_share

    def _off_support(self, pts: np.ndarray, depth_m: np.ndarray, static: np.ndarray) -> np.ndarray:
        """(N,) True for the points (N, 3) more than ``plane_clear_m`` clear of the support as this frame shows
        it: the frame-0 plane moved by the median distance from it of the unchanged scene (``static`` (H, W)
        bool, every ``support_stride_px``-th pixel) within ``support_window_m`` of it (the plane as fitted
        with fewer than 30 such pixels). A time-of-flight camera's whole image drifts by millimetres over a
        recording (the simulator's: -2 to +5 mm on the cut fixture) and a fitted plane is a millimetre or two
        off, and a clearance of 6 mm from the fixed frame-0 plane took in or left out the table round a
        resting knife by both: 2.5 mm on the plane moved the cut, scoop, brush and pound samples' t_f by 13
        to 47 frames. (The scene round the tool alone holds the target's surface, a plate or a tub's rim.)"""
        c = self.config
        if self._plane is None:
            return np.ones(len(pts), bool)
        k = c.support_stride_px
        sub = np.zeros(static.shape, bool)
        sub[::k, ::k] = static[::k, ::k]
        seen = self._plane.distance(pinhole.depth_points(self.K, depth_m, sub)[0])
        seen = seen[np.abs(seen) < c.support_window_m]
        shift = float(np.median(seen)) if len(seen) >= 30 else 0.0
        return self._plane.distance(pts) - shift > c.plane_clear_m

    def _centre(self) -> np.ndarray:
        return self._points.mean(axis=0)

    def mask(
        self, M: np.ndarray, depth_m: np.ndarray | None = None, exclude: np.ndarray | None = None
    ) -> np.ndarray:
        """The tool's mask (H, W) bool under the motion ``M``: its projected model points closed; with
        ``depth_m``, also the pixels in a band round it whose points lie within ICP reach of the moved model;
        minus ``exclude``."""
        c = self.config
        mask = self._silhouette(M, 0, c.mask_close_px)
        if depth_m is not None:
            band = self._silhouette(M, c.silhouette_dilate_px, c.mask_close_px) & ~mask
            pts, uv = pinhole.depth_points(self.K, depth_m, band)
            if len(pts):
                local = se3.apply(se3.inverse(M), pts)
                near = self._kd.query(local, distance_upper_bound=c.icp_max_distance_m / 2)[0] < np.inf
                mask[uv[near, 1], uv[near, 0]] = True
        if exclude is not None:
            mask &= ~exclude
        return mask

    def _carried(self, good: dict[int, np.ndarray], a: int, i: int, b: int | None) -> np.ndarray | None:
        """The lost frame ``i``'s motion carried by the palm of a hand that held the tool at tracked frame
        ``a`` (a tool in a hand moves with it), its drift at the next tracked frame ``b`` spread over the gap;
        None when no hand held it at ``a`` or the palm is not known at ``i``."""
        c = self.config
        J_a, J_i = self._joints.get(a), self._joints.get(i)
        if J_a is None or J_i is None or self._sides.get(a) != self._sides.get(i):
            return None
        if not (self._held.get(a) or self._held.get(i)):
            return None
        T = fit.hand_motion(J_a, J_i, 2 * c.hand_max_error_m, c.seed)
        if T is None:
            return None
        M = T @ good[a]
        J_b = None if b is None or self._sides.get(b) != self._sides.get(a) else self._joints.get(b)
        T_b = None if J_b is None else fit.hand_motion(J_a, J_b, 2 * c.hand_max_error_m, c.seed)
        if T_b is not None:  # close the loop on the next measured pose
            D = good[b] @ se3.inverse(T_b @ good[a])
            M = se3.interpolate(np.eye(4), D, (i - a) / (b - a)) @ M
        return M

    def finish(self) -> list[TrackStep]:
        """Every step so far, lost frames bridged (status "bridged", the note says how): carried by the palm of
        the hand holding the tool when its joints are known, else interpolated in SE(3) between the tracked
        frames either side (held from the last tracked frame at the end)."""
        good = dict(self._good)
        idx = np.array(sorted(good))
        carried: tuple[int, int, np.ndarray] | None = None  # (tracked frame, frame, motion) of the last carry
        out = []
        for step in self._steps:
            if step.status != "bridged" or step.frame_index in good:
                out.append(step)
                continue
            i = step.frame_index
            before, after = idx[idx < i], idx[idx > i]
            a = int(before[-1])
            b = int(after[0]) if len(after) else None
            M = self._carried(good, a, i, b)
            if M is not None:
                how = f"carried by the holding hand's palm from tracked frame {a}"
                carried = (a, i, M)
            elif carried is not None and carried[0] == a and self._joints.get(i) is None:
                M = carried[2]  # the hand went unseen for a moment: it holds the tool where it was last seen
                how = f"held where the holding hand was last seen (frame {carried[1]})"
            elif b is not None:
                M = se3.interpolate(good[a], good[b], (i - a) / (b - a))
                how = f"interpolated in SE(3) between tracked frames {a} and {b}"
            else:
                M = good[a]
                how = f"held from tracked frame {a} (no later tracked frame)"
            mask = self.mask(M, None, self._excludes.get(i))
            out.append(
                TrackStep(
                    i,
                    M,
                    "bridged",
                    step.inliers,
                    step.inlier_ratio,
                    step.rmse_m,
                    step.fitness,
                    mask,
                    f"{step.note}; bridged: pose {how}, not measured",
                )
            )
        return out
