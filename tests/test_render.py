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
from app.render import features, meshes
from app.render.camera import Camera, OrbitCamera, exhibit_camera
from app.render.common import Aids, RenderUnavailable
from app.render.face import CreatureLook, FaceExpression, face_expression
from app.render.offscreen import Offscreen, read_png, render_png
from app.render.skin import read_skin, skin_parts, source_hash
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


# -- the organic creature ---------------------------------------------------------------------
def test_shipped_skin_is_current_and_well_formed() -> None:
    """assets/creature_skin.npz was built from today's body file; every vertex is weighted to at
    most four skinned parts (never an eye) with weights summing to 1, and the face moves with the
    head alone, so it never stretches or tears when the neck turns."""
    spec = load_body_spec()
    skin = read_skin()
    assert skin is not None, "no assets/creature_skin.npz: run python -m app.render.skin"
    assert skin.source == source_hash(spec), "the skin is stale: run python -m app.render.skin"
    assert 5000 <= skin.triangles <= 30000
    assert skin.indices.max() < len(skin.positions)
    assert np.allclose(skin.weights.sum(axis=1), 1.0, atol=1e-3)
    assert set(np.unique(skin.bones[skin.weights > 0.0]).astype(int)) <= set(skin_parts(spec))
    assert np.allclose(np.linalg.norm(skin.normals, axis=1), 1.0, atol=2e-2)
    head_index = next(i for i, p in enumerate(spec.parts) if p.name == "head")
    head = spec.parts[head_index].com()
    rel = skin.positions - head
    face = (rel[:, 0] > 0.03) & (rel[:, 2] > -0.06) & (np.linalg.norm(rel, axis=1) < 0.11)
    assert face.sum() > 100
    head_weight = np.where(skin.bones[face] == head_index, skin.weights[face], 0.0).sum(axis=1)
    assert head_weight.min() > 0.99
    # Outward winding: triangle normals agree with the smooth vertex normals.
    tri = skin.positions[skin.indices]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ij,ij->i", normal, skin.normals[skin.indices].mean(axis=1)) > 0).mean() > 0.99


def eye_boxes(state: WorldState, world: World) -> list[tuple[int, int]]:
    """(column, row) of each eye's centre in the test frame."""
    out = []
    for name in ("eye_left", "eye_right"):
        row = world.creature.part_link[name] + 1
        col, r = camera().project(state.frame_pos[row][None], SIZE)[0]
        out.append((int(round(col)), int(round(r))))
    return out


def eye_share(img: np.ndarray, centre: tuple[int, int], radius: int = 6) -> float:
    """Share of the pixels around an eye's centre that show the eye: white sclera, blue iris or
    black pupil (the lids and face are warm skin)."""
    col, row = centre
    box = img[row - radius:row + radius + 1, col - radius:col + radius + 1].astype(int)
    white = box.min(axis=2) > 200
    black = box.max(axis=2) < 50
    blue = box[..., 2] > box[..., 0] + 30
    return float((white | black | blue).mean())


def test_eyelids_close_over_the_eyes(world: World, off: Offscreen, state: WorldState) -> None:
    """With the lids open the eyes show white and pupil; half closed, less; closed, only skin."""
    shares = {}
    for lid in (0.0, 0.5, 1.0):
        img = off.render(state, look=CreatureLook(face_expression(lid)))
        shares[lid] = [eye_share(img, c) for c in eye_boxes(state, world)]
    for k in range(2):
        assert shares[0.0][k] > 0.45, shares
        assert shares[0.0][k] > shares[0.5][k] + 0.15, shares
        assert shares[1.0][k] < 0.03, shares


def head_camera() -> Camera:
    """A close-up of the face from the front."""
    return Camera.looking((0.45, 0.0, 0.0), (-0.065, 0.0, -0.02), SIZE[0] / SIZE[1])


