"""The kiosk's log: rotating files so that months unattended cannot fill the disk."""

from __future__ import annotations

import logging
import logging.handlers
from pathlib import Path

LOGGER = "vcreature.kiosk"


def setup_logging(folder: Path, max_bytes: int, backups: int, echo: bool = False) -> logging.Logger:
    """The kiosk logger writing to folder/kiosk.log, rotated at max_bytes with `backups` old files."""
    folder.mkdir(parents=True, exist_ok=True)
    logger = logging.getLogger(LOGGER)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    for handler in list(logger.handlers):
        logger.removeHandler(handler)
        handler.close()
    handler = logging.handlers.RotatingFileHandler(folder / "kiosk.log", maxBytes=max_bytes,
                                                   backupCount=backups, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logger.addHandler(handler)
    if echo:  # under systemd, stderr goes to the journal, which has its own limits
        stream = logging.StreamHandler()
        stream.setFormatter(logging.Formatter("vcreature kiosk: %(levelname)s %(message)s"))
        logger.addHandler(stream)
    return logger


def close_logging() -> None:
    """Close the kiosk logger's files."""
    logger = logging.getLogger(LOGGER)
    for handler in list(logger.handlers):
        logger.removeHandler(handler)
        handler.close()
