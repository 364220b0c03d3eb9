"""A command that writes Rerun output and no table runs without pandas: ``replay --rrd`` saves
0.3-0.45 s and some 40 MB by it.

pyarrow imports pandas the first time it converts anything, to recognize pandas objects among
its inputs. Its Python side asks whether a numpy array is a pandas Series, and its C++ side
loads pandas' ``NA`` and ``NaT`` to tell them apart from values in a Python list. Rerun makes its
first arrow array when a recording starts, so every ``replay --rrd`` loaded pandas, although
nothing in the recording is a pandas object. The replay's own tables are built with pandas only
when asked for (``--metrics``), and the recording's metric series are numpy columns
(:func:`youbot_logs.replay.engine.float_columns`).

:func:`without_pandas` makes ``import pandas`` fail for the duration of a command. pyarrow then
takes its no-pandas paths, which treat numpy arrays and Python values exactly as with pandas,
since none of them is a pandas object. The recording's rows are the same either way; a test
compares them, row for row. Anything that did need pandas in the meantime fails loudly with
``ModuleNotFoundError`` instead of slowing the command down.

pyarrow remembers the answer for the rest of the process: its C++ side never looks for pandas
again, so ``pa.array([pd.NA])`` would fail later in the same process. That is why this is the
CLI's choice for a whole command that ends the process, never a library's, and a no-op where
pandas is loaded already (a test session, a notebook).
"""

from __future__ import annotations

import contextlib

from youbot_logs._unimportable import unimportable


def without_pandas(enabled: bool = True) -> contextlib.AbstractContextManager[bool]:
    """Make pandas unimportable inside the block (module docstring). Yields whether it did:
    not when ``enabled`` is false or pandas is loaded already."""
    return unimportable("pandas", "this command runs without pandas", enabled)


__all__ = ["without_pandas"]
