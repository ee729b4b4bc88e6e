"""The tool tracker's options (:class:`TrackConfig`) and its per-frame result (:class:`TrackStep`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Status = Literal["reference", "tracked", "bridged"]


@dataclass(frozen=True)
class TrackConfig:
    """Tracker settings; pixel sizes are at the image's own resolution."""

    features_max: int = 150  # corners kept on the tool
    feature_quality: float = 0.005  # Shi-Tomasi quality level (low: textureless tools still give corners)
    feature_min_distance_px: int = 3
    reseed_below: int = 40  # re-detect corners when fewer live tracks remain
    lk_window_px: int = 15
    lk_levels: int = 3
    fb_max_px: float = 1.0  # forward-backward disagreement that drops a track
    crop_margin_px: int = 48  # margin round the predicted tool for LK and ICP crops
    ransac_max_error_m: float = 0.008
    min_inliers: int = 8  # feature fit accepted with at least this many RANSAC inliers
    mask_erode_px: int = 2  # frame-0 mask erosion before taking the tool's points (detector masks bleed)
    model_points_max: int = 2500  # ICP model cloud size after voxel downsampling
    frame_points_max: int = 2500  # ICP source points per frame
    check_points_max: int = 600  # model points projected to check a candidate against depth
    icp_max_distance_m: float = 0.012
    icp_iterations: int = 25
    # Below 1: coloured ICP, the photometric term weighted 1 - this (0.9 helps textured symmetric tools in the
    # simulator, but on the real wipe it held the eraser on the ledge it had left: off by default).
    icp_lambda_geometric: float = 1.0
    icp_coarse_m: float = 0.04  # the farthest reach of ICP's coarse pass when the predicted step is large
    icp_min_fitness: float = 0.25  # ICP fit accepted alone (without features) above this fitness
    icp_max_rmse_m: float = 0.006
    plane_clear_m: float = (
        0.006  # frame points this near the support as the frame shows it are left out of ICP
    )
    support_stride_px: int = 4  # the support is seen in every this-many-th pixel of the unchanged scene
    support_window_m: float = 0.01  # ... within this of the frame-0 support plane
    silhouette_dilate_px: int = 5  # growth of the projected silhouette when taking the frame's points
    mask_close_px: int = 5
    depth_tol_m: float = 0.01  # a model point agrees with the frame's depth within this
    depth_slack_px: int = 2  # a thin tool's model point is compared with the depth this many pixels round it
    # A tool is thin when 90 % of its frame-0 mask lies within this share of its length (4 standard deviations
    # along its main axis) from its edge: knives, spoons, hammers and brushes 0.04-0.12, mugs 0.24-0.25.
    thin_width_ratio: float = 0.15
    min_depth_support: float = 0.15  # share of projected model points agreeing with depth to accept a fit
    max_contradiction: float = 0.6  # share of seen model points the camera sees past: above, a fit fails
    still_px: float = 0.3  # median track motion (px) below which the tool is taken not to have moved
    still_hand_m: float = 0.015  # ... and the holding hand's palm centre moved less than this from the grip
    hold_distance_m: float = 0.03  # a hand joint this near the tool's points holds it
    release_frames: int = 3  # the hand lets go after this many frames away from the tool
    hand_max_error_m: float = 0.015  # palm joint outlier threshold of the hand-motion fit
    hand_prior_deg: float = 30.0  # scale of the penalty for straying from the held hand's prediction
    hand_prior_m: float = 0.015
    hand_prior_weight: float = 0.4
    turn_prior_deg: float = (
        30.0  # scale of the penalty for turning away from the constant-velocity prediction
    )
    turn_prior_weight: float = 0.1
    change_tol_m: float = (
        0.01  # depth change from frame 0 (at 1 m; grows with depth squared) that is not noise
    )
    change_grow_px: int = 4  # growth of the tool's frame-0 region, which is never static scene
    still_on_tool: float = 0.8  # share of the still tracks that must lie on the tool's silhouette to hold
    still_palm_step_m: float = 0.004  # ... and the holding palm moved less than this since the last frame
    still_trusted_tracks: int = (
        10  # ... unless this many still tracks lie on the tool: they outweigh the palm
    )
    # Before the tool first moves, it still lies at its frame-0 pose while this share of its visible frame-0
    # pixels keep their colour (within rest_colour_tol of 255) and depth (a resting knife 0.83-1.0 with a hand
    # over it, a lifting one below 0.5 within 2 frames), provided rest_visible of them are visible.
    rest_share: float = 0.7
    rest_colour_tol: int = 25
    rest_visible: float = 0.15
    reseed_support: float = 0.35  # depth support a pose needs for new features to be seeded from it
    alone_support: float = 0.35  # depth support a features-only or hand-only candidate needs
    held_gate_m: float = 0.05  # a held tool's candidate with no model point this near a hand joint fails
    seed: int = 0


@dataclass(frozen=True)
class TrackStep:
    """The tool at one frame: its motion ``M`` (4, 4) since frame 0 in the camera frame (p_t = M p_0), how it
    was obtained (``status``), the fit quality (feature RANSAC ``inliers`` and ``inlier_ratio``, ICP
    ``fitness`` and inlier ``rmse_m``), its ``mask`` (H, W) bool, and a ``note``."""

    frame_index: int
    M: np.ndarray
    status: Status
    inliers: int
    inlier_ratio: float
    rmse_m: float
    fitness: float
    mask: np.ndarray
    note: str = ""
