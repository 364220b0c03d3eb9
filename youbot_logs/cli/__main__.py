"""``python -m youbot_logs.cli``: the ``youbot-logs`` command."""

from youbot_logs.cli.main import run

run()
