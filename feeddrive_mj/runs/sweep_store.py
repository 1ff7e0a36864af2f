"""A sweep's output folder: one part file per finished run, merged into the results table.

Layout of ``DIR`` (docs/sweep.md):

- ``parts/<run_id>.parquet``: the rows of one finished run (one per engine), written atomically
  by the process that drives the sweep as soon as the run's result arrives. A part is the
  record that the run is done: a rerun into the same folder skips its run id.
- ``results.parquet`` and ``results.csv``: every finished row of the sweep's points, in point
  and engine order, with the point's swept values; merged from the parts (atomically) at the
  end of a sweep, on an interruption and on a resume.
- ``runs/<run_id>/``: the histories of a run (with ``--keep-histories``), written before its
  part, so that a part with histories wanted implies the histories are there.

The columns: ``point``, ``run_id``, ``engine``, the swept dotted keys, ``status`` (``ok`` or
``error``), ``message``, the metric columns of :mod:`feeddrive_mj.analysis.rows`, and
``wall_time_s`` (the engine's own wall time; the one column that differs between two runs of
the same sweep).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from feeddrive_mj import engines as engine_registry
from feeddrive_mj.analysis.rows import metric_columns
from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.inputs.sweep import Sweep
from feeddrive_mj.provenance import atomic_write_bytes
from feeddrive_mj.runs.output import SWEEP_FILES, check_target

STATUS_OK = "ok"
STATUS_ERROR = "error"
#: The columns of a part file before the metrics, and after them.
_HEAD = (("run_id", pa.string()), ("engine", pa.string()))
_STATUS = (("status", pa.string()), ("message", pa.string()))
_TAIL = (("wall_time_s", pa.float64()),)


def part_schema(engines: Sequence[str]) -> pa.Schema:
    """The schema of a part file for a run on ``engines``."""
    metrics = [(c, pa.float64()) for c in metric_columns(engine_registry.comparison_pairs(engines))]
    return pa.schema([*_HEAD, *_STATUS, *metrics, *_TAIL])


def results_schema(sweep: Sweep, engines: Sequence[str]) -> pa.Schema:
    """The schema of results.parquet: point, the part's columns and the swept values."""
    first = dict(sweep.points.values(0)) if len(sweep.points) else {}
    swept = [
        (k, pa.string() if isinstance(first.get(k), str) else pa.float64()) for k in sweep.axes
    ]
    metrics = [(c, pa.float64()) for c in metric_columns(engine_registry.comparison_pairs(engines))]
    return pa.schema([("point", pa.int64()), *_HEAD, *swept, *_STATUS, *metrics, *_TAIL])


