"""The operator overlay: Dear ImGui + ImPlot panels drawn over the exhibit frame with moderngl.

`overlay.Overlay` lays out the panels from a snapshot and applies tuning through
`reconfigure`; `imgui_gl.ImGuiRenderer` draws them on any moderngl context (window or EGL);
`platform.feed` passes window events to ImGui.
"""
