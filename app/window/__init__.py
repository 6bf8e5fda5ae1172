"""The exhibit window: backends (glfw, null/EGL), the frame loop, the mouse as the player's hand.

`vcreature run` calls `app.window.app.run_window`; `vcreature screenshot` uses
`app.window.screenshot`; `python -m app.entry.window_bench` measures the frame rate.  Importing
this package opens nothing and needs no display.
"""
