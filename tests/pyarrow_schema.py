#!/usr/bin/env python3
"""Check every Parquet table of a wlppm results directory against the documented schema.

Usage: python3 tests/pyarrow_schema.py DIR

Finds DIR/<table>.parquet and DIR/<table>/*.parquet, and checks with pyarrow, independently of
the Rust code that wrote them:
  * the table is one of the documented tables and matches the file's `wlppm.table` metadata,
  * column names and order, Arrow types, nullability and the `unit` field metadata,
  * key-value metadata: wlppm.study, wlppm.seed (decimal), wlppm.version, wlppm.table,
    wlppm.schema_version ("6"), and nothing that looks like a timestamp or a path,
  * the file decodes, non-nullable columns hold no null, and each table folder reads as one
    dataset with pyarrow.

The schema below is copied from the schema reference in src/store/mod.rs (also in the README);
a change there must be made here too. Exit status: 0 all good, 1 a mismatch (each printed),
2 usage error or pyarrow missing.
"""
import os
import re
import sys

try:
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError:  # pragma: no cover
    print("pyarrow_schema.py: pyarrow is not installed (pip install pyarrow)", file=sys.stderr)
    sys.exit(2)

SCHEMA_VERSION = "6"
S, F, U32, U64 = pa.string(), pa.float64(), pa.uint32(), pa.uint64()

# (name, type, nullable, unit)
KEY = [
    ("case", S, False, ""),
    ("l2", F, False, ""),
    ("l1_mm", F, False, "mm"),
    ("fleet", S, False, ""),
    ("replicate", U32, False, ""),
]


def stats_columns(prefix, unit):
    return [
        (f"{prefix}_mean", F, True, unit),
        (f"{prefix}_median", F, True, unit),
        (f"{prefix}_p05", F, True, unit),
        (f"{prefix}_q25", F, True, unit),
        (f"{prefix}_q75", F, True, unit),
        (f"{prefix}_p95", F, True, unit),
        (f"{prefix}_ci95_lo", F, True, unit),
        (f"{prefix}_ci95_hi", F, True, unit),
        (f"{prefix}_n", U32, False, ""),
    ]


TABLES = {
    "realizations": KEY
    + [
        ("surface_seed", U64, False, ""),
        ("thickness_seed", U64, False, ""),
        ("status", S, False, ""),
        ("error", S, True, ""),
        ("critical_rut_passes", F, True, "passes"),
        ("critical_fatigue_passes", F, True, "passes"),
        ("critical_passes", F, True, "passes"),
        ("failure_rut_passes", F, True, "passes"),
        ("failure_fatigue_passes", F, True, "passes"),
        ("failure_passes", F, True, "passes"),
        ("failure_mode", S, True, ""),
        ("passes", F, True, "passes"),
        ("rut_mean_mm", F, True, "mm"),
        ("rut_p95_mm", F, True, "mm"),
        ("rut_max_mm", F, True, "mm"),
        ("rut_asphalt_mean_mm", F, True, "mm"),
        ("rut_subgrade_mean_mm", F, True, "mm"),
        ("fatigue_p95", F, True, ""),
        ("fatigue_max", F, True, ""),
        ("iri_mm_per_m", F, True, "mm/m"),
        ("liftoff_events", U64, True, ""),
        ("stopped_passes", F, True, "passes"),
        ("force_correlation", F, True, ""),
        ("force_concentration", F, True, ""),
        ("force_concentration_fatigue", F, True, ""),
        ("force_concentration_subgrade", F, True, ""),
        ("aggregate_p95_static", F, True, ""),
        ("aggregate_p95_static_fatigue", F, True, ""),
        ("aggregate_p95_static_subgrade", F, True, ""),
        ("stop_limit", S, True, ""),
        ("stop_past_limit_mm", F, True, "mm"),
    ],
    "series": KEY
    + [
        ("increment", U32, False, ""),
        ("passes", F, False, "passes"),
        ("rut_p95_mm", F, False, "mm"),
        ("fatigue_p95", F, False, ""),
    ],
    "histories": KEY
    + [
        ("increment", U32, False, ""),
        ("passes", F, False, "passes"),
        ("years", F, False, "years"),
        ("air_temperature_c", F, False, "degC"),
        ("rut_mean_mm", F, False, "mm"),
        ("rut_p95_mm", F, False, "mm"),
        ("rut_max_mm", F, False, "mm"),
        ("rut_asphalt_mean_mm", F, False, "mm"),
        ("rut_subgrade_mean_mm", F, False, "mm"),
        ("fatigue_mean", F, False, ""),
        ("fatigue_p95", F, False, ""),
        ("fatigue_max", F, False, ""),
        ("iri_mm_per_m", F, False, "mm/m"),
        ("modulus_ratio_mean", F, False, ""),
        ("liftoff_events", U64, False, ""),
    ],
    "replicate_metrics": KEY
    + [
        ("plrf_percent", F, True, "%"),
        ("se_percent", F, True, "%"),
    ],
    "group_summary": [
        ("l2", F, False, ""),
        ("l1_mm", F, False, "mm"),
        ("fleet", S, False, ""),
        ("case", S, False, ""),
        ("replicates", U32, False, ""),
        ("failed_realizations", U32, False, ""),
        ("validity_stops", U32, False, ""),
        ("failure_mode", S, True, ""),
    ]
    + stats_columns("critical_passes", "passes")
    + stats_columns("failure_passes", "passes")
    + stats_columns("plrf_percent", "%")
    + stats_columns("se_percent", "%"),
    "curves": [
        ("l2", F, False, ""),
        ("l1_mm", F, False, "mm"),
        ("fleet", S, False, ""),
        ("case", S, False, ""),
        ("replicates", U32, False, ""),
        ("increment", U32, False, ""),
        ("passes", F, False, "passes"),
        ("rut_p95_median_mm", F, False, "mm"),
        ("rut_p95_p05_mm", F, False, "mm"),
        ("rut_p95_p95_mm", F, False, "mm"),
        ("fatigue_p95_median", F, False, ""),
        ("fatigue_p95_p05", F, False, ""),
        ("fatigue_p95_p95", F, False, ""),
    ],
    "profiles": KEY
    + [
        ("passes", F, False, "passes"),
        ("x_m", F, False, "m"),
        ("elevation_m", F, False, "m"),
        ("rut_mm", F, False, "mm"),
        ("rut_asphalt_mm", F, False, "mm"),
        ("rut_subgrade_mm", F, False, "mm"),
        ("fatigue", F, False, ""),
        ("thickness_m", F, False, "m"),
        ("modulus_ratio", F, False, ""),
    ],
    "thickness": KEY
    + [
        ("x_m", F, False, "m"),
        ("thickness_m", F, False, "m"),
        ("level", U32, False, ""),
        ("level_thickness_m", F, False, "m"),
    ],
}

