"""Job, chunk, frame, worker and event tables (SQLAlchemy), the service's source of truth.

SQLite runs in WAL mode with ``BEGIN IMMEDIATE`` transactions so that several worker
processes serialise their writes instead of failing a read→write lock upgrade; PostgreSQL
is used as is (READ COMMITTED) and transitions that look at siblings lock the job row first
(``Database.lock_job``), always in the order job → chunk → frames.

Times are UNIX seconds (float) from the writer's clock: hosts need NTP, as every render
farm does. Huey's result store is never consulted.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

from sqlalchemy import (
    Boolean,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    create_engine,
    event,
    inspect,
    select,
    text,
)
from sqlalchemy.engine import make_url
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

# Job states (the CLI and API vocabulary); chunk and frame states are listed at their columns.
JOB_STATES = ("queued", "running", "paused", "done", "failed", "canceled")
FINAL_JOB_STATES = ("done", "failed", "canceled")


class Base(DeclarativeBase):
    pass


class Job(Base):
    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    state: Mapped[str] = mapped_column(String(16), index=True)
    priority: Mapped[int] = mapped_column(Integer, default=0)
    usd_path: Mapped[str] = mapped_column(Text)
    output_pattern: Mapped[str] = mapped_column(Text)
    frame_spec: Mapped[str | None] = mapped_column(Text, nullable=True)
    options_json: Mapped[str] = mapped_column(Text)      # RecordOptions as JSON
    chunk_size: Mapped[int] = mapped_column(Integer)
    frame_count: Mapped[int] = mapped_column(Integer)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[float] = mapped_column(Float)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    finished_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    # The submitter's Idempotency-Key: a resubmission with it returns this job.
    submit_key: Mapped[str | None] = mapped_column(String(64), nullable=True, unique=True)
    # sha256 of the submitted body: the same key with another body is refused (422).
    submit_hash: Mapped[str | None] = mapped_column(String(64), nullable=True)
    # The roots the API confined the job to, {"input_roots": [...], "output_roots": [...]}:
    # the render server enforces the same ones on every layer, asset and output.
    policy_json: Mapped[str | None] = mapped_column(Text, nullable=True)
    # Frames [0, next_index) have chunk and frame rows; the rest exist only as the frame
    # spec until a claim takes them (None: a job of an earlier version, all rows made).
    next_index: Mapped[int | None] = mapped_column(Integer, nullable=True)
    # The epoch of the job's queue hints: bumped by resume, retry and priority changes, so
    # earlier hints are dropped when dequeued. ``hint_due``: when the reconcile pass gives
    # the job another hint if no claim happened meanwhile (doubling each time: ``rehints``).
    hint_ticket: Mapped[int | None] = mapped_column(Integer, nullable=True)
    hint_due: Mapped[float | None] = mapped_column(Float, nullable=True, index=True)
    rehints: Mapped[int | None] = mapped_column(Integer, nullable=True)


class Chunk(Base):
    """Frames [index × chunk_size, …) of a job, made when a worker first claims them."""

    __tablename__ = "chunks"
    __table_args__ = (Index("ix_chunks_state_expires", "state", "lease_expires"),
                      Index("ix_chunks_job_state", "job_id", "state"))
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    index: Mapped[int] = mapped_column(Integer)
    # queued | leased | paused | done | failed | canceled
    state: Mapped[str] = mapped_column(String(16), index=True)
    priority: Mapped[int] = mapped_column(Integer, default=0)
    ticket: Mapped[int] = mapped_column(Integer, default=0)   # unused: hints name jobs now
                                                              # (kept for older databases)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    lease_token: Mapped[str | None] = mapped_column(String(40), nullable=True)
    lease_expires: Mapped[float | None] = mapped_column(Float, nullable=True)
    worker_id: Mapped[str | None] = mapped_column(String(120), nullable=True, index=True)
    queued_at: Mapped[float | None] = mapped_column(Float, nullable=True, index=True)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True, index=True)
    finished_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    not_before: Mapped[float | None] = mapped_column(Float, nullable=True)  # retry back-off


class Frame(Base):
    __tablename__ = "frames"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    chunk_id: Mapped[int] = mapped_column(ForeignKey("chunks.id", ondelete="CASCADE"),
                                          index=True)
    index: Mapped[int] = mapped_column(Integer)          # position in the job's frame list
    time_code: Mapped[float | None] = mapped_column(Float, nullable=True)  # None: default time
    path: Mapped[str] = mapped_column(Text)
    state: Mapped[str] = mapped_column(String(16))  # queued | rendering | done | failed | canceled
    attempts: Mapped[int] = mapped_column(Integer, default=0)  # renders started
    skipped: Mapped[bool] = mapped_column(Boolean, default=False)  # valid file found on resume
    wall_ms: Mapped[float | None] = mapped_column(Float, nullable=True)
    worker_id: Mapped[str | None] = mapped_column(String(120), nullable=True)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    finished_at: Mapped[float | None] = mapped_column(Float, nullable=True, index=True)
    warnings_json: Mapped[str | None] = mapped_column(Text, nullable=True)  # render warnings
    tiles_done: Mapped[int | None] = mapped_column(Integer, nullable=True)  # a tiled frame's
    tiles_total: Mapped[int | None] = mapped_column(Integer, nullable=True)  # progress
    progress_at: Mapped[float | None] = mapped_column(Float, nullable=True, index=True)


class FolderClaim(Base):
    """A live job (queued, running, paused) owns its frame files in one output folder: a
    submission whose files meet another live job's in that folder is refused. One row per
    job and folder, whatever the number of frames; deleted when the job ends."""

    __tablename__ = "folder_claims"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    folder_hash: Mapped[str] = mapped_column(String(64), index=True)  # sha256 of the folder
    folder: Mapped[str] = mapped_column(Text)


class Worker(Base):
    __tablename__ = "workers"
    id: Mapped[str] = mapped_column(String(120), primary_key=True)
    host: Mapped[str] = mapped_column(String(200))
    pid: Mapped[int] = mapped_column(Integer)
    render_pid: Mapped[int | None] = mapped_column(Integer, nullable=True)
    state: Mapped[str] = mapped_column(String(16))       # idle | busy | offline
    chunk_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    frames_rendered: Mapped[int] = mapped_column(Integer, default=0)
    started_at: Mapped[float] = mapped_column(Float)
    last_seen: Mapped[float] = mapped_column(Float)


class Event(Base):
    """Append-only log: the monitor's log tail and the SSE stream read it."""

    __tablename__ = "events"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    ts: Mapped[float] = mapped_column(Float)
    job_id: Mapped[str | None] = mapped_column(String(32), nullable=True, index=True)
    kind: Mapped[str] = mapped_column(String(32))        # submitted, claimed, frame, error…
    level: Mapped[str] = mapped_column(String(8), default="info")
    source: Mapped[str] = mapped_column(String(120), default="")
    message: Mapped[str] = mapped_column(Text)