def mouth_curve_px(img: np.ndarray) -> float:
    """How much higher (pixels) the mouth's corners sit than its middle: dark red pixels in the lower face."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    dark = (r < 130) & (r > g + 25) & (g < 70)
    h, w = dark.shape
    dark[: int(0.45 * h)] = False
    dark[int(0.85 * h):] = False
    rows, cols = np.nonzero(dark)
    assert len(rows) > 30, "no mouth found"
    mid = np.abs(cols - cols.mean()) < 0.15 * np.ptp(cols)
    ends = np.abs(cols - cols.mean()) > 0.35 * np.ptp(cols)
    return float(rows[mid].mean() - rows[ends].mean())


def test_mouth_smiles_and_frowns_with_valence(off: Offscreen, state: WorldState) -> None:
    """A pleased face lifts the mouth's corners above its middle, a displeased one drops them;
    an excited one opens the mouth (more dark pixels)."""
    happy = off.render(state, head_camera(), look=CreatureLook(face_expression(0.0, 0.0, 1.0)))
    sad = off.render(state, head_camera(), look=CreatureLook(face_expression(0.0, 0.0, -1.0)))
    assert mouth_curve_px(happy) > 3.0
    assert mouth_curve_px(sad) < -3.0
    calm = off.render(state, head_camera(), look=CreatureLook(FaceExpression(mouth_open=0.0)))
    wide = off.render(state, head_camera(), look=CreatureLook(FaceExpression(mouth_open=1.0)))
    inside = [((im[..., 0].astype(int) > im[..., 1].astype(int) + 40) & (im[..., 1] < 80)).sum()
              for im in (calm, wide)]
    assert inside[1] > 1.5 * inside[0]


def test_brows_follow_arousal() -> None:
    """Excitement raises the brows, calm lowers them; displeasure tilts their inner ends."""
    assert face_expression(0.0, 1.0, 0.0).brow_raise > 0.003 > 0.0 > face_expression(0.0, -1.0, 0.0).brow_raise
    assert face_expression(0.0, -1.0, -1.0).brow_tilt > 0.2
    assert face_expression(1.0, 0.0, 0.0).upper_lid == 1.0


def test_fingers_close_on_a_grasp(world: World, off: Offscreen, state: WorldState) -> None:
    """Closing the grip curls the fingertips under the palm and back towards the wrist, and the
    hand's picture changes where the open fingers were."""
    open_hand, fist = features.fingers(1.0, 0.0), features.fingers(1.0, 1.0)
    assert open_hand.positions[:, 0].max() > 0.10
    assert fist.positions[:, 0].max() < open_hand.positions[:, 0].max() - 0.02
    assert fist.positions[:, 2].min() < open_hand.positions[:, 2].min() - 0.005
    cam = Camera.looking((0.35, 0.05, -0.05), (0.14, 0.195, -0.22), SIZE[0] / SIZE[1])
    a = off.render(state, cam, look=CreatureLook(grip=(0.0, 0.0)))
    b = off.render(state, cam, look=CreatureLook(grip=(1.0, 0.0)))
    c = off.render(state, cam, look=CreatureLook(grip=(0.0, 1.0)))  # the right hand is out of this view
    assert (np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 40).mean() > 0.01
    assert np.array_equal(a, c)


def test_fingers_stretch_open_on_a_hand_held_out(world: World, off: Offscreen, state: WorldState) -> None:
    """A negative grip (a hand held out towards what it cannot reach) straightens the fingers, so
    their tips reach further ahead and stay higher than the relaxed curl, the thumb spread out; the
    frame shows it."""
    relaxed, stretched = features.fingers(1.0, 0.0), features.fingers(1.0, -1.0)
    assert stretched.positions[:, 0].max() > relaxed.positions[:, 0].max() + 0.002
    assert stretched.positions[:, 2].min() > relaxed.positions[:, 2].min() + 0.002
    assert stretched.positions[:, 1].min() < relaxed.positions[:, 1].min() - 0.008  # the left thumb, spread to -y
    assert features.grip_level(-1.0) == -features.GRIP_LEVELS
    cam = Camera.looking((0.35, 0.05, -0.05), (0.14, 0.195, -0.22), SIZE[0] / SIZE[1])
    a = off.render(state, cam, look=CreatureLook(grip=(0.0, 0.0)))
    b = off.render(state, cam, look=CreatureLook(grip=(-1.0, 0.0)))
    assert (np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 40).mean() > 0.003


