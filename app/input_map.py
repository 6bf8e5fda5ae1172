"""Key bindings as data: one `InputMap` per app or menu, filled with `bind` (as dm_control's viewer does).

A binding names a key (a glfw key code in the windows, a toolkit-free name such as 'enter' in
the kiosk's operator menu), what it does (a callable), a line saying so, and when it applies:
on key repeat too or only on the first press, only while a condition holds (the orbit view,
paused), and whether it still works while a text field of the overlay has the keyboard.  The
binding bound last is tried first, so an app built on another binds its own keys over the
base's and a key whose condition does not hold falls through to the base's binding.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Binding:
    """One key's meaning in one app."""

    key: Hashable
    action: Callable[[], None]
    what: str                                   # for help texts: what the key does
    repeat: bool = False                        # also on the key's auto-repeat
    when: Callable[[], bool] | None = None      # applies only while this holds
    typing: bool = False                        # applies even while a text field has the keyboard


class InputMap:
    """An app's key bindings (see the module docstring)."""

    def __init__(self) -> None:
        self.bindings: list[Binding] = []

    def bind(self, keys: Hashable | Iterable[Hashable], action: Callable[[], None], what: str, *,
             repeat: bool = False, when: Callable[[], bool] | None = None, typing: bool = False) -> None:
        """Bind `keys` (one key, or a list or tuple of them) to `action`, over any earlier binding of them."""
        for key in keys if isinstance(keys, list | tuple) else (keys,):
            self.bindings.insert(0, Binding(key, action, what, repeat, when, typing))

    def press(self, key: Hashable, first: bool = True, typing: bool = False) -> bool:
        """Run the binding of `key` for a press (`first`) or an auto-repeat, if one applies now;
        whether one did.  `typing`: a text field has the keyboard."""
        for binding in self.bindings:
            if binding.key != key or (typing and not binding.typing) or (not first and not binding.repeat):
                continue
            if binding.when is not None and not binding.when():
                continue
            binding.action()
            return True
        return False
