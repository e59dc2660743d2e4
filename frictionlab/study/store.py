"""Study results as a Parquet dataset, written as tasks finish, so a study can resume.

Layout of a results folder::

    RESULTS/
        study.json          spec digest, spec, task count, created
        part-00000.parquet  one file per flushed chunk of finished tasks
        part-00001.parquet
        ...

A part is written to a temporary name and renamed, so a crash leaves only whole parts. Each row
is one task: ``task_id``, ``controller``, ``kind``, ``status`` (``"ok"`` or ``"failed"``),
``error``, ``wall_time_s``, ``noise_seed``, ``design.<option>``, ``param.<field>``, and one
column per metric. Failed tasks are rows too — never dropped.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from frictionlab.study.errors import ResumeMismatch
from frictionlab.study.spec import StudySpec

_log = logging.getLogger(__name__)


class ResultStore:
    """Append-only Parquet store of task results.

    Parameters
    ----------
    folder : path
        Results folder (created if missing).
    spec : StudySpec
        The study; a folder holding a different spec (by digest) is refused.
    n_tasks : int
        Total tasks of the study, recorded in ``study.json``.
    flush_every : int
        Rows buffered before a part file is written.
    """

    def __init__(self, folder: str | Path, spec: StudySpec, n_tasks: int, *, flush_every: int = 50):
        import pyarrow  # noqa: F401  (fail early with a clear ImportError)

        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.flush_every = int(flush_every)
        self._buffer: list[dict[str, Any]] = []
        meta_path = self.folder / "study.json"
        digest = spec.digest()
        if meta_path.exists():
            meta = json.loads(meta_path.read_text())
            if meta.get("digest") != digest:
                raise ResumeMismatch(
                    f"{self.folder} holds results of another study (digest {meta.get('digest')}, "
                    f"this spec {digest}); choose another --out folder"
                )
        else:
            meta = {
                "digest": digest,
                "name": spec.name,
                "rig": spec.rig,
                "n_tasks": n_tasks,
                "created": datetime.now(UTC).isoformat(),
                "spec": spec.source,
            }
            meta_path.write_text(json.dumps(meta, indent=2, default=str))
        self._next_part = len(self._parts())

    def _parts(self) -> list[Path]:
        return sorted(self.folder.glob("part-*.parquet"))

    def finished_ids(self, *, include_failed: bool = False) -> set[str]:
        """Task ids already stored (``ok`` ones, plus failed ones if ``include_failed``)."""
        import pyarrow.parquet as pq

        done: set[str] = set()
        for part in self._parts():
            table = pq.read_table(part, columns=["task_id", "status"])
            for task_id, status in zip(
                table.column("task_id").to_pylist(), table.column("status").to_pylist(), strict=True
            ):
                if status == "ok" or include_failed:
                    done.add(task_id)
        return done

    def add(self, row: Mapping[str, Any]) -> None:
        """Buffer one result row; flush a part file when the buffer is full."""
        self._buffer.append(dict(row))
        if len(self._buffer) >= self.flush_every:
            self.flush()

    def add_many(self, rows: Iterable[Mapping[str, Any]]) -> None:
        for row in rows:
            self.add(row)

    def flush(self) -> None:
        """Write buffered rows as one new part (atomically, by rename)."""
        if not self._buffer:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        # Rows of different controllers carry different design columns: use the union of keys
        # (from_pylist would keep only the first row's).
        columns = list(dict.fromkeys(k for row in self._buffer for k in row))
        table = pa.Table.from_pylist([{k: row.get(k) for k in columns} for row in self._buffer])
        final = self.folder / f"part-{self._next_part:05d}.parquet"
        tmp = final.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, final)
        _log.debug("wrote %s (%d rows)", final.name, len(self._buffer))
        self._next_part += 1
        self._buffer.clear()

    def read(self) -> list[dict[str, Any]]:
        """All stored rows; a task stored twice (re-run after failure) keeps its last row."""
        import pyarrow.parquet as pq

        rows: dict[str, dict[str, Any]] = {}
        for part in self._parts():
            for row in pq.read_table(part).to_pylist():
                rows[row["task_id"]] = row
        return list(rows.values())
