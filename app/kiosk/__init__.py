"""Running vcreature unattended as a museum exhibit: idle resets, self-repair, counters, watchdog.

The pieces are small and headless so the window loop can call them each frame:
`KioskController.frame` (app/kiosk/controller.py) ties them together; `kiosk_config.load_kiosk_config`
reads config/kiosk.toml; `commands.add_commands` registers the `kiosk*` subcommands.
"""
