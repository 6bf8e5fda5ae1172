"""The operator PIN, stored only as a salted PBKDF2-HMAC-SHA256 hash (stdlib hashlib).

Format: `pbkdf2_sha256$<iterations>$<salt hex>$<hash hex>`, so the salt and the work factor
travel with the hash and can be raised later without breaking old files.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets

SCHEME = "pbkdf2_sha256"
#: Work factor: about 0.1 s on a small PC, which makes guessing a 4-6 digit PIN from a copied
#: config file slow without making the operator wait at the menu.
DEFAULT_ITERATIONS = 200_000
MIN_ITERATIONS = 10_000
#: The most a stored hash may ask for: about 5 s on a small PC, the longest an operator would wait
#: at the PIN prompt (more would look like a frozen exhibit).
MAX_ITERATIONS = 10_000_000
#: What a PIN is: the ASCII digits the operator menu's keys type (not other scripts' digits,
#: not superscripts), 4 to 12 of them.
PIN_PATTERN = re.compile(r"[0-9]{4,12}")


class PinFormatError(ValueError):
    """A stored PIN hash is not in the `pbkdf2_sha256$iter$salt$hash` format."""


def hash_pin(pin: str, iterations: int = DEFAULT_ITERATIONS, salt: bytes | None = None) -> str:
    """Hash a PIN with a fresh 16-byte salt; the result is what kiosk.toml stores."""
    if not pin:
        raise ValueError("the PIN must not be empty")
    if not MIN_ITERATIONS <= iterations <= MAX_ITERATIONS:
        raise ValueError(f"expected {MIN_ITERATIONS} to {MAX_ITERATIONS} iterations, got {iterations}")
    salt = salt if salt is not None else secrets.token_bytes(16)
    digest = hashlib.pbkdf2_hmac("sha256", pin.encode("utf-8"), salt, iterations)
    return f"{SCHEME}${iterations}${salt.hex()}${digest.hex()}"


def parse_hash(stored: str) -> tuple[int, bytes, bytes]:
    """(iterations, salt, digest) of a stored hash, or PinFormatError saying what is wrong."""
    parts = stored.split("$")
    if len(parts) != 4 or parts[0] != SCHEME:
        raise PinFormatError(f"expected '{SCHEME}$<iterations>$<salt hex>$<hash hex>' (make one with "
                             "`vcreature kiosk-pin`)")
    try:
        iterations = int(parts[1])
        salt, digest = bytes.fromhex(parts[2]), bytes.fromhex(parts[3])
    except ValueError:
        raise PinFormatError("iterations must be an integer and salt and hash hex digits") from None
    if not MIN_ITERATIONS <= iterations <= MAX_ITERATIONS or len(salt) < 8 or len(digest) != 32:
        raise PinFormatError(f"needs {MIN_ITERATIONS} to {MAX_ITERATIONS} iterations, a salt of >= 8 bytes "
                             "and a 32-byte hash")
    return iterations, salt, digest


def is_pin(text: str) -> bool:
    """Whether `text` is a PIN the operator menu can take: 4 to 12 ASCII digits."""
    return PIN_PATTERN.fullmatch(text) is not None


def verify_pin(pin: str, stored: str) -> bool:
    """Whether `pin` matches the stored hash (constant-time comparison)."""
    iterations, salt, digest = parse_hash(stored)
    candidate = hashlib.pbkdf2_hmac("sha256", pin.encode("utf-8"), salt, iterations)
    return hmac.compare_digest(candidate, digest)