class SweepStore:
    """The output folder of one sweep on a fixed list of engines."""

    def __init__(self, out_dir: str | Path, engines: Sequence[str]) -> None:
        self.root = Path(out_dir)
        self.engines = tuple(engines)
        self.parts = self.root / "parts"
        self.schema = part_schema(self.engines)
        #: The rows of the parts this store wrote, by run id, as they read back: the merge
        #: reads only the parts of earlier runs from disk.
        self._written: dict[str, list[dict[str, Any]]] = {}

    def check_folder(self, identity: Mapping[str, Any], replace: bool = False) -> bool:
        """Check the folder before anything runs (nothing is written); True for a new sweep,
        False to resume the same sweep (:func:`same_sweep`).

        A folder that is new or empty takes a new sweep; one whose ``sweep.json`` records the
        same identity (base scenario and engines) is resumed; anything else (another sweep,
        a run's folder, other files) is refused unless ``replace``. With ``replace``, a
        sweep's folder (nothing but :data:`feeddrive_mj.runs.output.SWEEP_FILES`) is replaced
        whole, the same sweep's too.

        Raises
        ------
        ScenarioError
            One line naming ``--out``.
        """
        target = check_target(self.root, replace=True, files=SWEEP_FILES)  # a path one can use
        if replace or not target.is_dir() or not any(target.iterdir()):
            return True
        if same_sweep(target, identity):
            return False
        what = "another sweep" if (target / "sweep.json").is_file() else "no sweep of this kind"
        raise ScenarioError(
            f"--out: {self.root} holds {what} (a sweep resumes only into the folder of the "
            "same sweep: the same base scenario and engines); give a new folder, or --replace "
            "(replace=True) to replace a sweep's folder whole"
        )

    def open(self, replace: bool = False) -> None:
        """Create the folder (with ``replace``: an earlier sweep's folder removed first)."""
        if replace and self.root.is_dir():
            check_target(self.root, replace=True, files=SWEEP_FILES)
            shutil.rmtree(self.root)
        self.root.mkdir(parents=True, exist_ok=True)

    def part_path(self, run_id: str) -> Path:
        """Where the part file of a run lives."""
        return self.parts / f"{run_id}.parquet"

    def history_dir(self, run_id: str) -> Path:
        """Where the histories of a run live (``--keep-histories``)."""
        return self.root / "runs" / run_id

    def finished(self, run_ids: Sequence[str], histories: bool = False) -> set[str]:
        """The run ids among ``run_ids`` whose part holds a row for each engine of this store
        (and, with ``histories``, whose histories were written if any engine ran)."""
        done = set()
        for rid in run_ids:
            path = self.part_path(rid)
            if not path.is_file():
                continue
            part = pq.read_table(path, columns=["engine", "status"]).to_pydict()
            if sorted(part["engine"]) != sorted(self.engines):
                continue
            ran = STATUS_OK in part["status"]
            if histories and ran and not (self.history_dir(rid) / "summary.json").is_file():
                continue
            done.add(rid)
        return done

    def write_part(self, run_id: str, rows: Sequence[Mapping[str, Any]]) -> Path:
        """Write a finished run's rows atomically (the run then counts as finished)."""
        table = pa.Table.from_pylist([{"run_id": run_id, **r} for r in rows], schema=self.schema)
        path = atomic_write_bytes(self.part_path(run_id), _parquet_bytes(table))
        self._written[run_id] = table.to_pylist()  # what the part reads back as (lossless)
        return path

    def read_parts(self, run_ids: Sequence[str]) -> dict[str, list[dict[str, Any]]]:
        """The rows of the finished runs among ``run_ids``, by run id."""
        out = {}
        for rid in run_ids:
            path = self.part_path(rid)
            if path.is_file():
                out[rid] = pq.read_table(path).to_pylist()
        return out

    def merge(
        self,
        sweep: Sweep,
        extra: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> pa.Table:
        """Write results.parquet and results.csv from the parts of the sweep's points.

        Parameters
        ----------
        sweep : Sweep
            The points (their order and swept values come from here, not from the parts).
        extra : mapping, optional
            Rows by run id of runs without a part (runs the executor lost): in the table, not
            on record as finished.
        metadata : mapping, optional
            JSON-serialisable facts stored in results.parquet's schema metadata.
        """
        ids = sweep.points.run_ids()
        earlier = self.read_parts([rid for rid in ids if rid not in self._written])
        mine = {rid: self._written[rid] for rid in ids if rid in self._written}
        found = {**(extra or {}), **earlier, **mine}
        order = {e: i for i, e in enumerate(self.engines)}
        rows = []
        for i, rid in enumerate(ids):
            values = dict(sweep.points.values(i))
            for r in sorted(found.get(rid, []), key=lambda r: order.get(r["engine"], 0)):
                rows.append({**r, "point": i, "run_id": rid, **values})
        schema = results_schema(sweep, self.engines)
        if metadata:
            schema = schema.with_metadata({"feeddrive": json.dumps(metadata, sort_keys=True)})
        table = pa.Table.from_pylist(rows, schema=schema)
        atomic_write_bytes(self.root / "results.parquet", _parquet_bytes(table))
        sink = pa.BufferOutputStream()
        pa_csv.write_csv(table, sink)
        atomic_write_bytes(self.root / "results.csv", sink.getvalue().to_pybytes())
        return table


def _parquet_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def read_results(out_dir: str | Path) -> pa.Table:
    """results.parquet of a sweep folder."""
    return pq.read_table(Path(out_dir) / "results.parquet")


def same_sweep(folder: Path, identity: Mapping[str, Any]) -> bool:
    """Whether ``folder/sweep.json`` records ``identity`` (read back as JSON, so numbers and
    lists compare as written)."""
    path = folder / "sweep.json"
    if not path.is_file():
        return False
    try:
        found = json.loads(path.read_text(encoding="utf-8")).get("identity")
    except (OSError, ValueError, AttributeError):
        return False
    return found == json.loads(json.dumps(identity))
