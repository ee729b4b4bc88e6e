import json
import re
from collections import Counter
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from mftool.cli.main import main
from mftool.errors import ConfigError, InputError
from mftool.geometry import se3
from mftool.geometry.function_frame import function_frame
from mftool.sim import assets

NAMES = list(assets.spec_paths())
TOOLS = [e.name for e in assets.catalog() if e.role == "tool"]


def test_catalog_has_five_tools_per_function_and_one_target_each():
    entries = assets.catalog()
    tools = [e for e in entries if e.role == "tool"]
    targets = {e.name: e for e in entries if e.role == "target"}
    assert len(tools) == 25 and len(targets) == 5
    for fn in assets.FUNCTIONS:
        levels = Counter(e.level for e in tools if e.function == fn)
        assert levels == {"demo": 1, "instance": 2, "category": 2}, fn
        assert [t.function for t in targets.values()].count(fn) == 1
    for e in tools:
        assert targets[e.default_target].function == e.function, e.name
    assert {e.name for e in entries} == set(NAMES)  # each file's `name` is its stem


@pytest.mark.parametrize("name", NAMES)
def test_spec_builds_a_valid_render_mesh(name):
    model = assets.build(name)
    mesh = assets.render_mesh(model)
    v, f = mesh.vertices, mesh.faces
    assert v.dtype == np.float64 and f.dtype == np.int32 and np.isfinite(v).all()
    assert f.min() >= 0 and f.max() < len(v)
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    assert area.min() > 1e-10
    assert mesh.face_rgb.shape == (len(f), 3) and mesh.face_rgb.dtype == np.uint8
    assert set(np.unique(mesh.face_part)) == set(range(len(model.parts)))
    lo, hi = v.min(axis=0), v.max(axis=0)
    assert 0.05 <= (hi - lo).max() <= 0.40 and (hi - lo).min() >= 0.005  # hand-held and table-top sizes
    if model.role == "tool":
        np.testing.assert_allclose((lo + hi) / 2, 0, atol=1e-9)  # origin at p_center
    else:
        np.testing.assert_allclose([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]], 0, atol=1e-9)
    # T_rest puts the lowest point on the table, at the origin.
    assert se3.apply(model.T_rest, v)[:, 2].min() == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(model.T_rest[:2, 3], 0)


@pytest.mark.parametrize("name", NAMES)
def test_spec_builds_physics_geoms_that_mujoco_steps(name):
    model = assets.build(name)
    geoms = assets.physics_geoms(model)
    assert {g.part for g in geoms} == {p.name for p in model.parts}
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="obj", pos=[0, 0, 0.3])
    body.add_freejoint()
    kinds = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    kinds |= {"capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
    for g in geoms:
        assert all(s > 0 for s in g.size)
        pq = se3.to_pq(g.T_obj_from_geom)
        size = [*g.size, 0, 0][:3]
        body.add_geom(type=kinds[g.shape], size=size, pos=pq[:3], quat=[pq[6], *pq[3:6]], density=500)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d)
    assert np.isfinite(d.qpos).all() and d.qpos[2] < 0.3  # it fell under gravity


@pytest.mark.parametrize("name", TOOLS)
def test_tool_keypoints_lie_on_their_parts_surface(name):
    model = assets.build(name, shape_seed=3)
    kp = model.keypoints
    assert set(kp) == {"function", "grasp", "center"}
    assert assets.surface_distance(model, np.stack([kp["function"], kp["grasp"]])).max() < 0.002
    for key, part in (("function", model.interaction_part), ("grasp", model.handle_part)):
        only = assets.ObjectModel(**{**vars(model), "parts": (model.part(part),)})
        assert assets.surface_distance(only, kp[key][None])[0] < 0.002, (key, part)
    np.testing.assert_array_equal(kp["center"], 0)
    function_frame(kp["function"], kp["grasp"], kp["center"])  # not collinear


def _ranges(name: str) -> dict[str, tuple[float, float]]:
    params = yaml.safe_load(assets.spec_paths()[name].read_text()).get("params", {})
    return {k: tuple(v) for k, v in params.items() if isinstance(v, list)}


