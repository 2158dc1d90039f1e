"""A route's force series for test rigs, written as the drive goes: `series.csv` and
`series.parquet`, the same rows, every N-th RK4 step. Columns: `t` (s), `x` (m, the front
axle's position on the route), `section` (its number, from 1), then the contact, axle and
seat forces (N).

Each piece of a drive appends to part files of its own (Parquet in row groups of about
ROWS_PER_GROUP rows, CSV in blocks, both by pyarrow), which are joined in order at the end
a row group or a block at a time: nothing holds the whole series. The files appear under
their names only when complete (written under temporary names, then renamed), with the
permissions an ordinary `open` gives.
"""

from __future__ import annotations

import os
import secrets
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from runtime.files import CREATE, MODE

ROWS_PER_GROUP = 65_536
COPY_BLOCK = 1 << 20         # bytes


def schema(forces: list[str]) -> pa.Schema:
    return pa.schema([("t", pa.float64()), ("x", pa.float64()), ("section", pa.int32()),
                      *((name, pa.float64()) for name in forces)])


def _private(path: Path) -> Path:
    """A new empty file beside `path` under a temporary name, mode 0666 less the umask."""
    partial = path.with_name(f".{path.name}.{secrets.token_hex(8)}")
    os.close(os.open(partial, CREATE, MODE))
    return partial


class SeriesPart:
    """The rows one piece of a drive writes, in its own part files."""

    def __init__(self, folder: Path, forces: list[str]):
        self.schema = schema(forces)
        self.csv = _private(folder / "series.csv")
        self.parquet = _private(folder / "series.parquet")
        self._csv = pa_csv.CSVWriter(str(self.csv), self.schema,
                                     write_options=pa_csv.WriteOptions(include_header=False))
        self._parquet = pq.ParquetWriter(str(self.parquet), self.schema)
        self._held: list[pa.RecordBatch] = []
        self.rows = 0

    def append(self, t: np.ndarray, x: np.ndarray, section: int,
               forces: np.ndarray) -> None:
        """Rows at times `t` (s), places `x` (m), in `section`, forces (rows x forces, N)."""
        if not len(t):
            return
        columns = [pa.array(t), pa.array(x), pa.array(np.full(len(t), section, np.int32)),
                   *(pa.array(np.ascontiguousarray(forces[:, j]))
                     for j in range(forces.shape[1]))]
        self._held.append(pa.RecordBatch.from_arrays(columns, schema=self.schema))
        self.rows += len(t)
        if sum(b.num_rows for b in self._held) >= ROWS_PER_GROUP:
            self._flush()

    def held_bytes(self) -> int:
        """The rows held for the next row group (B): fewer than ROWS_PER_GROUP more."""
        return sum(b.nbytes for b in self._held)

    def _flush(self) -> None:
        if self._held:
            table = pa.Table.from_batches(self._held, schema=self.schema)
            self._parquet.write_table(table, row_group_size=ROWS_PER_GROUP)
            self._csv.write_table(table)
            self._held = []

    def close(self) -> None:
        self._flush()
        self._parquet.close()
        self._csv.close()

    def discard(self) -> None:
        self.csv.unlink(missing_ok=True)
        self.parquet.unlink(missing_ok=True)


def join(parts: list[SeriesPart], folder: Path, forces: list[str]) -> None:
    """The parts, in order, as `series.csv` (with its header) and `series.parquet`."""
    csv_path, parquet_path = folder / "series.csv", folder / "series.parquet"
    csv_partial, parquet_partial = _private(csv_path), _private(parquet_path)
    try:
        with open(csv_partial, "wb") as out:
            out.write((",".join(schema(forces).names) + "\n").encode())
            for part in parts:
                with open(part.csv, "rb") as f:
                    shutil.copyfileobj(f, out, COPY_BLOCK)
        with pq.ParquetWriter(str(parquet_partial), schema(forces)) as writer:
            for part in parts:
                source = pq.ParquetFile(str(part.parquet))
                for group in range(source.num_row_groups):
                    writer.write_table(source.read_row_group(group))
        os.replace(csv_partial, csv_path)
        os.replace(parquet_partial, parquet_path)
    finally:
        csv_partial.unlink(missing_ok=True)
        parquet_partial.unlink(missing_ok=True)
        for part in parts:
            part.discard()
