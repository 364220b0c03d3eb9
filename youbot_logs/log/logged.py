"""What a session log says about how it was made: the configuration it was recorded with.

Library code (no CLI, no rich): the replay and the commands read it through here.
"""

from __future__ import annotations

from pathlib import Path

from youbot_logs import config as configmod
from youbot_logs.errors import LogError
from youbot_logs.log.messages import String
from youbot_logs.log.reader import LogReader
from youbot_logs.log.topics import CONFIG_TOPIC, SCENE_TOPIC


def _latched(reader: LogReader, topic: str) -> str | None:
    """The text of the last message on one of the log's latched String topics (None when the
    log has none: an older recording). A recording has one; a branch (``youbot-logs branch``)
    has its parent's at 0 and its own from its branch point on."""
    info = reader.summary.topics.get(topic)
    if info is None or not info.count:
        return None
    text = None
    for _t, _ns, rec in reader.iter_messages([topic]):
        if isinstance(rec, String):
            text = rec.data
    return text


def logged_config(reader: LogReader, path: Path) -> configmod.Config:
    """The configuration stored in a log's ``config.toml`` attachment, or, when a tool dropped
    the attachments (a rosbag2 conversion), on its latched ``/youbot_logs/config`` topic."""
    attachments = reader.attachments()
    if "config.toml" in attachments:
        text = attachments["config.toml"].decode("utf-8")
        return configmod.loads(text, source=f"{path}:config.toml")
    latched = _latched(reader, CONFIG_TOPIC)
    if latched is None:
        raise LogError(
            f"{path}: has no config.toml attachment nor {CONFIG_TOPIC} topic "
            "(not a youbot-logs recording?)"
        )
    return configmod.loads(latched, source=f"{path}:{CONFIG_TOPIC}")


def logged_scene(reader: LogReader) -> bytes | None:
    """The ``scene.json`` attachment of a log, else its latched ``/youbot_logs/scene`` topic
    (None when it has neither)."""
    data = reader.attachments().get("scene.json")
    if data is not None:
        return data
    latched = _latched(reader, SCENE_TOPIC)
    return None if latched is None else latched.encode("utf-8")


__all__ = ["logged_config", "logged_scene"]