REQUIRED_KV = ["wlppm.study", "wlppm.seed", "wlppm.version", "wlppm.table", "wlppm.schema_version"]
# Anything in the metadata that looks like a timestamp or an absolute path breaks determinism.
SUSPICIOUS = re.compile(r"(\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2})|(^/)|(^[A-Za-z]:\\)")


def find_files(root):
    """(table name from the path, file path) for every Parquet file, sorted."""
    found = []
    for name in sorted(os.listdir(root)):
        path = os.path.join(root, name)
        if os.path.isfile(path) and name.endswith(".parquet"):
            found.append((name[: -len(".parquet")], path))
        elif os.path.isdir(path):
            for part in sorted(os.listdir(path)):
                if part.endswith(".parquet"):
                    found.append((name, os.path.join(path, part)))
    return found


def check_file(table, path):
    problems = []
    if table not in TABLES:
        return [f"{path}: `{table}` is not a documented table ({', '.join(sorted(TABLES))})"]
    meta = pq.read_metadata(path)
    kv = {k.decode(): v.decode() for k, v in (meta.metadata or {}).items()}
    for key in REQUIRED_KV:
        if key not in kv:
            problems.append(f"{path}: key-value metadata `{key}` missing")
    if kv.get("wlppm.table", table) != table:
        problems.append(f"{path}: wlppm.table is {kv.get('wlppm.table')!r}, the path says {table!r}")
    if "wlppm.schema_version" in kv and kv["wlppm.schema_version"] != SCHEMA_VERSION:
        problems.append(f"{path}: wlppm.schema_version is {kv['wlppm.schema_version']!r}, expected {SCHEMA_VERSION!r}")
    if "wlppm.seed" in kv and not kv["wlppm.seed"].isdigit():
        problems.append(f"{path}: wlppm.seed {kv['wlppm.seed']!r} is not a decimal integer")
    for key, value in kv.items():
        if key.startswith("wlppm.") and key not in REQUIRED_KV:
            problems.append(f"{path}: unexpected key-value metadata `{key}`")
        if key.startswith("wlppm.") and SUSPICIOUS.search(value):
            problems.append(f"{path}: `{key}` = {value!r} looks like a timestamp or a path")

    schema = pq.read_schema(path)
    want = TABLES[table]
    names = [f.name for f in schema]
    if names != [w[0] for w in want]:
        problems.append(f"{path}: columns {names} != documented {[w[0] for w in want]}")
    for name, typ, nullable, unit in want:
        if name not in names:
            continue
        field = schema.field(name)
        if field.type != typ:
            problems.append(f"{path}: column `{name}` has type {field.type}, documented {typ}")
        if field.nullable != nullable:
            problems.append(f"{path}: column `{name}` nullable={field.nullable}, documented {nullable}")
        got_unit = (field.metadata or {}).get(b"unit", b"").decode()
        if got_unit != unit:
            problems.append(f"{path}: column `{name}` unit {got_unit!r}, documented {unit!r}")

    data = pq.read_table(path)
    for name, _typ, nullable, _unit in want:
        if not nullable and name in data.column_names and data.column(name).null_count:
            problems.append(f"{path}: non-nullable column `{name}` holds {data.column(name).null_count} null(s)")
    if data.num_rows != meta.num_rows:
        problems.append(f"{path}: decoded {data.num_rows} rows, footer says {meta.num_rows}")
    return problems


def main(argv):
    if len(argv) != 2 or not os.path.isdir(argv[1]):
        print("usage: pyarrow_schema.py RESULTS_DIR", file=sys.stderr)
        return 2
    root = argv[1]
    files = find_files(root)
    if not files:
        print(f"pyarrow_schema.py: no Parquet files under {root}", file=sys.stderr)
        return 1
    problems = []
    for table, path in files:
        try:
            problems.extend(check_file(table, path))
        except Exception as e:  # unreadable file
            problems.append(f"{path}: cannot be read by pyarrow: {e}")
    # Each part folder must read as one dataset (what pandas/polars/DuckDB users will do).
    for name in sorted({t for t, p in files if os.path.dirname(p) != os.path.normpath(root)}):
        folder = os.path.join(root, name)
        try:
            pq.read_table(folder)
        except Exception as e:
            problems.append(f"{folder}: does not read as one dataset: {e}")
    for p in problems:
        print(p)
    print(f"pyarrow_schema.py: {len(files)} file(s), {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
