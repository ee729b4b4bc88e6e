"""The MuJoCo world of a check: every tool and target builds, particles start where they belong, the held
tool follows the end effector, and the nail yields plastically."""

import numpy as np
import pytest
from sim_scenes import make_scene

from mftool.geometry import se3
from mftool.sim import assets, physics
from mftool.sim.cavity import cavity

TOOLS = [e for e in assets.catalog() if e.role == "tool"]


def _world(function: str, tool_name: str, target_name: str, **config):
    tool, target = assets.build(tool_name, 0), assets.build(target_name, 0)
    T_tool = se3.make(np.eye(3), np.array([0.5, -0.12, 0.0])) @ tool.T_rest
    T_target = se3.make(np.eye(3), np.array([0.55, 0.1, 0.0])) @ target.T_rest
    cfg = physics.PhysicsConfig(dt_s=0.004, **config)
    return physics.build_world(function, tool, target, T_tool, T_target, T_tool, cfg), tool, target


@pytest.mark.parametrize("entry", TOOLS, ids=[e.name for e in TOOLS])
def test_every_tool_builds_a_world_with_its_default_target(entry):
    world, tool, _target = _world(entry.function, entry.name, entry.default_target, particles=20)
    assert world.model.nbody >= 4 and world.tool_geoms and world.target_geoms
    assert world.model.body_mass[world.tool_body] == pytest.approx(tool.mass_kg)
    for _ in range(25):
        world.step()
    assert np.all(np.isfinite(world.data.qpos))
    if entry.function == "pour":  # the particles start (and stay) inside the tool's cavity
        T, r_in, z0, _z1 = cavity(tool)
        q = se3.apply(se3.inverse(world.tool_pose() @ T), world.particle_positions())
        assert len(q) == 20 and np.all(np.hypot(q[:, 0], q[:, 1]) < r_in) and np.all(q[:, 2] > z0 - 1e-3)


def test_held_tool_follows_the_end_effector():
    world, _tool, _ = _world("cut", "knife", "cutting_board")
    T0 = world.tool_pose()
    goal = T0.copy()
    goal[2, 3] += 0.05
    world.set_ee(goal)
    for _ in range(100):
        world.step()
    assert np.linalg.norm(world.tool_pose()[:3, 3] - goal[:3, 3]) < 0.005


def test_scoop_particles_heap_in_the_container_and_brush_crumbs_lie_on_the_plate():
    world, _, target = _world("scoop", "spoon", "tub")
    T, r_in, z0, _ = cavity(target)
    q = se3.apply(se3.inverse(world.T_base_from_target @ T), world.particle_positions())
    assert len(q) > 50 and np.all(np.hypot(q[:, 0], q[:, 1]) < r_in) and q[:, 2].max() > z0 + 0.02
    world, _, target = _world("brush", "brush", "plate")
    p = world.particle_positions()
    top = se3.apply(world.T_base_from_target, target.keypoints["interaction"])
    assert len(p) == physics.PARTICLES["brush"][0] and np.all(np.abs(p[:, 2] - top[2]) < 0.01)


def test_nail_holds_against_a_push_and_does_not_creep():
    """A push far above the yield force only bends the nail, which springs back; strikes are tested through
    the pound judge (tests/sim/test_checks.py)."""
    world, _, _ = _world("pound", "hammer", "nail_block")
    for _ in range(50):
        world.step()
    assert world.nail_depth_m() == pytest.approx(0.0, abs=1e-4)  # it does not creep under gravity
    dof = world.model.jnt_dofadr[world.nail_joint]
    for _ in range(50):  # a steady push: ten times the yield force
        world.data.qfrc_applied[dof] = -10 * physics.NAIL_YIELD_N
        world.step()
    pressed = world.nail_depth_m()
    world.data.qfrc_applied[dof] = 0.0
    for _ in range(100):
        world.step()
    assert pressed > 0.005 and world.nail_set_m() == 0.0  # bent in, not driven
    assert world.nail_depth_m() == pytest.approx(0.0, abs=5e-4)  # and back


def test_scene_layout_rebuilds_the_objects_from_gt_scene():
    tool, target, T_tool, T_target = physics.scene_layout(make_scene("pour"))
    assert (tool.name, target.name) == ("mug", "bowl") and T_tool.shape == T_target.shape == (4, 4)
