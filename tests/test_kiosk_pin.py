"""The operator PIN is stored only as a salted PBKDF2 hash, and verifies."""

from __future__ import annotations

import io

import pytest

from app.entry import cli
from app.kiosk.pin import PinFormatError, hash_pin, parse_hash, verify_pin


def test_hash_verifies_and_is_salted() -> None:
    a, b = hash_pin("4711", iterations=10_000), hash_pin("4711", iterations=10_000)
    assert a != b  # fresh salt each time
    assert verify_pin("4711", a) and verify_pin("4711", b)
    assert not verify_pin("4712", a) and not verify_pin("", a)
    assert "4711" not in a
    iterations, salt, digest = parse_hash(a)
    assert iterations == 10_000 and len(salt) == 16 and len(digest) == 32


def test_known_vector() -> None:
    stored = hash_pin("1234", iterations=10_000, salt=bytes(16))
    assert stored.startswith("pbkdf2_sha256$10000$" + "00" * 16 + "$")
    assert verify_pin("1234", stored)


@pytest.mark.parametrize("bad", ["", "1234", "md5$1$00$00", "pbkdf2_sha256$x$00$00",
                                 "pbkdf2_sha256$100$" + "00" * 16 + "$" + "00" * 32,
                                 "pbkdf2_sha256$10000$zz$" + "00" * 32])
def test_bad_formats(bad: str) -> None:
    with pytest.raises(PinFormatError):
        parse_hash(bad)


def test_refuses_weak_settings() -> None:
    with pytest.raises(ValueError):
        hash_pin("")
    with pytest.raises(ValueError):
        hash_pin("1234", iterations=10)


def test_kiosk_pin_command(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("86420\n"))
    assert cli.main(["kiosk-pin", "--stdin", "--iterations", "10000"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith('pin_hash = "pbkdf2_sha256$10000$')
    assert verify_pin("86420", line.split('"')[1])
    monkeypatch.setattr("sys.stdin", io.StringIO("12ab\n"))
    assert cli.main(["kiosk-pin", "--stdin"]) == 2
