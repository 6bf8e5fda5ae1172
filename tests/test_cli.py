"""The command line: traces, progress on terminals only, the headless demo."""

from __future__ import annotations

import io
import json

from conftest import SCENARIOS, vcreature

from app.entry.terminal import Progress


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_shows_on_a_terminal_only() -> None:
    terminal, pipe = FakeTerminal(), io.StringIO()
    for stream in (terminal, pipe):
        bar = Progress(10.0, "scenario", stream)
        for t in (0.0, 5.0, 10.0):
            bar.update(t)
        bar.close()
    assert "100%" in terminal.getvalue() and "50%" in terminal.getvalue()
    assert pipe.getvalue() == ""


def test_scenario_command_writes_one_line_per_control_tick(tmp_path) -> None:  # noqa: ANN001
    out = tmp_path / "trace.jsonl"
    result = vcreature("scenario", str(SCENARIOS / "push_chest.toml"), "--trace", str(out), "--seed", "7")
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(lines) == 350  # 7 s at 50 Hz
    assert lines[0]["t"] == 0.02 and lines[-1]["t"] == 7.0
    assert result.stderr.count("%") == 0  # not a terminal: no progress bar


def test_trace_into_a_missing_folder_exits_2(tmp_path) -> None:  # noqa: ANN001
    result = vcreature("scenario", str(SCENARIOS / "push_chest.toml"), "--trace", str(tmp_path / "no" / "t.jsonl"))
    assert result.returncode == 2 and "does not exist" in result.stderr
