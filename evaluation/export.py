"""Export a results DB to CSV (stdlib) or Parquet (pyarrow): the trials, and the samples beside them.

`PATH` gets the trials; `PATH` with `_samples` before the suffix gets the time series (joined on `key`). The DB is
opened read-only; each file is written atomically, so a failed export leaves an earlier one as it was.
"""

from __future__ import annotations

import csv
from pathlib import Path

from evaluation.store import Store
from policies.atomic import atomic_path


def samples_path(path: Path) -> Path:
    """Where the samples of an export to `path` go."""
    return path.with_name(f"{path.stem}_samples{path.suffix}")


def _tables(db: str | Path) -> tuple[list[dict], list[dict]]:
    with Store(db, read_only=True) as store:
        return store.trials(), store.samples()


def export_csv(db: str | Path, path: str | Path) -> list[Path]:
    """Write trials and samples as two CSV files; returns their paths."""
    path = Path(path)
    written = []
    for target, rows in zip((path, samples_path(path)), _tables(db)):
        with atomic_path(target) as temporary, open(temporary, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["key"])
            writer.writeheader()
            writer.writerows(rows)
        written.append(target)
    return written


def export_parquet(db: str | Path, path: str | Path) -> list[Path]:
    """Write trials and samples as two Parquet files (needs pyarrow); returns their paths."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as error:
        raise RuntimeError("Parquet export needs pyarrow, which is not installed: pip install pyarrow") from error
    path = Path(path)
    written = []
    for target, rows in zip((path, samples_path(path)), _tables(db)):
        with atomic_path(target) as temporary:
            pq.write_table(pa.Table.from_pylist(rows), temporary)
        written.append(target)
    return written
