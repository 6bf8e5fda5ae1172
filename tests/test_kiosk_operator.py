"""The operator menu: chord, then PIN, then menu; visitors' keys and quit keys do nothing."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from app.kiosk.kiosk_config import load_kiosk_config
from app.kiosk.operator import KeyPress, OperatorMenu, is_quit_key
from app.kiosk.pin import hash_pin

CHORD = KeyPress("o", frozenset({"ctrl", "shift"}))
PIN = "2468"


def menu(**changes: Any) -> OperatorMenu:
    config = replace(load_kiosk_config().operator, pin_hash=hash_pin(PIN, iterations=10_000), **changes)
    return OperatorMenu(config)


def type_pin(m: OperatorMenu, pin: str, now: float = 0.0) -> str | None:
    for digit in pin:
        assert m.key(KeyPress(digit), now) is None
    return m.key(KeyPress("enter"), now)


def test_chord_then_pin_opens_menu() -> None:
    m = menu()
    for press in (KeyPress("o"), KeyPress("o", frozenset({"ctrl"})), KeyPress("escape"), KeyPress("1")):
        assert m.key(press, 0.0) is None
        assert m.state == "locked"
    assert m.key(CHORD, 0.0) is None and m.state == "pin"
    assert m.view().pin_mask == ""
    m.key(KeyPress("2"), 0.1)
    m.key(KeyPress("9"), 0.1)
    assert m.view().pin_mask == "**"
    m.key(KeyPress("backspace"), 0.2)
    assert m.view().pin_mask == "*"
    m.key(KeyPress("backspace"), 0.2)
    assert type_pin(m, PIN, 0.3) == "open"
    assert m.state == "menu" and len(m.view().items) == 7


def test_menu_items_and_navigation() -> None:
    m = menu()
    m.key(CHORD, 0.0)
    type_pin(m, PIN)
    assert m.key(KeyPress("down"), 1.0) is None
    assert m.key(KeyPress("enter"), 1.0) == "reset" and m.state == "locked"
    m.key(CHORD, 2.0)
    type_pin(m, PIN, 2.0)
    assert m.key(KeyPress("6"), 2.5) == "status" and m.state == "menu"
    assert m.view(["all fine"]).status == ("all fine",)
    assert m.key(KeyPress("3"), 2.6) == "profile" and m.state == "menu"
    assert m.key(KeyPress("4"), 2.7) == "device"
    assert m.key(KeyPress("5"), 2.8) == "overlay"
    assert m.key(KeyPress("escape"), 2.9) == "resume" and m.state == "locked"
    m.key(CHORD, 3.0)
    type_pin(m, PIN, 3.0)
    assert m.key(KeyPress("7"), 3.1) == "quit"


def test_wrong_pins_lock_out() -> None:
    m = menu(max_attempts=3, lockout=60.0)
    m.key(CHORD, 0.0)
    assert type_pin(m, "1111") is None and m.view().message == "Wrong PIN"
    assert type_pin(m, "2222") is None
    assert type_pin(m, "3333") is None
    assert m.state == "lockout"
    assert m.key(CHORD, 10.0) is None and m.state == "lockout"
    assert type_pin(m, PIN, 10.0) is None and m.state == "lockout"  # even the right PIN is refused
    m.tick(61.0)
    assert m.state == "locked"
    m.key(CHORD, 61.0)
    assert type_pin(m, PIN, 61.0) == "open"


def test_abandoned_prompt_and_menu_close() -> None:
    m = menu(pin_timeout=20.0, menu_timeout=120.0)
    m.key(CHORD, 0.0)
    m.tick(25.0)
    assert m.state == "locked"
    m.key(CHORD, 30.0)
    type_pin(m, PIN, 30.0)
    m.tick(100.0)
    assert m.state == "menu"
    m.tick(151.0)
    assert m.state == "locked"


def test_no_pin_set_keeps_menu_locked() -> None:
    m = OperatorMenu(replace(load_kiosk_config().operator, pin_hash=""))
    m.key(CHORD, 0.0)
    assert m.state == "locked"


def test_quit_keys() -> None:
    assert is_quit_key(KeyPress("escape"))
    assert is_quit_key(KeyPress("f4", frozenset({"alt"})))
    assert is_quit_key(KeyPress("q", frozenset({"ctrl"})))
    assert not is_quit_key(KeyPress("q"))