class Database:
    """Engine + session factory for one URL. Thread-safe; one per process (never shared
    across a fork). Callers use ``with db.session() as s:`` — one transaction, committed
    on exit, rolled back on error."""

    def __init__(self, url: str):
        self.url = url
        parsed = make_url(url)
        self.is_sqlite = parsed.get_backend_name() == "sqlite"
        if self.is_sqlite:
            if parsed.database:
                Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
            self.engine = create_engine(url, connect_args={"check_same_thread": False,
                                                           "timeout": 30})
            _configure_sqlite(self.engine)
        else:
            if parsed.drivername == "postgresql":
                url = str(parsed.set(drivername="postgresql+psycopg"))
            self.engine = create_engine(url, pool_pre_ping=True, pool_size=5)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        self._readers = sessionmaker(self.engine.execution_options(hdjade_read_only=True),
                                     expire_on_commit=False)

    def create_all(self) -> Database:
        Base.metadata.create_all(self.engine)
        _add_missing_columns(self.engine)
        return self

    @contextlib.contextmanager
    def session(self):
        with self._sessions.begin() as s:
            yield s

    @contextlib.contextmanager
    def read(self):
        """A transaction that only reads: on SQLite a deferred BEGIN, so the API's polling
        never takes the write lock the workers need (WAL readers do not block writers)."""
        with self._readers.begin() as s:
            yield s

    def lock_job(self, s: Session, job_id: str) -> Job | None:
        """Load the job row and hold its lock until the transaction ends (PostgreSQL
        ``FOR UPDATE``; SQLite already holds the database write lock)."""
        q = select(Job).where(Job.id == job_id)
        if not self.is_sqlite:
            q = q.with_for_update()
        return s.scalars(q).first()

    def log(self, s: Session, kind: str, message: str, job_id: str | None = None,
            level: str = "info", source: str = "") -> None:
        s.add(Event(ts=time.time(), job_id=job_id, kind=kind, level=level, source=source,
                    message=message[:4000]))

    def dispose(self) -> None:
        self.engine.dispose()


def _add_missing_columns(engine) -> None:
    """A state database made by an earlier version lacks the nullable columns added since
    (``create_all`` only creates missing tables): add them, their unique indexes and the
    indexes declared since."""
    existing = {t: {c["name"] for c in inspect(engine).get_columns(t)}
                for t in inspect(engine).get_table_names()}
    with engine.begin() as conn:
        for table in Base.metadata.sorted_tables:
            for column in table.columns:
                if table.name not in existing or column.name in existing[table.name]:
                    continue
                kind = column.type.compile(engine.dialect)
                conn.execute(text(f'ALTER TABLE {table.name} ADD COLUMN "{column.name}" {kind}'))
                if column.unique:
                    conn.execute(text(f'CREATE UNIQUE INDEX IF NOT EXISTS '
                                      f'ix_{table.name}_{column.name} ON {table.name} '
                                      f'("{column.name}")'))
            if table.name in existing:
                for index in table.indexes:
                    index.create(conn, checkfirst=True)


def _configure_sqlite(engine) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn, _record):
        dbapi_conn.isolation_level = None  # let "begin" below issue BEGIN IMMEDIATE
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA busy_timeout=30000")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn):
        read_only = conn.get_execution_options().get("hdjade_read_only")
        conn.exec_driver_sql("BEGIN" if read_only else "BEGIN IMMEDIATE")
