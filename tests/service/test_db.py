"""``service/db.py``: a state database made by an earlier version gains the new columns."""

from __future__ import annotations

import sqlite3

from sqlalchemy import inspect
from sqlalchemy.dialects import sqlite as sqlite_dialect
from sqlalchemy.schema import CreateTable

from service.db import Database, Job


def test_an_earlier_state_database_gains_the_columns_added_since(tmp_path):
    path = tmp_path / "state.db"
    Database(f"sqlite:///{path}").create_all().dispose()
    ddl = str(CreateTable(Job.__table__).compile(dialect=sqlite_dialect.dialect()))
    old = ",\n".join(line.rstrip(", ") for line in ddl.strip().splitlines()[1:-1]
                     if "submit_key" not in line and "policy_json" not in line)
    con = sqlite3.connect(path)  # what the previous release made: no submit_key, no policy
    con.executescript("PRAGMA foreign_keys=OFF; DROP TABLE jobs;"
                      f"CREATE TABLE jobs (\n{old}\n);"
                      "INSERT INTO jobs (id, name, state, priority, usd_path, output_pattern,"
                      " options_json, chunk_size, frame_count, created_at) VALUES"
                      " ('0123456789ab', 'old', 'done', 0, '/a.usda', '/o.exr', '{}', 1, 1, 0);")
    con.close()
    db = Database(f"sqlite:///{path}").create_all()
    try:
        columns = {c["name"] for c in inspect(db.engine).get_columns("jobs")}
        assert {"submit_key", "policy_json"} <= columns
        unique = [i for i in inspect(db.engine).get_indexes("jobs") if i["unique"]]
        assert [i["column_names"] for i in unique] == [["submit_key"]]
        from service import views
        assert views.get_job(db, "0123456789ab")["name"] == "old"  # the old row still reads
    finally:
        db.dispose()