def test_antialiasing_smooths_edges_without_moving_anything(world: World, off: Offscreen,
                                                            state: WorldState) -> None:
    """Multisampling (llvmpipe offers 4 samples) and FXAA both add in-between colours along edges,
    and neither moves the scene: their frames stay within a few levels of the aliased one."""
    from app.render.renderer import Renderer

    plain = off.render(state)
    frames = {}
    for mode in ("msaa", "fxaa"):
        with off.ctx:
            renderer = Renderer(off.ctx, world.creature, world.config, antialias=mode)
            try:
                if mode == "msaa" and off.ctx.max_samples >= 2:
                    assert renderer.samples >= 2
                off.fbo.use()
                renderer.render(state, camera())
                data = off.fbo.read(components=3, alignment=1)
                frames[mode] = np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 3)[::-1]
            finally:
                renderer.release()
    # Edge pixels: where the aliased frame jumps by a lot between horizontal neighbours.
    jump = np.abs(np.diff(plain.astype(int), axis=1)).max(axis=2) > 60
    for mode, img in frames.items():
        diff = np.abs(img.astype(int) - plain.astype(int))
        assert diff.mean() < 3.0, mode
        steps = np.abs(np.diff(img.astype(int), axis=1)).max(axis=2)
        assert steps[jump].mean() < 0.85 * np.abs(np.diff(plain.astype(int), axis=1)).max(axis=2)[jump].mean(), mode


def test_lite_skin_draws_the_same_creature(world: World, off: Offscreen, state: WorldState) -> None:
    """The skin's lighter level of detail (a software renderer's) has about half the triangles,
    weights like the full one, and covers the same pixels of the creature, face included."""
    from app.render.renderer import Renderer
    from app.render.skin import LITE_BUDGET

    skin = read_skin()
    assert skin is not None and skin.lite is not None, "no lite skin: run python -m app.render.skin"
    lite = skin.lite
    assert lite.triangles <= LITE_BUDGET < skin.triangles
    assert np.allclose(lite.weights.sum(axis=1), 1.0, atol=1e-3)
    full = off.render(state)
    with off.ctx:
        renderer = Renderer(off.ctx, world.creature, world.config, antialias="none", lite_skin=True)
        try:
            assert renderer._skin.triangles == lite.triangles
            off.fbo.use()
            renderer.render(state, camera())
            data = off.fbo.read(components=3, alignment=1)
        finally:
            renderer.release()
    img = np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 3)[::-1]
    a, b = creature_mask(full), creature_mask(img)
    assert a.sum() > 2000
    assert (a & b).sum() / (a | b).sum() > 0.95
    for centre in eye_boxes(state, world):  # the eyes still show through the lite face
        assert eye_share(img, centre) > 0.5 * eye_share(full, centre)


def test_one_tap_shadows_fall_where_four_taps_do(world: World, off: Offscreen, state: WorldState) -> None:
    """A software renderer's one-tap shadow lookups change the shadows' edges only: the frame stays
    within a level or two of the four-tap one, and the apples' shadows are as dark."""
    from app.render.renderer import Renderer

    with pytest.raises(ValueError, match="shadow_taps"):
        Renderer(off.ctx, world.creature, world.config, shadow_taps=2)
    frames = []
    for taps in (4, 1):
        with off.ctx:
            renderer = Renderer(off.ctx, world.creature, world.config, antialias="none", shadow_taps=taps)
            try:
                off.fbo.use()
                renderer.render(state, camera())
                data = off.fbo.read(components=3, alignment=1)
            finally:
                renderer.release()
        frames.append(np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 3)[::-1].astype(int))
    soft, one = frames
    diff = np.abs(soft - one)
    assert 0 < diff.max() and diff.mean() < 1.5
    dark = soft.sum(axis=2) < 0.8 * np.median(soft.sum(axis=2))  # shadowed table and other dark pixels
    assert abs(one.sum(axis=2)[dark].mean() - soft.sum(axis=2)[dark].mean()) < 12


def test_seat_is_furniture(off: Offscreen, state: WorldState) -> None:
    """Seen from the side the creature sits on a wooden chair with a back rest and a cushion."""
    cam = OrbitCamera(yaw=70.0, pitch=10.0, distance=1.8).camera(SIZE[0] / SIZE[1])
    img = off.render(state, camera=cam).astype(int)
    wood = (np.abs(img[..., 0] - 150) < 50) & (np.abs(img[..., 1] - 100) < 40) & (img[..., 2] < 90)
    cushion = (img[..., 2] > img[..., 0] + 10) & (img[..., 1] > img[..., 0]) & (img[..., 1] < 200)
    assert wood.sum() > 300
    assert cushion.sum() > 50


