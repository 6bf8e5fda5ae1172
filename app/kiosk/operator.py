"""The hidden operator menu: key chord, then PIN, then a small menu; visitors' quit keys do nothing.

Keys arrive as `KeyPress(name, mods)` with glfw-independent names ('o', '5', 'escape',
'enter', 'backspace', 'up', 'down', 'f4'; mods from 'ctrl', 'shift', 'alt', 'super');
`key_from_glfw` converts a glfw key event.  States: locked -> (chord) pin -> (right PIN) menu;
wrong PINs `max_attempts` times in a row -> lockout for `lockout` s.  An abandoned prompt or
menu closes by itself.  `OperatorMenu.key` returns the chosen action name, or None.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from app.kiosk.kiosk_config import OperatorConfig, parse_chord
from app.kiosk.pin import verify_pin

log = logging.getLogger("vcreature.kiosk")

#: Menu items in order: (action, label); digits 1..7 choose them directly.
ITEMS = (
    ("resume", "Resume"),
    ("reset", "Reset scene"),
    ("profile", "Next profile"),
    ("device", "Next input device"),
    ("overlay", "Show/hide overlay"),
    ("status", "Status"),
    ("quit", "Quit the exhibit"),
)
#: Keys that quit an ordinary app: swallowed by the kiosk unless the operator chose Quit.
QUIT_KEYS = (("escape", frozenset()), ("f4", frozenset({"alt"})), ("q", frozenset({"ctrl"})),
             ("w", frozenset({"ctrl"})))
MAX_PIN_DIGITS = 12


@dataclass(frozen=True)
class KeyPress:
    """One key press, independent of the window toolkit."""

    key: str
    mods: frozenset[str] = field(default_factory=frozenset)


def is_quit_key(press: KeyPress) -> bool:
    """Whether the press is one of the usual quit keys (Esc, Alt+F4, Ctrl+Q, Ctrl+W)."""
    return any(press.key == k and press.mods >= m for k, m in QUIT_KEYS)


def key_from_glfw(key: int, mods: int, glfw: Any) -> KeyPress:
    """A glfw key code and modifier bits as a KeyPress (`glfw` is the imported module)."""
    names = {glfw.KEY_ESCAPE: "escape", glfw.KEY_ENTER: "enter", glfw.KEY_KP_ENTER: "enter",
             glfw.KEY_BACKSPACE: "backspace", glfw.KEY_UP: "up", glfw.KEY_DOWN: "down", glfw.KEY_TAB: "tab"}
    if glfw.KEY_A <= key <= glfw.KEY_Z:
        name = chr(ord("a") + key - glfw.KEY_A)
    elif glfw.KEY_0 <= key <= glfw.KEY_9:
        name = str(key - glfw.KEY_0)
    elif glfw.KEY_KP_0 <= key <= glfw.KEY_KP_9:
        name = str(key - glfw.KEY_KP_0)
    elif glfw.KEY_F1 <= key <= glfw.KEY_F12:
        name = f"f{key - glfw.KEY_F1 + 1}"
    else:
        name = names.get(key, f"key{key}")
    bits = (("ctrl", glfw.MOD_CONTROL), ("shift", glfw.MOD_SHIFT), ("alt", glfw.MOD_ALT), ("super", glfw.MOD_SUPER))
    return KeyPress(name, frozenset(m for m, bit in bits if mods & bit))


@dataclass(frozen=True)
class MenuView:
    """What to draw for the operator: the state, the masked PIN, the items and a message."""

    state: str                      # 'pin', 'menu' or 'lockout'
    pin_mask: str
    items: tuple[str, ...]
    selected: int
    message: str
    status: tuple[str, ...] = ()


class OperatorMenu:
    """The chord + PIN + menu state machine."""

    def __init__(self, config: OperatorConfig) -> None:
        self.config = config
        self.chord_mods, self.chord_key = parse_chord(config.chord)
        self.state = "locked"
        self.digits = ""
        self.failures = 0
        self.selected = 0
        self.message = ""
        self.status_shown = False
        self._deadline = 0.0
        self._locked_until = 0.0

    @property
    def open(self) -> bool:
        """Whether anything is shown to the operator (prompt, menu or lockout notice)."""
        return self.state != "locked"

    def is_chord(self, press: KeyPress) -> bool:
        """Whether the press is the configured chord (exact modifiers)."""
        return press.key == self.chord_key and press.mods == self.chord_mods

    def close(self) -> None:
        """Back to the exhibit."""
        self.state, self.digits, self.status_shown, self.message = "locked", "", False, ""

    def tick(self, now: float) -> None:
        """Close an abandoned prompt or menu; end a lockout."""
        if self.state in ("pin", "menu") and now >= self._deadline:
            log.info("operator %s closed after inactivity", "PIN prompt" if self.state == "pin" else "menu")
            self.close()
        elif self.state == "lockout" and now >= self._locked_until:
            self.close()

    def key(self, press: KeyPress, now: float) -> str | None:
        """Feed one key press at wall time `now`; returns the chosen action or None."""
        self.tick(now)
        if self.state == "locked":
            if self.is_chord(press):
                if not self.config.pin_hash:
                    log.warning("operator chord pressed, but no PIN is set (operator.pin_hash); menu stays locked")
                    return None
                if now < self._locked_until:
                    self.state = "lockout"
                    return None
                self.state, self.digits, self.message = "pin", "", "Enter PIN"
                self._deadline = now + self.config.pin_timeout
            return None
        if self.state == "lockout":
            return None
        if self.state == "pin":
            return self._pin_key(press, now)
        return self._menu_key(press, now)

    def _pin_key(self, press: KeyPress, now: float) -> str | None:
        self._deadline = now + self.config.pin_timeout
        if press.key == "escape":
            self.close()
        elif press.key == "backspace":
            self.digits = self.digits[:-1]
        elif len(press.key) == 1 and press.key in "0123456789" and not press.mods - {"shift"}:
            if len(self.digits) < MAX_PIN_DIGITS:
                self.digits += press.key
        elif press.key == "enter":
            if verify_pin(self.digits, self.config.pin_hash):
                self.failures, self.selected, self.message = 0, 0, ""
                self.state, self.digits = "menu", ""
                self._deadline = now + self.config.menu_timeout
                log.info("operator menu opened")
                return "open"
            self.failures += 1
            self.digits = ""
            log.warning("wrong operator PIN (%d in a row)", self.failures)
            if self.failures >= self.config.max_attempts:
                self.failures = 0
                self._locked_until = now + self.config.lockout
                self.state, self.message = "lockout", "Locked"
            else:
                self.message = "Wrong PIN"
        return None

    def _menu_key(self, press: KeyPress, now: float) -> str | None:
        self._deadline = now + self.config.menu_timeout
        if press.key == "escape":
            self.close()
            return "resume"
        if press.key == "up":
            self.selected = (self.selected - 1) % len(ITEMS)
        elif press.key == "down":
            self.selected = (self.selected + 1) % len(ITEMS)
        elif press.key.isdigit() and 1 <= int(press.key) <= len(ITEMS):
            self.selected = int(press.key) - 1
            return self._choose()
        elif press.key == "enter":
            return self._choose()
        return None

    def _choose(self) -> str:
        action = ITEMS[self.selected][0]
        log.info("operator chose %s", action)
        if action in ("resume", "quit", "reset"):
            self.close()
        elif action == "status":
            self.status_shown = not self.status_shown
        return action

    def view(self, status: Sequence[str] = ()) -> MenuView | None:
        """What to draw now, or None while locked."""
        if self.state == "locked":
            return None
        items = tuple(f"{i + 1}  {label}" for i, (_, label) in enumerate(ITEMS)) if self.state == "menu" else ()
        return MenuView(self.state, "*" * len(self.digits), items, self.selected, self.message,
                        tuple(status) if self.status_shown else ())