@pytest.mark.parametrize("name", NAMES)
def test_shape_seed_draws_within_ranges_and_repeats(name):
    ranges = _ranges(name)
    assert ranges, "every spec randomises some dimension"
    models = [assets.build(name, s) for s in range(4)]
    for m in models:
        for k, (lo, hi) in ranges.items():
            assert lo <= m.params[k] <= hi
    assert len({tuple(round(m.params[k], 12) for k in ranges) for m in models}) == 4
    a, b = assets.build(name, 2), models[2]
    np.testing.assert_array_equal(assets.render_mesh(a).vertices, assets.render_mesh(b).vertices)
    for k in a.keypoints:
        np.testing.assert_array_equal(a.keypoints[k], b.keypoints[k])


def _signature(model):
    extent = np.ptp(assets.render_mesh(model).vertices, axis=0)
    return extent, Counter(p.shape for p in model.parts)


@pytest.mark.parametrize("fn", assets.FUNCTIONS)
def test_category_variants_differ_from_the_demo_tool(fn):
    entries = [e for e in assets.catalog() if e.function == fn and e.role == "tool"]
    demo = next(e for e in entries if e.level == "demo")
    extent0, shapes0 = _signature(assets.build(demo.name))
    for e in entries:
        if e.level == "instance":
            assert e.category == demo.category
        if e.level == "category":
            assert e.category != demo.category
            extent, parts = _signature(assets.build(e.name))
            ratio = np.maximum(extent / extent0, extent0 / extent)
            assert parts != shapes0 or ratio.max() > 1.3, e.name


