"""One root exception type; every user-facing failure is one of its subclasses.

The CLI turns any :class:`YoubotLogsError` into one line (``youbot-logs: <message>``) and exit
code 1. Messages name the file and the problem, so they stand alone on a terminal.
"""

from __future__ import annotations


class YoubotLogsError(Exception):
    """Root of every error the toolkit raises on purpose."""


class ConfigError(YoubotLogsError):
    """An unknown key, an ill-typed value or an invalid combination in a configuration."""


class SceneError(YoubotLogsError):
    """A scene string or floor-plan file that cannot be turned into a world."""


class LogError(YoubotLogsError):
    """A log file that is missing, not MCAP, damaged, or lacks the topics a command needs."""


class InputError(YoubotLogsError):
    """Bad input data handed to an algorithm (e.g. a NaN in a scan)."""


class OutputError(YoubotLogsError):
    """An output path a command may not write (exists without --force, missing folder, ...)."""


class CdrError(LogError):
    """Bytes that are not a valid CDR encoding of the expected message type."""


class BagError(LogError):
    """A bag this tool did not write (an ``.mcap`` file or a rosbag2 folder) that lacks what a
    command needs: a LaserScan topic, a ``metadata.yaml``, a readable split, ..."""


class TransformError(BagError):
    """No transform between two frames of a bag at a stamp: an unknown frame name, no TF path
    between the frames, or a stamp beyond the samples by more than the transform timeout."""


class RerunOutputError(YoubotLogsError):
    """The recording cannot be written (an ``.rrd`` path that cannot be created, ...)."""


class ViewerUnavailable(RerunOutputError, RuntimeError):
    """The Rerun viewer cannot be started here (no display, no ``rerun`` executable, ...)."""
