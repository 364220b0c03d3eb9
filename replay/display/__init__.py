"""Everything that draws: Rerun recordings and viewers, matplotlib figures, colours, blueprints.

The engines (:mod:`youbot_logs.replay.engine`, :mod:`youbot_logs.compare`, the bag re-mapping in
:mod:`youbot_logs.bag`) compute; this package turns their results into pictures. Nothing outside
this package imports ``rerun`` or ``matplotlib``, and nothing below it imports it (the import
contracts in ``pyproject.toml`` say so, and ``lint-imports`` checks them).

- :mod:`.entities`: entity paths and the timeline shared by every recording (no Rerun import);
- :mod:`.palette`: one colour per class, series and log;
- :mod:`.rerun_out`: the Rerun sink (maps, scans, poses, plans, events, metric series);
- :mod:`.blueprints`: the viewer layouts;
- :mod:`.rerun_replay`: a replay's sink (logged | replayed | diff);
- :mod:`.view`: a log drawn as it was recorded; :mod:`.foreign`: a foreign bag drawn or replayed;
- :mod:`.compare_rrd`, :mod:`.compare_plot`, :mod:`.campaign_plot`: sessions side by side;
- :mod:`.viewer`: the native and web viewers;
- :mod:`.events`: an event's one-line text.
"""
