"""Request and response models of the HTTP API (they make the OpenAPI schema)."""

from __future__ import annotations

import dataclasses

from pydantic import BaseModel, ConfigDict, Field

from delegate.limits import MAX_FRAMES, image_side_range
from delegate.record import RecordOptions
from delegate.settings import RenderSettings

from .validation import (
    MAX_LIST,
    MAX_PRIORITY,
    MAX_SETTINGS,
    KeyText,
    NameText,
    PathText,
    PrimText,
    ShortText,
    SpecText,
    ValueText,
)

# The renderer's defaults, shown in the schema (unset fields are left to RecordOptions).
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(RecordOptions)
             if f.default is not dataclasses.MISSING}


class JobSubmit(BaseModel):
    """A job: every option of ``hdjade record`` plus scheduling. Paths are resolved on the
    server and must lie inside its input/output roots. Text is bounded and must be valid
    Unicode without control characters; values are then checked by the renderer's rules."""

    model_config = ConfigDict(extra="forbid")

    usd_path: PathText = Field(description="USD file to render (the root layer)")
    output_pattern: PathText = Field(description="e.g. /shots/out/shot.####.exr")
    frames: SpecText | None = Field(None, description="USD frame spec: 1:8, 1:10x2, 1,3,5 "
                                    f"(at most {MAX_FRAMES:,} frames)")
    default_time: bool = False
    camera: PrimText | None = Field(None, description="prim path or name")
    width: int | None = Field(None, description=f"pixels (default {RenderSettings.width}), "
                              f"{image_side_range()}")
    height: int | None = Field(None, description=f"pixels (default: the camera's aspect), "
                               f"{image_side_range()}")
    purposes: list[ShortText] = Field(list(_DEFAULTS["purposes"]), max_length=MAX_LIST)
    complexity: ShortText = _DEFAULTS["complexity"]
    render_settings_prim: PrimText | None = None
    mask: list[PrimText] = Field([], max_length=MAX_LIST)
    session_layer: PathText | None = Field(None, description="layer stacked over the root layer")
    disable_camera_light: bool = False
    aovs: list[ShortText] = Field(list(_DEFAULTS["aovs"]), max_length=MAX_LIST)
    settings: dict[KeyText, ValueText] | list[tuple[KeyText, ValueText]] = Field(
        {}, max_length=MAX_SETTINGS,
        description="render settings as --set key=value: {key: value} or [[key, value]]")
    environment: dict[KeyText, ValueText] | list[tuple[KeyText, ValueText]] = Field(
        {}, max_length=MAX_SETTINGS,
        description="the submitter's HDJADE_SET pairs (below the file and the flags); the "
                    "workers' environment never changes a job's frames")
    name: NameText | None = None
    chunk: int | None = Field(None, ge=1, le=MAX_FRAMES,
                              description="frames per chunk (default: server's)")
    priority: int = Field(0, ge=-MAX_PRIORITY, le=MAX_PRIORITY, description="higher runs first")

    def record_options(self) -> dict:
        """Only the fields the client set: the renderer's RecordOptions keeps its defaults."""
        data = self.model_dump(exclude_unset=True, exclude={"name", "chunk", "priority"})
        for key in ("settings", "environment"):
            if key in data:
                pairs = data[key]
                pairs = dict(pairs.items() if isinstance(pairs, dict) else pairs)  # last wins
                data[key] = sorted(pairs.items())
        data["environment"] = data.get("environment", [])  # never the worker's
        return data


class PriorityChange(BaseModel):
    priority: int = Field(ge=-MAX_PRIORITY, le=MAX_PRIORITY)


class JobCreated(BaseModel):
    """The answer to a submission, and to every retry of it with the same
    Idempotency-Key and body (replayed: 201 and this very body)."""

    id: str
    state: str = Field(description="the state at creation: queued")
    frames_total: int


class JobSummary(BaseModel):
    id: str
    name: str
    state: str
    priority: int
    usd_path: str
    output_pattern: str
    frame_spec: str | None
    chunk_size: int
    frames_total: int
    frames_done: int
    frames_rendering: int
    frames_failed: int
    progress: float
    error: str | None
    created_at: float
    started_at: float | None
    finished_at: float | None


class FrameInfo(BaseModel):
    index: int
    time_code: float | None = Field(description="null: USD's default time")
    path: str
    state: str
    attempts: int
    skipped: bool
    wall_ms: float | None
    worker: str | None
    started_at: float | None
    finished_at: float | None
    warnings: list[str] = Field([], description="the renderer's warnings for this frame "
                                "(a skipped prim, a clamped material value…)")
    tiles_done: int | None = Field(None, description="a frame drawn in tiles: tiles done")
    tiles_total: int | None = None


class JobDetail(JobSummary):
    options: dict
    chunks: dict[str, int]
    frames: list[FrameInfo] = Field([], description="one page: frames_offset, frames_limit")
    frames_offset: int = 0
    frames_limit: int = 0


class WorkerInfo(BaseModel):
    id: str
    host: str
    pid: int
    render_pid: int | None
    state: str
    chunk_id: int | None
    frames_rendered: int
    last_seen: float
    started_at: float


class EventInfo(BaseModel):
    id: int
    ts: float
    job_id: str | None
    kind: str
    level: str
    source: str
    message: str


class StateChange(BaseModel):
    id: str
    state: str


class Health(BaseModel):
    ok: bool
    status: str = Field(description="ok | degraded (low disk space) | stalled (work waits "
                                    "and nothing progressed for stall_s)")
    workers: int
    queue: int = Field(description="hints in the queue (a few per live job, not per frame)")
    waiting_jobs: int = Field(0, description="live jobs with frames waiting for a worker")
    idle_s: float | None = Field(None, description="seconds since the last claim, frame or "
                                 "tile, or since work last arrived")
    data_free_bytes: int = Field(description="free space of the data folder's disk")
    output_free_bytes: int = Field(description="least free space among the output roots")
    min_free_bytes: int = Field(description="below this the service reports degraded")
    detail: str | None = None
