"""Rendering checks on real EGL frames of a real world: what a visitor would notice.

The world is stepped for a second (apples settle on the table), then the creature's joints
are put back to the rest pose, because the uncontrolled body slumps below the table top.
Frames are 640x360 without multisampling so that the whole file runs in seconds on llvmpipe.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.config import Config, load_config
from app.physics import Physics
from app.render import meshes
from app.render.camera import Camera, OrbitCamera, exhibit_camera
from app.render.common import Aids, RenderUnavailable
from app.render.offscreen import Offscreen, read_png, render_png
from app.world.body import load_body_spec
from app.world.scene import World
from app.world.state import WorldState

SIZE = (640, 360)


@pytest.fixture(scope="module")
def world() -> Iterator[World]:
    """A world stepped 1 s with the creature reset to its rest pose."""
    config = load_config()
    physics = Physics(config.physics.dt, config.physics.solver_iterations)
    w = World(physics, config, load_body_spec())
    for _ in range(2000):
        w.before_step()
        physics.step()
    set_pose(w)
    yield w
    physics.close()


def set_pose(w: World, eye_yaw: float = 0.0, eye_pitch: float = 0.0) -> None:
    """Rest pose at every body joint; both eyes turned by yaw and pitch (rad)."""
    cr, ph = w.creature, w.physics
    for joint in cr.joints:
        for k, link in enumerate(joint.links):
            if joint.kind == "ball":
                ph.resetJointStateMultiDof(cr.body_id, link, [0, 0, 0, 1], [0, 0, 0])
            elif joint.kind == "eye":
                ph.resetJointState(cr.body_id, link, eye_yaw if k == 0 else eye_pitch, 0.0)
            else:
                ph.resetJointState(cr.body_id, link, 0.0, 0.0)


@pytest.fixture(scope="module")
def state(world: World) -> WorldState:
    """The world's state in the rest pose."""
    return world.read_state(1.0, 2000)


@pytest.fixture(scope="module")
def off(world: World) -> Iterator[Offscreen]:
    """One offscreen renderer for the module (skips where no OpenGL 3.3 context exists)."""
    try:
        renderer = Offscreen(world.creature, world.config, SIZE, samples=0)
    except RenderUnavailable as exc:
        pytest.skip(str(exc))
    yield renderer
    renderer.close()


@pytest.fixture(scope="module")
def image(off: Offscreen, state: WorldState) -> np.ndarray:
    """The exhibit view of the rest state, (H, W, 3) uint8."""
    return off.render(state)


def camera() -> Camera:
    """The exhibit camera at the test frame's aspect."""
    return exhibit_camera(SIZE[0] / SIZE[1])


def red_mask(img: np.ndarray) -> np.ndarray:
    """Pixels (H, W) bool a person calls apple red."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 140) & (g < 80) & (b < 80)


def green_mask(img: np.ndarray) -> np.ndarray:
    """Pixels (H, W) bool a person calls apple green."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (g > 110) & (r < 0.85 * g) & (b < 0.5 * g)


