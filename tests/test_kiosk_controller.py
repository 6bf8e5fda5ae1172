"""The per-frame controller with the operator's keys: quit keys ignored, chord + PIN opens the menu."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from app.config import load_config
from app.kiosk.controller import KioskController
from app.kiosk.kiosk_config import load_kiosk_config, with_kiosk_overrides
from app.kiosk.operator import KeyPress
from app.kiosk.pin import hash_pin

CHORD = KeyPress("o", frozenset({"ctrl", "shift"}))
KIOSK = with_kiosk_overrides(load_kiosk_config(), operator={"pin_hash": hash_pin("1357", iterations=10_000)},
                             attract={"after": 0.1})


@pytest.fixture
def controller() -> Iterator[KioskController]:
    c = KioskController(load_config(), KIOSK, profiles=("default", "paper"), devices=("mouse", "spacemouse"),
                        clock=lambda: 0.0)
    yield c
    c.close()


def keys(c: KioskController, *presses: KeyPress) -> None:
    for press in presses:
        assert c.key(press, 1.0)


def pin(c: KioskController, digits: str = "1357") -> None:
    keys(c, CHORD, *(KeyPress(d) for d in digits), KeyPress("enter"))


def test_quit_keys_do_not_quit(controller: KioskController) -> None:
    c = controller
    keys(c, KeyPress("escape"), KeyPress("f4", frozenset({"alt"})), KeyPress("q", frozenset({"ctrl"})))
    result = c.frame((), wall=1.0)
    assert not result.quit and result.menu is None


def test_menu_reset_quit_profile_device_overlay(controller: KioskController) -> None:
    c = controller
    pin(c)
    result = c.frame((), wall=1.0)
    assert result.menu is not None and result.menu.state == "menu"
    keys(c, KeyPress("2"))  # reset scene
    result = c.frame((), wall=1.1)
    assert result.reset_started and c.mode == "reset" and result.menu is None
    pin(c)
    keys(c, KeyPress("3"), KeyPress("4"), KeyPress("5"))
    result = c.frame((), wall=1.2)
    assert result.profile == "paper" and result.rebuilt and c.runtime.config.source.endswith("paper.toml")
    assert result.device == "spacemouse" and result.show_overlay
    keys(c, KeyPress("6"))
    result = c.frame((), wall=1.3)
    assert result.menu.status and "mode" in result.menu.status[0]
    keys(c, KeyPress("7"))
    assert c.frame((), wall=1.4).quit


def test_wrong_pin_keeps_it_locked(controller: KioskController) -> None:
    c = controller
    pin(c, "0000")
    result = c.frame((), wall=1.0)
    assert result.menu.state == "pin" and result.menu.message == "Wrong PIN"
    keys(c, KeyPress("7"), KeyPress("enter"))
    assert not c.frame((), wall=1.0).quit


def test_caption_shows_when_idle(controller: KioskController) -> None:
    c = controller
    assert c.frame((), wall=0.0).caption is None
    for _ in range(10):
        c.runtime.tick()
    assert c.frame((), wall=0.2).caption == KIOSK.attract.caption


def test_open_controller_owns_logs_counters_and_notifier(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from app.kiosk.controller import open_controller
    from app.kiosk.counters import Counters

    kiosk = with_kiosk_overrides(KIOSK, counters={"db": str(tmp_path / "c.sqlite3")},
                                 logs={"dir": str(tmp_path / "logs")})
    monkeypatch.delenv("NOTIFY_SOCKET", raising=False)
    c = open_controller(load_config(), kiosk)
    c.runtime.tick()
    c.frame(())
    c.close()
    assert "kiosk started" in (tmp_path / "logs" / "kiosk.log").read_text()
    assert Counters(tmp_path / "c.sqlite3").totals()["restarts"] == 1
