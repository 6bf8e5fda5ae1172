"""Vision that walls and bodies block: the table, another apple and the creature's own body
hide what lies behind them (default profile); the paper's vision (paper.toml) sees through."""

from __future__ import annotations

import json
from functools import cache

from conftest import SCENARIOS


@cache
def trace(name: str, profile: str | None = None) -> tuple[dict, ...]:
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    config = configure(scenario, profile)
    return tuple(json.loads(json.dumps(trace_line(s, r.world.creature))) for r, s in play(scenario, config))


def seen(line: dict, name: str) -> dict | None:
    return next((i for i in line["items"] if i["name"] == name and i["kind"] == "visual"), None)


def between(lines: tuple[dict, ...], t0: float, t1: float) -> list[dict]:
    return [line for line in lines if t0 <= line["t"] <= t1]


def test_an_apple_carried_under_the_table_is_not_seen() -> None:
    under = between(trace("hidden_under_table"), 3.6, 6.0)
    assert all(line["objects"]["greenapple"][2] < -0.4 for line in under)  # it is under the table top
    assert not any(seen(line, "greenapple") or seen(line, "pointer") for line in under)
    assert not any(line["focus"] == "greenapple" and line["focus_kind"] == "visual" for line in under)
    above = between(trace("hidden_under_table"), 0.2, 1.0)
    assert all(seen(line, "greenapple")["visible"] > 0.0 for line in above)
    paper = between(trace("hidden_under_table", "paper"), 3.6, 6.0)
    assert all(seen(line, "greenapple") for line in paper)  # Eq. 3 alone sees through the table


def test_apples_behind_the_creatures_body_are_hidden_by_it() -> None:
    lines = between(trace("hidden_behind_body"), 0.6, 3.0)
    assert all(line["gaze"][2] < -0.7 for line in lines)  # it looks steeply down at the hand by its lap
    assert not any(seen(line, "behind") for line in lines)
    assert all(seen(line, "underleg") is None or seen(line, "underleg")["visible"] <= 0.3 for line in lines)
    paper = between(trace("hidden_behind_body", "paper"), 0.6, 2.5)  # the paper's vision sees them
    assert sum(bool(seen(line, "behind")) for line in paper) > 0.8 * len(paper)
    assert all(seen(line, "underleg")["visible"] == 1.0 for line in paper)


def test_an_apple_behind_another_is_hidden_until_that_one_is_gone() -> None:
    lines = trace("hidden_behind_apple")
    assert not any(seen(line, "greenapple") for line in between(lines, 0.0, 0.3))
    assert all(seen(line, "greenapple") for line in between(trace("hidden_behind_apple", "paper"), 0.0, 0.3))
    after = [seen(line, "greenapple") for line in between(lines, 1.6, 3.0)]  # the red apple is gone
    assert max(item["visible"] for item in after if item) >= 0.5


def test_each_eye_aims_at_points_on_the_disc_that_faces_it() -> None:
    """The sample points of both eyes, made in one pass: for each body and eye the centre, then
    points at POINT_SPREAD of the radius around it, across that eye's own line of sight."""
    import numpy as np

    from app.senses.vision import POINT_SPREAD, sample_points

    centre = np.array([[0.4, 0.1, -0.26], [0.3, -0.2, -0.1], [0.0, 0.0, -0.5]])  # the last straight below
    radius = np.array([0.04, 0.05, 0.03])
    eyes = np.array([[0.0, 0.03, 0.0], [0.0, -0.03, 0.0]])
    count = 5
    points = sample_points(centre, radius, eyes, count)
    assert points.shape == (3, 2 * count, 3)
    for e, eye in enumerate(eyes):
        own = points[:, e * count:(e + 1) * count]
        assert np.allclose(own[:, 0], centre)
        offsets = own[:, 1:] - centre[:, None, :]
        assert np.allclose(np.linalg.norm(offsets, axis=2), POINT_SPREAD * radius[:, None])
        sight = (centre - eye) / np.linalg.norm(centre - eye, axis=1, keepdims=True)
        assert np.allclose(np.einsum("kpc,kc->kp", offsets, sight), 0.0)  # across this eye's line of sight
    assert not np.allclose(points[:2, 1:count], points[:2, count + 1:])  # each eye has its own disc
