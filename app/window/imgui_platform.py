"""Window events into Dear ImGui's IO: mouse, wheel, keys and typed characters.

The window backends speak glfw codes (the null window too), so one key map serves both.
Only the keys the overlay's widgets use are mapped: editing keys for the path field,
navigation and the modifiers for copy and paste.
"""

from __future__ import annotations

import glfw
from imgui_bundle import imgui

from app.window.backends import Event

KEYS = {
    glfw.KEY_TAB: imgui.Key.tab, glfw.KEY_LEFT: imgui.Key.left_arrow, glfw.KEY_RIGHT: imgui.Key.right_arrow,
    glfw.KEY_UP: imgui.Key.up_arrow, glfw.KEY_DOWN: imgui.Key.down_arrow, glfw.KEY_HOME: imgui.Key.home,
    glfw.KEY_END: imgui.Key.end, glfw.KEY_DELETE: imgui.Key.delete, glfw.KEY_BACKSPACE: imgui.Key.backspace,
    glfw.KEY_ENTER: imgui.Key.enter, glfw.KEY_KP_ENTER: imgui.Key.keypad_enter, glfw.KEY_ESCAPE: imgui.Key.escape,
    glfw.KEY_A: imgui.Key.a, glfw.KEY_C: imgui.Key.c, glfw.KEY_V: imgui.Key.v, glfw.KEY_X: imgui.Key.x,
    glfw.KEY_Z: imgui.Key.z, glfw.KEY_Y: imgui.Key.y,
}
MODS = {
    glfw.KEY_LEFT_CONTROL: imgui.Key.mod_ctrl, glfw.KEY_RIGHT_CONTROL: imgui.Key.mod_ctrl,
    glfw.KEY_LEFT_SHIFT: imgui.Key.mod_shift, glfw.KEY_RIGHT_SHIFT: imgui.Key.mod_shift,
    glfw.KEY_LEFT_ALT: imgui.Key.mod_alt, glfw.KEY_RIGHT_ALT: imgui.Key.mod_alt,
}


def feed(io: imgui.IO, event: Event) -> None:
    """Pass one window event to ImGui."""
    if event.kind == "move":
        io.add_mouse_pos_event(event.x, event.y)
    elif event.kind == "button" and event.button < 5:
        io.add_mouse_button_event(event.button, event.action == glfw.PRESS)
    elif event.kind == "scroll":
        io.add_mouse_wheel_event(event.dx, event.dy)
    elif event.kind == "char" and 0 < event.key < 0x10000:
        io.add_input_character(event.key)
    elif event.kind == "key":
        down = event.action != glfw.RELEASE
        if event.key in MODS:
            io.add_key_event(MODS[event.key], down)
        elif event.key in KEYS:
            io.add_key_event(KEYS[event.key], down)
