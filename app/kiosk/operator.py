"""The hidden operator menu: key chord, then PIN, then a small menu; visitors' quit keys do nothing.

Keys arrive as `KeyPress(name, mods)` with glfw-independent names ('o', '5', 'escape',
'enter', 'backspace', 'up', 'down', 'f4'; mods from 'ctrl', 'shift', 'alt', 'super');
`key_from_glfw` converts a glfw key event.  States: locked -> (chord) pin -> (right PIN) menu;
wrong PINs `max_attempts` times in a row -> lockout for `lockout` s.  An abandoned prompt or
menu closes by itself.  `OperatorMenu.key` returns the chosen action name, or None.  The PIN
prompt's keys and the menu's are two key tables (`app.input_map.InputMap`), bound in `bind_keys`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from app.input_map import InputMap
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
        self._press = KeyPress("")   # the press being handled, and its wall time
        self._now = 0.0
        self._chosen: str | None = None  # what the handled press chose
        self.pin_keys, self.menu_keys = InputMap(), InputMap()
        self.bind_keys()

    def bind_keys(self) -> None:
        """The PIN prompt's keys and the menu's."""
        pin = self.pin_keys
        pin.bind("escape", self.close, "back to the exhibit")
        pin.bind("backspace", self._rub_out, "take back the last digit")
        for digit in "0123456789":
            pin.bind(digit, lambda digit=digit: self._add_digit(digit), "a digit of the PIN",
                     when=lambda: not self._press.mods - {"shift"})
        pin.bind("enter", self._check_pin, "check the PIN: the menu, or one failure more")
        menu = self.menu_keys
        menu.bind("escape", lambda: self._chose_key("resume"), "back to the exhibit (resume)")
        menu.bind("up", lambda: self._select(self.selected - 1), "select the item above")
        menu.bind("down", lambda: self._select(self.selected + 1), "select the item below")
        for i in range(len(ITEMS)):
            menu.bind(str(i + 1), lambda i=i: self._choose_item(i), f"choose {ITEMS[i][1]!r}")
        menu.bind("enter", lambda: self._choose_item(self.selected), "choose the selected item")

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
        return self._dispatch(self.pin_keys, press, now)

    def _menu_key(self, press: KeyPress, now: float) -> str | None:
        self._deadline = now + self.config.menu_timeout
        return self._dispatch(self.menu_keys, press, now)

    def _dispatch(self, keys: InputMap, press: KeyPress, now: float) -> str | None:
        """Run the press's binding in `keys`; what it chose (None: nothing)."""
        self._press, self._now, self._chosen = press, now, None
        keys.press(press.key)
        return self._chosen

    def _rub_out(self) -> None:
        self.digits = self.digits[:-1]

    def _add_digit(self, digit: str) -> None:
        if len(self.digits) < MAX_PIN_DIGITS:
            self.digits += digit

    def _check_pin(self) -> None:
        """Enter: a right PIN opens the menu; `max_attempts` wrong ones in a row lock it out."""
        now = self._now
        if verify_pin(self.digits, self.config.pin_hash):
            self.failures, self.selected, self.message = 0, 0, ""
            self.state, self.digits = "menu", ""
            self._deadline = now + self.config.menu_timeout
            log.info("operator menu opened")
            self._chosen = "open"
            return
        self.failures += 1
        self.digits = ""
        log.warning("wrong operator PIN (%d in a row)", self.failures)
        if self.failures >= self.config.max_attempts:
            self.failures = 0
            self._locked_until = now + self.config.lockout
            self.state, self.message = "lockout", "Locked"
        else:
            self.message = "Wrong PIN"

    def _chose_key(self, action: str) -> None:
        """Escape in the menu: back to the exhibit."""
        self.close()
        self._chosen = action

    def _select(self, row: int) -> None:
        self.selected = row % len(ITEMS)

    def _choose_item(self, row: int) -> None:
        self.selected = row
        self._chosen = self._choose()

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
