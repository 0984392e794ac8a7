"""A sweep's results on disk: one part per finished run (parts/<run_id>.json, written by the
client as each result arrives), merged into results.parquet (merge); the rows flattened
(flatten) and typed for pyarrow (table)."""
import json
import os
from pathlib import Path

from .parameters import Task
from .spec import Run, Sweep


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dicts joined with ".", lists of scalars as key[k] (from 1), lists of records as
    JSON text."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, list | tuple):
            if all(v_ is None or isinstance(v_, bool | int | float | str) for v_ in v):
                out.update({f"{key}[{i}]": x for i, x in enumerate(v, start=1)})
            else:
                out[key] = json.dumps(v)
        else:
            out[key] = v
    return out


def _part_row(result: dict) -> dict:
    row = {k: result.get(k) for k in ("run_id", "engine", "worker", "task_wall_s", "task_cpu_s", "fmu_digest", "error")}
    s = result["summary"]
    if s is not None:
        row["checks_passed"] = all(c["passed"] for c in s["checks"]) if s["checks"] else None
        row.update(flatten(s))
    return row


def _column(values):
    import pyarrow as pa

    if all(v is None for v in values):
        return pa.array(values, type=pa.float64())
    if all(v is None or isinstance(v, bool) for v in values):
        return pa.array(values, type=pa.bool_())
    if all(v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in values):
        ints = all(v is None or isinstance(v, int) for v in values)
        return pa.array([None if v is None else (v if ints else float(v)) for v in values],
                        type=pa.int64() if ints else pa.float64())
    return pa.array([None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values], type=pa.string())


def table(rows: list[dict]):
    """A pyarrow Table of `rows` (dicts; the union of their keys, in first-seen order, missing as null)."""
    import pyarrow as pa

    keys = list(dict.fromkeys(k for r in rows for k in r))
    return pa.table({k: _column([r.get(k) for r in rows]) for k in keys})


def _write_parquet(tbl, path: Path):
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(tbl, tmp)
    os.replace(tmp, path)  # atomic: a part is there whole or not at all


PART = ".json"  # a part's suffix; PARTS_OLD: what earlier versions wrote (read, never written)
PARTS_OLD = (".parquet",)


def _part_path(parts: Path, run_id: str) -> Path | None:
    """The part of `run_id` in `parts` (None: not finished)."""
    for suffix in (PART, *PARTS_OLD):
        p = parts / f"{run_id}{suffix}"
        if p.is_file():
            return p
    return None


def finished(parts: Path) -> set[str]:
    """The run ids with a part in `parts`."""
    return {p.stem for suffix in (PART, *PARTS_OLD) for p in parts.glob(f"*{suffix}")}


def write_part(parts: Path, result: dict) -> Path:
    """One finished run's row as a JSON object (`parts/<run_id>.json`; floats in their
    shortest round-trip form, NaN as NaN), written whole or not at all. JSON, not Parquet:
    the client writes one per result while the workers run (a Parquet file of one row costs
    ~7 ms of the client's CPU, a JSON one ~0.2 ms); merge() makes the Parquet file."""
    p = parts / f"{result['run_id']}{PART}"
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(_part_row(result)))
    os.replace(tmp, p)  # atomic: a part is there whole or not at all
    return p


def read_part(path: Path) -> dict:
    """A part's row (JSON, or the Parquet of earlier versions)."""
    path = Path(path)
    if path.suffix == PART:
        return json.loads(path.read_text())
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()[0]


def _part_digest(parts: Path, run_id: str):
    p = _part_path(parts, run_id)
    try:
        return None if p is None else read_part(p).get("fmu_digest")
    except (OSError, KeyError, ValueError):
        return None


def merge(sw: Sweep, runs: list[Run], ts: list[Task], resolved: list[dict], out: Path) -> tuple[Path, int]:
    """results.parquet from the parts of the runs of this expansion (labels and parameters from
    the expansion): (path, rows)."""
    parts = out / "parts"
    rows, cache = [], {}
    for r, t, params in zip(runs, ts, resolved, strict=True):
        if t.run_id not in cache:
            p = _part_path(parts, t.run_id)
            cache[t.run_id] = None if p is None else read_part(p)
        part = cache[t.run_id]
        if part is None:
            continue
        row = {"run_id": t.run_id, "sweep": sw.name, "index": r.index, "variant": r.variant, "sample": r.sample}
        row.update({f"axis.{k}": v for k, v in r.point.items()})
        row.update({f"param.{k}": v for k, v in params.items()})
        row.update({k: v for k, v in part.items() if k != "run_id"})
        rows.append(row)
    path = out / "results.parquet"
    first = ["run_id", "sweep", "index", "variant", "sample"]
    axes = [f"axis.{a.name}" for a in sw.axes]
    params = list(dict.fromkeys(k for r in rows for k in r if k.startswith("param.")))
    rows = [{k: r.get(k) for k in first + axes + params} | r for r in rows]
    if rows:
        _write_parquet(table(rows), path)
    return path, len(rows)


def read_results(path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()
