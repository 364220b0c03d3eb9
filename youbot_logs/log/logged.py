"""What a session log says about how it was made: the configuration it was recorded with.

Library code (no CLI, no rich): the replay and the commands read it through here.
"""

from __future__ import annotations

from pathlib import Path

from youbot_logs import config as configmod
from youbot_logs.errors import LogError
from youbot_logs.log.reader import LogReader


def logged_config(reader: LogReader, path: Path) -> configmod.Config:
    """The configuration stored in a log's ``config.toml`` attachment."""
    attachments = reader.attachments()
    if "config.toml" not in attachments:
        raise LogError(f"{path}: has no config.toml attachment (not a youbot-logs recording?)")
    return configmod.loads(attachments["config.toml"].decode("utf-8"), source=f"{path}:config.toml")


__all__ = ["logged_config"]