def test_highlights_and_drop_line(off: Offscreen, state: WorldState, image: np.ndarray) -> None:
    """A highlighted apple gets an outline in the asked colour; a highlighted hand glows on the
    skin; the drop line draws a thin line down to the table."""
    cyan = (0.1, 0.9, 1.0)
    img = off.render(state, aids=Aids(highlights=(("greenapple", cyan),)))
    col, row = camera().project(state.position("greenapple")[None], SIZE)[0]
    patch = img[int(row) - 25:int(row) + 25, int(col) - 25:int(col) + 25].astype(int)
    assert ((patch[..., 2] > 200) & (patch[..., 1] > 180) & (patch[..., 0] < 90)).sum() > 20
    hand_row = off.renderer.creature.part_link["hand_left"] + 1
    hcol, hrow = camera().project(state.frame_pos[hand_row][None] + np.array([[0.06, 0.0, 0.0]]), SIZE)[0]
    glow = off.render(state, aids=Aids(highlights=(("hand_left", cyan),))).astype(int)
    box = (slice(int(hrow) - 12, int(hrow) + 12), slice(int(hcol) - 12, int(hcol) + 12))
    bluer = (glow[box][..., 2] - glow[box][..., 0]) - (image[box][..., 2].astype(int) - image[box][..., 0])
    assert (bluer > 60).mean() > 0.2
    far = (slice(0, SIZE[1]), slice(0, SIZE[0] // 4))  # the image's left quarter: no hand there
    assert np.array_equal(glow[far], image[far].astype(int))
    top, bottom = (0.45, -0.1, -0.05), (0.45, -0.1, -0.24)
    line = off.render(state, aids=Aids(drop_line=(top, bottom)))
    (c0, r0), (c1, r1) = camera().project(np.array([top, bottom]), SIZE)
    mid = line[int((r0 + r1) / 2) - 1:int((r0 + r1) / 2) + 2, int(c0) - 3:int(c0) + 4].astype(int)
    ref = image[int((r0 + r1) / 2) - 1:int((r0 + r1) / 2) + 2, int(c0) - 3:int(c0) + 4].astype(int)
    assert np.abs(mid - ref).sum(axis=2).max() > 60


def test_stale_skin_without_the_builder_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A skin built from another body, and no scikit-image to rebuild it: RenderUnavailable naming
    the mesh file and the command that regenerates it, not an ImportError."""
    import dataclasses
    import sys

    from app.render import skin as skin_module

    shipped = read_skin()
    assert shipped is not None
    stale = tmp_path / "creature_skin.npz"
    skin_module.save_skin(dataclasses.replace(shipped, source="another body"), stale)
    monkeypatch.setitem(sys.modules, "skimage.measure", None)
    monkeypatch.setattr(skin_module, "_BUILT", {})
    with pytest.raises(RenderUnavailable, match="python -m app.render.skin") as info:
        skin_module.load_skin(load_body_spec(), stale)
    assert "creature_skin.npz" in str(info.value)


def test_open_lids_follow_the_gaze_down(world: World, off: Offscreen, monkeypatch: pytest.MonkeyPatch) -> None:
    """Looking down, the upper lids come down with the eyes (as real lids do): less of the eye shows
    above its centre than if the lids stayed put."""
    from app.render import renderer

    configured = renderer.LID_FOLLOW
    assert configured > 0.0
    try:
        set_pose(world, 0.0, 0.4)
        st = world.read_state(1.0, 2000)
        centres = eye_boxes(st, world)
        shown = {}
        for follow in (configured, 0.0):
            monkeypatch.setattr(renderer, "LID_FOLLOW", follow)
            img = off.render(st)
            shown[follow] = sum(eye_share(img[: c[1] + 1], (c[0], c[1]), 6) for c in centres)
    finally:
        set_pose(world)
    assert shown[0.0] > 0.0
    assert shown[configured] < 0.85 * shown[0.0], shown
