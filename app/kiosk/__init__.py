"""Running vcreature unattended as a museum exhibit: idle resets, self-repair, counters, watchdog.

The pieces are small and headless so that the window loop can call them each frame:
controller.KioskController ties them together (`advance`, `frame`, `key`);
kiosk_config reads config/kiosk.toml; idle and reset handle an empty exhibit; guard repairs
a broken simulation; counters keeps anonymous hourly counts; notify speaks sd_notify; operator
is the chord + PIN menu; visitor, headless and soak run it without a window; commands registers
the `kiosk-stats`, `kiosk-pin` and `kiosk` subcommands.
"""
