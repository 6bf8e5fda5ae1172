"""Where the simulation runs for a window: this process, or a child process of its own.

`protocol` declares what a window may ask of a sim (`Sim`) and the optional capabilities it
asks for by type (`Tunable`, `Resettable`, `Studied`, `KioskHost`, `Replaying`).  `local` holds
the sims in the window's process, `remote`, `remote_kiosk` and `remote_replay` those whose
runtime runs in a child: `child` starts, waits for and stops it, `serve` is the child's one
loop, `modes` what it runs (the exhibit with or without a study, the kiosk controller, a
replay), `messages` what goes over the pipe.  `start` makes the exhibit's sim.
"""