def creature_mask(img: np.ndarray) -> np.ndarray:
    """Pixels (H, W) bool of the creature's warm orange and cream skin."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 150) & (r >= g) & (g > b) & (r - b > 70) & (g > 90)


def test_meshes_are_low_poly_with_unit_normals() -> None:
    """Every mesh stays near 1k triangles and has unit normals; the apple has a stem and a leaf."""
    built = {
        "sphere": meshes.sphere(),
        "capsule": meshes.capsule(0.03, 0.2),
        "box": meshes.rounded_box((0.07, 0.1, 0.05)),
        "apple": meshes.apple(),
    }
    for name, mesh in built.items():
        assert mesh.triangles <= 1100, name
        assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-4), name
        assert mesh.indices.max() < len(mesh.positions), name
    box = built["box"]
    assert np.allclose(box.positions.max(0), (0.07, 0.1, 0.05), atol=1e-6)
    fixed = built["apple"].colors[built["apple"].tint > 0.5]
    assert np.any(np.all(np.isclose(fixed, meshes.STEM_COLOR), axis=1))
    assert np.any(np.all(np.isclose(fixed, meshes.LEAF_COLOR), axis=1))


def test_frame_is_not_blank(image: np.ndarray) -> None:
    """The frame has many colours and real contrast."""
    assert image.shape == (SIZE[1], SIZE[0], 3)
    assert image.std() > 20
    assert len(np.unique(image.reshape(-1, 3)[::7], axis=0)) > 200


def test_creature_fills_the_centre(image: np.ndarray) -> None:
    """Creature-coloured pixels dominate the middle of the frame, where the creature sits."""
    mask = creature_mask(image)
    h, w = mask.shape
    centre = mask[int(0.15 * h):int(0.6 * h), int(0.42 * w):int(0.58 * w)]
    sides = np.concatenate([mask[:, : int(0.25 * w)], mask[:, int(0.75 * w):]], axis=1)
    assert centre.mean() > 0.25
    assert sides.mean() < 0.02


def test_apples_on_their_sides(image: np.ndarray, state: WorldState) -> None:
    """The red apple (creature's left, +y) shows on the image's right; the green on its left."""
    red, green = red_mask(image), green_mask(image)
    w = image.shape[1]
    assert red.sum() > 150 and green.sum() > 150
    assert np.nonzero(red)[1].mean() > 0.55 * w
    assert np.nonzero(green)[1].mean() < 0.45 * w
    for name, mask in (("redapple", red), ("greenapple", green)):
        col, row = camera().project(state.position(name)[None], SIZE)[0]
        patch = mask[int(row) - 6:int(row) + 7, int(col) - 6:int(col) + 7]
        assert patch.mean() > 0.5, name


def pupil_centre(img: np.ndarray, head: np.ndarray) -> np.ndarray:
    """(column, row) centroid of near-black pixels within the head's image box."""
    col, row = camera().project(head[None], SIZE)[0]
    radius = 30
    box = img[int(row) - radius:int(row) + radius, int(col) - radius:int(col) + radius].astype(int)
    dark = box.max(axis=2) < 45
    assert dark.sum() >= 4, "no pupils found on the head"
    rows, cols = np.nonzero(dark)
    return np.array([cols.mean() + col - radius, rows.mean() + row - radius])


def test_pupils_follow_the_eye_joints(world: World, off: Offscreen) -> None:
    """Turning the eye hinges moves the pupils in the image: yaw left to image right, pitch down."""
    head_row = world.creature.part_link["head"] + 1
    centres = {}
    try:
        for key, yaw, pitch in (("rest", 0.0, 0.0), ("left", 0.45, 0.0), ("right", -0.45, 0.0),
                                ("down", 0.0, 0.4)):
            set_pose(world, yaw, pitch)
            st = world.read_state(1.0, 2000)
            offset = np.asarray(world.creature.shapes["head"].offset)
            head = st.frame_pos[head_row] + st.frame_rot[head_row] @ offset
            centres[key] = pupil_centre(off.render(st), head)
    finally:
        set_pose(world)
    assert centres["left"][0] > centres["rest"][0] + 1.5
    assert centres["right"][0] < centres["rest"][0] - 1.5
    assert centres["down"][1] > centres["rest"][1] + 1.0


def test_bodies_follow_their_links(world: World, off: Offscreen, image: np.ndarray) -> None:
    """Raising the left arm sideways moves the left hand in the image to where its link now is."""
    cr = world.creature
    row = cr.part_link["hand_left"] + 1
    offset = np.asarray(cr.shapes["hand_left"].offset)
    try:
        half = 0.6  # half of a 1.2 rad turn about +x: the arm swings out towards +y
        world.physics.resetJointStateMultiDof(cr.body_id, cr.joint("upper_arm_left").links[0],
                                              [np.sin(half), 0.0, 0.0, np.cos(half)], [0.0, 0.0, 0.0])
        bent = world.read_state(1.0, 2000)
        img = off.render(bent)
    finally:
        set_pose(world)
    rest = world.read_state(1.0, 2000)
    old = camera().project((rest.frame_pos[row] + rest.frame_rot[row] @ offset)[None], SIZE)[0]
    new = camera().project((bent.frame_pos[row] + bent.frame_rot[row] @ offset)[None], SIZE)[0]
    assert np.linalg.norm(new - old) > 15
    for col, row_ in (new, old):  # the hand arrived at the new place and left the old one
        a = img[int(row_) - 2:int(row_) + 3, int(col) - 2:int(col) + 3].astype(int)
        b = image[int(row_) - 2:int(row_) + 3, int(col) - 2:int(col) + 3].astype(int)
        assert np.abs(a - b).sum(axis=2).mean() > 40
    hand = img[int(new[1]) - 2:int(new[1]) + 3, int(new[0]) - 2:int(new[0]) + 3].reshape(-1, 3).astype(int)
    assert np.all((hand[:, 0] > hand[:, 1]) & (hand[:, 1] > hand[:, 2]))  # warm skin, not table or sky


def test_aids_draw_over_the_scene(off: Offscreen, state: WorldState, image: np.ndarray) -> None:
    """Aids change the frame; the focus outline puts highlight yellow around the red apple."""
    aids = Aids(fov_cone=True, gaze_ray=True, gaze_target=tuple(state.position("redapple")), focus="redapple",
                contacts=(((0.3, 0.0, -0.3), 1e4),), reach_targets=((0.5, 0.1, -0.2),))
    with_aids = off.render(state, aids=aids)
    assert np.abs(with_aids.astype(int) - image.astype(int)).sum(axis=2).astype(bool).mean() > 0.01
    col, row = camera().project(state.position("redapple")[None], SIZE)[0]
    patch = with_aids[int(row) - 25:int(row) + 25, int(col) - 25:int(col) + 25].astype(int)
    yellow = (patch[..., 0] > 200) & (patch[..., 1] > 170) & (patch[..., 2] < 90)
    assert yellow.sum() > 20
    default = off.render(state, aids=Aids())
    assert np.array_equal(default, image)


def test_orbit_camera_renders_the_creature(off: Offscreen, state: WorldState) -> None:
    """The operator's orbit view from the side still shows the creature."""
    cam = OrbitCamera(yaw=60.0, pitch=15.0, distance=1.8).camera(SIZE[0] / SIZE[1])
    img = off.render(state, camera=cam)
    assert creature_mask(img).mean() > 0.02


def test_render_png_roundtrip(tmp_path: Path, world: World, state: WorldState, off: Offscreen) -> None:
    """render_png writes a PNG that reads back at the asked size with the scene in it."""
    path = render_png(state, world.creature, world.config, tmp_path / "frame.png", size=(160, 90))
    img = read_png(path)
    assert img.shape == (90, 160, 3)
    assert img.std() > 15
    assert red_mask(img).sum() > 5


def test_camera_projects_its_target_to_the_centre() -> None:
    """The exhibit camera looks at its target; +y of the world is the image's right."""
    cam = camera()
    target = np.array([[0.1, 0.0, -0.2]])
    assert np.allclose(cam.project(target, SIZE)[0], (SIZE[0] / 2, SIZE[1] / 2), atol=1e-3)
    left, right = cam.project(np.array([[0.1, -0.2, -0.2], [0.1, 0.2, -0.2]]), SIZE)
    assert right[0] > SIZE[0] / 2 > left[0]
    origin, direction = cam.ray((SIZE[0] / 2, SIZE[1] / 2), SIZE)
    to_target = target[0] - origin
    assert np.allclose(direction, to_target / np.linalg.norm(to_target), atol=1e-4)
    orbit = OrbitCamera(yaw=90.0, pitch=0.0, distance=2.0, target=(0.0, 0.0, 0.0))
    assert np.allclose(orbit.eye(), (0.0, 2.0, 0.0), atol=1e-9)


def test_missing_context_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """No OpenGL 3.3 context: RenderUnavailable, naming the headless commands that still work."""
    import moderngl

    from app.render import offscreen

    def refuse(**kwargs: object) -> None:
        raise Exception("no display and no EGL device")

    monkeypatch.setattr(moderngl, "create_context", refuse)
    with pytest.raises(RenderUnavailable, match="vcreature scenario") as info:
        offscreen.create_context()
    assert "OpenGL 3.3" in str(info.value)


def test_bad_shader_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, world: World, off: Offscreen) -> None:
    """A shader the driver refuses: RenderUnavailable, not a moderngl traceback."""
    from app.render import renderer

    monkeypatch.setattr(renderer, "SCENE_FS", "#version 330\nvoid main() { this is not glsl }\n")
    config: Config = world.config
    with pytest.raises(RenderUnavailable, match="vcreature scenario"):
        renderer.Renderer(off.ctx, world.creature, config)
