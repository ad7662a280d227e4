"""Balance experiments described in TOML (the format of ``scenarios/*.toml``), run from Python.

``run_scenario(source)`` runs one the way ``planar simulate`` does and returns a
:class:`ScenarioResult`: the summary (the keys and values of the CLI's ``summary.json``) and the
trace (one numpy array per column). It writes no file: the scenario's ``[output]`` table is
checked, and only its ``max_trace_mb`` is used, as the cap on the trace kept in memory.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Union

import numpy as np

from ._planar import _run_scenario_file, _run_scenario_text

__all__ = ["ScenarioResult", "run_scenario"]

Source = Union[str, "os.PathLike[str]"]


def _is_text(source: str) -> bool:
    """Whether a string is TOML text rather than a path: it has a newline, or it names no
    existing file and has a ``=``."""
    if "\n" in source:
        return True
    if os.path.isfile(source):
        return False
    return "=" in source


def run_scenario(source: Source, *, trace: bool = True) -> "ScenarioResult":
    """Runs a balance experiment described in TOML and returns its :class:`ScenarioResult`.

    ``source`` is a path (a ``pathlib.Path`` or any ``os.PathLike`` is always one) or TOML text.
    A ``str`` is TOML text when it contains a newline, or when it names no existing file and
    contains ``=``; otherwise it is a path. Relative paths inside a file (``robot.urdf``) are
    taken from the file's directory, inside text from the current directory.

    ``trace=False`` keeps no trace (``result.trace`` has empty columns; the summary is the
    same), for sweeps that need only the summary. The run releases the GIL; Ctrl-C stops it with
    ``KeyboardInterrupt``. Raises ``ScenarioError`` for a file that cannot be read or TOML that
    does not parse or has a bad value (the message has the file and line), ``BalanceError`` or
    ``ModelError`` for an experiment that cannot be set up.
    """
    if isinstance(source, os.PathLike):
        name, summary, names, columns = _run_scenario_file(os.fspath(source), trace)
    elif isinstance(source, str):
        if _is_text(source):
            name, summary, names, columns = _run_scenario_text(source, trace)
        else:
            name, summary, names, columns = _run_scenario_file(source, trace)
    else:
        raise TypeError(f"source: expected a path or TOML text, got {type(source).__name__}")
    return ScenarioResult(name, summary, names, columns)


class ScenarioResult:
    """The outcome of :func:`run_scenario`: ``name``, ``summary`` (a dict with the keys and
    values of ``summary.json``), ``trace`` (a dict of read-only numpy arrays, one per column, in
    the order of ``columns``) and ``to_pandas()`` / ``dataframe``. It pickles (the summary's text
    and the columns)."""

    def __init__(self, name: str, summary_json: str, columns: List[str], values: np.ndarray):
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[0] != len(columns):
            raise ValueError(f"values: expected shape ({len(columns)}, rows), got {values.shape}")
        values.setflags(write=False)
        self._name = name
        self._summary_json = summary_json
        self._columns = list(columns)
        self._values = values

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._name

    @property
    def summary(self) -> Dict[str, Any]:
        """The summary, as ``planar simulate`` writes it to ``summary.json`` (a new dict each
        time)."""
        return json.loads(self._summary_json)

    @property
    def summary_json(self) -> str:
        """The summary's JSON text, byte for byte what ``planar simulate`` writes."""
        return self._summary_json

    @property
    def columns(self) -> List[str]:
        """The trace's column names, in the order of ``trace.csv``."""
        return list(self._columns)

    @property
    def trace(self) -> Dict[str, np.ndarray]:
        """The trace: column name -> read-only float64 array (one value per recorded row)."""
        return {name: self._values[k] for k, name in enumerate(self._columns)}

    def __len__(self) -> int:
        """The number of recorded rows."""
        return self._values.shape[1]

    def to_pandas(self):
        """The trace as a pandas DataFrame (one column per trace column); needs pandas."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError(
                "ScenarioResult.to_pandas needs pandas, which is not installed: pip install pandas "
                "(or use result.trace, a dict of numpy arrays)"
            ) from e
        return pandas.DataFrame({name: self._values[k].copy() for k, name in enumerate(self._columns)})

    @property
    def dataframe(self):
        """``to_pandas()``."""
        return self.to_pandas()

    def __repr__(self) -> str:
        return (
            f"ScenarioResult(name={self._name!r}, outcome={self.summary.get('outcome')!r}, "
            f"rows={len(self)}, columns={len(self._columns)})"
        )

    def __reduce__(self):
        return (ScenarioResult, (self._name, self._summary_json, self._columns, np.array(self._values)))
