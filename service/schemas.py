"""Request and response models of the HTTP API (they make the OpenAPI schema)."""

from __future__ import annotations

import dataclasses

from pydantic import BaseModel, ConfigDict, Field

from delegate.record import RecordOptions

# The renderer's defaults, shown in the schema (unset fields are left to RecordOptions).
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(RecordOptions)
             if f.default is not dataclasses.MISSING}


class JobSubmit(BaseModel):
    """A job: every option of ``hdjade record`` plus scheduling. Paths are resolved on the
    server and must lie inside its input/output roots."""

    model_config = ConfigDict(extra="forbid")

    usd_path: str = Field(description="USD file to render (the root layer)")
    output_pattern: str = Field(description="e.g. /shots/out/shot.####.exr")
    frames: str | None = Field(None, description="USD frame spec: 1:8, 1:10x2, 1,3,5")
    default_time: bool = False
    camera: str | None = None
    width: int = _DEFAULTS["width"]
    height: int | None = None
    purposes: list[str] = list(_DEFAULTS["purposes"])
    complexity: str = _DEFAULTS["complexity"]
    render_settings_prim: str | None = None
    mask: list[str] = []
    session_layer: str | None = Field(None, description="layer stacked over the root layer")
    disable_camera_light: bool = False
    aovs: list[str] = list(_DEFAULTS["aovs"])
    settings: dict[str, str] | list[tuple[str, str]] = Field(
        {}, description="render settings as --set key=value: {key: value} or [[key, value]]")
    name: str | None = None
    chunk: int | None = Field(None, description="frames per chunk (default: server's)")
    priority: int = Field(0, description="higher runs first; -1000..1000")

    def record_options(self) -> dict:
        """Only the fields the client set: the renderer's RecordOptions keeps its defaults."""
        data = self.model_dump(exclude_unset=True, exclude={"name", "chunk", "priority"})
        if "settings" in data:
            pairs = data["settings"]
            pairs = dict(pairs.items() if isinstance(pairs, dict) else pairs)  # last one wins
            data["settings"] = sorted(pairs.items())
        return data


class PriorityChange(BaseModel):
    priority: int


class JobCreated(BaseModel):
    id: str
    state: str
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


class JobDetail(JobSummary):
    options: dict
    chunks: dict[str, int]
    frames: list[FrameInfo] = []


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
    workers: int
    queue: int
