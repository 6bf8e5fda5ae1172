"""The program's entry points: the `vcreature` command line (`cli`, with the study and kiosk
commands), `render-video`, and the benches (`python -m app.entry.bench`, `window_bench`,
`devices_bench`, `study_bench`; `make bench` runs them all).  Nothing below this package imports it.
"""