def test_containers_hold_particles_in_mujoco():
    """Spheres of 7 mm dropped into the mug and onto the spoon stay inside their shells."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    cavities = []
    for k, name in enumerate(("mug", "spoon")):
        model = assets.build(name)
        at = se3.make(np.eye(3), [0.3 * k, 0, 0]) @ model.T_rest
        shell = model.part(model.interaction_part)
        radius = shell.size[0] - shell.size[1]
        for g in assets.physics_geoms(model):
            pq = se3.to_pq(at @ g.T_obj_from_geom)
            size = [*g.size, 0, 0][:3]
            kind = mujoco.mjtGeom.mjGEOM_BOX if g.shape == "box" else mujoco.mjtGeom.mjGEOM_CAPSULE
            kind = mujoco.mjtGeom.mjGEOM_CYLINDER if g.shape == "cylinder" else kind
            spec.worldbody.add_geom(
                type=kind, size=size, pos=pq[:3], quat=[pq[6], *pq[3:6]], solref=[0.004, 1]
            )
        centre = se3.apply(at, shell.T_obj_from_part[:3, 3])
        cavities.append((centre, radius))
        for i in range(4):
            ball = spec.worldbody.add_body(
                pos=centre + np.array([0.004 * (i % 2), 0.004 * (i // 2), 0.03 + 0.01 * i])
            )
            ball.add_freejoint()
            ball.add_geom(
                type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.0035, 0, 0], mass=0.001, solref=[0.004, 1]
            )
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=500)
    balls = d.xpos[1:].reshape(2, 4, 3)
    for (centre, radius), pos in zip(cavities, balls, strict=True):
        assert np.linalg.norm(pos[:, :2] - centre[:2], axis=1).max() < radius
        assert pos[:, 2].min() > 0.004  # on the floor of the shell, not on the table


README_SPEC = re.search(r"```yaml\n(.*?)```", (assets.SPEC_DIR / "README.md").read_text(), re.S).group(1)


def test_the_readme_example_builds_from_a_user_path(tmp_path):
    path = tmp_path / "my_mug.yaml"
    path.write_text(README_SPEC)
    model = assets.build(path, shape_seed=5)
    assert model.name == "mug" and model.role == "tool" and model.level == "demo"
    assert (
        assets.surface_distance(
            model, np.stack([model.keypoints["function"], model.keypoints["grasp"]])
        ).max()
        < 0.002
    )


def _user_spec(tmp_path: Path, **changes) -> Path:
    doc = yaml.safe_load(README_SPEC) | changes
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"keypoints": {"function": {"part": "body", "at": [0, 0, 0.2]}, "grasp": {"at": [0, 0, 0]}}},
            "mm off",
        ),
        ({"keypoints": {"function": {"at": [0, 0, 0]}}}, "grasp missing"),
        ({"params": {"r": "__import__('os').getcwd()"}}, "unsupported expression"),
        ({"params": {"r": [0.05, 0.04]}}, "is empty"),
        ({"handle": "lid"}, "`handle` must name one of the parts"),
        ({"parts": [{"name": "body", "shape": "cone", "size": [1]}]}, "unknown shape"),
        ({"function": "juggle"}, "`function` must be"),
        ({"level": "target"}, "`level` must be a string \\(one of demo, instance, category\\)"),
        ({"grasp_approach": [0, 1, 0]}, "`grasp_approach` must be a non-zero direction with no y component"),
        (
            {
                "parts": [{"name": "body", "shape": "cylinder", "size": [0.03, 0.05], "pos": [0, 0, 0.05]}],
                "keypoints": {
                    "function": {"part": "body", "at": [0, 0, 0.1]},
                    "grasp": {"part": "body", "at": [0, 0, 0]},
                },
                "handle": "body",
                "interaction": "body",
            },
            "collinear",
        ),
    ],
)
def test_bad_specs_raise_config_errors_naming_the_file(tmp_path, changes, message):
    path = _user_spec(tmp_path, **changes)
    with pytest.raises(ConfigError, match=message) as info:
        assets.build(path)
    assert str(path) in str(info.value)


def test_unknown_names_and_bare_meshes_are_explained(tmp_path):
    with pytest.raises(ConfigError, match=r"known: .*mug"):
        assets.build("teacup")
    with pytest.raises(InputError, match="needs a spec file"):
        assets.build(tmp_path / "cup.obj")
    with pytest.raises(InputError, match="no such spec file"):
        assets.build(tmp_path / "nope.yaml")
    with pytest.raises(InputError, match="shape seed must be a non-negative integer"):
        assets.build("mug", -1)


def test_cli_lists_25_tools_with_level_and_default_target(capsys):
    assert main(["sim", "tools", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["tools"]) == 25 and len(out["targets"]) == 5
    assert {t["level"] for t in out["tools"]} == {"demo", "instance", "category"}
    assert all(t["default_target"] in {g["name"] for g in out["targets"]} for t in out["tools"])
    assert main(["sim", "tools", "--function", "pound"]) == 0
    text = capsys.readouterr().out
    assert "hammer" in text and "nail_block" in text and "mug" not in text


def test_the_teapot_pours_through_its_spout_and_nowhere_else():
    import open3d as o3d

    model = assets.build("teapot")
    spout = model.part("spout")
    d = spout.T_obj_from_part[:3, 2]  # the spout's axis, rising toward +x
    assert d[0] > 0.5 and d[2] > 0.5
    # From inside the pot along the spout's axis the way is open, in the render mesh and in the physics
    # compound; turned 90 degrees about the vertical, the same ray meets the body's wall.
    start = se3.apply(spout.T_obj_from_part, [0.0, 0.0, -spout.size[2]]) - 0.03 * d
    side = np.array([-d[1], d[0], d[2]])
    mesh = assets.render_mesh(model)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(mesh.vertices.astype(np.float32)), o3d.core.Tensor(mesh.faces.astype(np.uint32))
    )
    t = scene.cast_rays(o3d.core.Tensor(np.array([[*start, *d], [*start, *side]], dtype=np.float32)))[
        "t_hit"
    ].numpy()
    assert np.isinf(t[0]) and t[1] < 0.1
    spec = mujoco.MjSpec()
    kinds = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    kinds |= {"capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
    for g in assets.physics_geoms(model):
        pq = se3.to_pq(g.T_obj_from_geom)
        spec.worldbody.add_geom(
            type=kinds[g.shape], size=[*g.size, 0, 0][:3], pos=pq[:3], quat=[pq[6], *pq[3:6]]
        )
    m = spec.compile()
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    gid = np.zeros(1, np.int32)
    assert mujoco.mj_ray(m, data, start, d, None, 1, -1, gid) == -1
    assert 0 < mujoco.mj_ray(m, data, start, side, None, 1, -1, gid) < 0.1
