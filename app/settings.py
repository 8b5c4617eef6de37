"""Service settings, read from ``DISASM_*`` environment variables (pydantic-settings).

Every field carries a description: the README's settings table is generated from them
(``python -c "from app.settings import settings_table; print(settings_table())"``).
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

MB = 1024 * 1024


class Settings(BaseSettings):
    """Configuration of the API and of the workers (both read the same variables)."""

    model_config = SettingsConfigDict(env_prefix="DISASM_", extra="ignore")

    data_dir: Path = Field(
        Path("./disasm-data"),
        description="Directory for the default SQLite database, the file store and the embedded broker.",
    )
    database_url: str | None = Field(
        None,
        description="SQLAlchemy URL of the database, e.g. postgresql+psycopg://user@host/db; "
        "default: SQLite file disasm.db in the data directory.",
    )
    broker_url: str | None = Field(
        None,
        description="Celery broker URL, e.g. redis://localhost:6379/0; default: an embedded "
        "filesystem broker in the data directory (single machine only, see README for its limits).",
    )
    storage_dir: Path | None = Field(
        None, description="Content-addressed store of uploaded CAD files; default: <data_dir>/files."
    )
    queue: str = Field("disasm.plan", description="Broker queue the planning tasks are sent to.")

    # authentication
    api_key: str | None = Field(
        None,
        description="API key of the first tenant; when unset and no tenant exists, one is generated "
        "and logged once at startup.",
    )
    metrics_public: bool = Field(
        False,
        description="Serve /metrics without an API key (it shows every tenant's job counts: for a "
        "scraper on a private network only).",
    )
    auth_disabled: bool = Field(
        False, description="Development mode: no X-API-Key needed, every request acts as tenant 'default'."
    )

    # input limits
    max_upload_bytes: int = Field(200 * MB, gt=0, description="Largest accepted upload (CAD file or ZIP).")
    max_manifest_bytes: int = Field(1 * MB, gt=0, description="Largest accepted manifest JSON.")
    max_parts: int = Field(2000, gt=0, description="Most parts an uploaded assembly may have.")
    max_faces: int = Field(3_000_000, gt=0, description="Most triangles an uploaded assembly may have.")
    import_processes: int = Field(
        1, ge=1, description="Processes the API uses to read uploaded CAD (kept out of its request threads)."
    )
    import_timeout_s: float = Field(
        300.0, gt=0, description="Longest time reading one upload may take; the reader process is then ended."
    )
    import_small_bytes: int = Field(
        8 * MB,
        gt=0,
        description="Uploads up to this size are read in their own process lane, never behind a large one.",
    )
    request_body_timeout_s: float = Field(
        30.0, gt=0, description="A request body that stalls this long (no byte arrives) is answered 408."
    )
    request_header_timeout_s: float = Field(
        10.0,
        gt=0,
        description="`disasm api`: a client whose request headers are not complete after this long is "
        "disconnected (a slow-header client would otherwise hold a connection).",
    )
    max_cell_bytes: int = Field(1 * MB, gt=0, description="Largest accepted cell configuration body.")

    # the cost of one job: caps on every option that scales work (checked when a job is posted;
    # a job above a cap is refused with 422 naming the option and the setting)
    max_population: int = Field(500, ge=4, description="Largest sequence / task GA population a job may ask.")
    max_generations: int = Field(2000, ge=0, description="Most sequence / task GA generations a job may ask.")
    max_time_budget_s: float = Field(
        900.0, gt=0, description="Largest sequence / task time budget (s) a job may ask."
    )
    max_rrt_time_s: float = Field(
        5.0, gt=0, description="Largest RRT-Connect budget per query (s) a job may ask."
    )
    max_grasp_candidates: int = Field(100, ge=1, description="Most grasp candidates per step a job may ask.")
    max_schedule_time_s: float = Field(
        120.0, gt=0, description="Largest CP-SAT time (s), both passes together, a job may ask."
    )
    max_feedback_rounds: int = Field(
        5, ge=0, description="Most motion -> sequence feedback rounds a job may ask."
    )
    max_open_jobs_per_tenant: int = Field(
        20, ge=1, description="Queued plus running jobs one tenant may have; more are refused with 429."
    )

    # jobs
    job_soft_time_limit_s: float = Field(
        1800.0, gt=0, description="Soft time limit of one planning job; the job ends failed."
    )
    job_hard_time_limit_s: float = Field(
        1900.0, gt=0, description="Hard time limit: the worker process running the job is killed."
    )
    job_max_attempts: int = Field(
        3, ge=1, description="Runs of one job (worker deaths included) before it is marked failed."
    )
    heartbeat_interval_s: float = Field(2.0, gt=0, description="How often a running job's heartbeat is set.")
    heartbeat_stale_s: float = Field(
        20.0, gt=0, description="A running job whose heartbeat is older than this is taken over."
    )
    requeue_queued_after_s: float = Field(
        120.0,
        gt=0,
        description="A job still queued this long after it was last sent to the broker is sent again "
        "(covers a broker that lost its messages, e.g. a Redis restart).",
    )
    reconcile_interval_s: float = Field(
        5.0, gt=0, description="Period of the reconciler (in every worker and in the `disasm serve` process)."
    )
    cancel_poll_s: float = Field(0.5, gt=0, description="How often a running job re-reads its cancel flag.")
    progress_write_s: float = Field(
        0.5, gt=0, description="Least interval between two progress writes of one job (level changes always)."
    )
    worker_concurrency: int | None = Field(
        None, ge=1, description="Planning processes per worker; default: the number of CPU cores."
    )
    plan_processes: int = Field(
        1,
        ge=1,
        description="Processes one job forks for its independent questions (the structure level's "
        "contact pairs): the plan is the same for any value. 1 by default, since the worker already "
        "plans one job per core; more makes a single job finish sooner on an otherwise idle worker.",
    )

    worker_nice: int = Field(
        10,
        ge=0,
        le=19,
        description="Niceness of the planning processes: planning is batch work and must not starve "
        "the API's latency when both share a machine (0 keeps the normal priority).",
    )

    # worker liveness (/readyz) and supervision (disasm serve)
    worker_heartbeat_interval_s: float = Field(
        5.0,
        gt=0,
        description="How often every worker records that it is alive (table worker_heartbeats); "
        "/readyz reads it.",
    )
    worker_stale_s: float = Field(
        30.0,
        gt=0,
        description="/readyz answers 503 when no worker has recorded itself alive for this long "
        "(under `disasm serve`: also at once when its worker process is not running).",
    )
    readyz_require_worker: bool = Field(
        True,
        description="/readyz fails (503) when no planning worker is alive; false keeps API replicas "
        "ready while every worker is down (jobs then wait queued).",
    )
    worker_restart_initial_s: float = Field(
        1.0, gt=0, description="`disasm serve`: delay before restarting a dead worker; doubles per death."
    )
    worker_restart_max_s: float = Field(
        30.0, gt=0, description="`disasm serve`: longest delay between two restarts of its worker."
    )
    worker_restart_reset_s: float = Field(
        60.0,
        gt=0,
        description="`disasm serve`: a worker that ran this long before dying is restarted after the "
        "initial delay again.",
    )

    # service
    page_size_max: int = Field(200, ge=1, description="Largest page of GET /v1/jobs.")
    api_processes: int = Field(
        1,
        ge=1,
        description="`disasm api`: server processes answering requests. Above 1, each /metrics scrape "
        "shows the request counters of the one process that answered it.",
    )
    log_level: str = Field("INFO", description="Log level of the API and the workers.")
    access_log: bool = Field(
        False,
        description="`disasm api` / `disasm serve`: one log line per HTTP request (the server's access "
        "log). Off: an MES "
        "polling a few hundred jobs writes hundreds of lines a second, and /metrics counts requests "
        "by route and status.",
    )

    # webhooks (issue 14)
    webhook_allowed_hosts: str = Field(
        "",
        description="Hosts webhook URLs may name, comma-separated: names, `*.example.com` wildcards, "
        "IP addresses or CIDR ranges (`10.1.0.0/16`). Empty: any host except loopback, private, "
        "link-local and unspecified IP literals and `localhost` (list such hosts here to allow them).",
    )
    webhook_retry_schedule_s: str = Field(
        "5,300,1800,7200,18000,36000,36000",
        description="Delays (s, comma-separated) before each retry of a failed webhook delivery: the "
        "default retries 7 times over 27.6 h (5 s, 5 min, 30 min, 2 h, 5 h, 10 h, 10 h) after the first "
        "attempt; then the delivery is failed (redeliver it by hand).",
    )
    webhook_timeout_s: float = Field(
        10.0, gt=0, description="Time (s) one webhook POST may take; longer counts as a failed attempt."
    )
    webhook_disable_after: int = Field(
        5,
        ge=1,
        description="A webhook subscription is disabled (with the reason) after this many deliveries in "
        "a row failed every attempt; any successful attempt resets the count.",
    )
    webhook_send_interval_s: float = Field(
        0.25,
        gt=0,
        description="How often each worker's webhook sender looks for due deliveries (s): the "
        "delivery delay's floor (one indexed query per pass).",
    )
    webhook_lease_s: float = Field(
        60.0,
        gt=0,
        description="A delivery a sender took is re-sent by another after this long when its sender "
        "died before recording the attempt (at-least-once; receivers dedupe by webhook-id).",
    )
    webhook_sender_threads: int = Field(
        4, ge=1, description="Subscriptions one sender posts to at once (each one's deliveries in order)."
    )
    webhook_max_subscriptions: int = Field(
        20, ge=1, description="Most webhook subscriptions one tenant may have."
    )

    @model_validator(mode="after")
    def _limits_order(self) -> Settings:
        if self.job_hard_time_limit_s <= self.job_soft_time_limit_s:
            raise ValueError("job_hard_time_limit_s must be larger than job_soft_time_limit_s")
        _ = self.webhook_retry_delays  # refuse a malformed schedule at start
        return self

    @property
    def webhook_retry_delays(self) -> tuple[float, ...]:
        """``webhook_retry_schedule_s`` as seconds (ValueError naming the setting when malformed)."""
        try:
            delays = tuple(float(x) for x in self.webhook_retry_schedule_s.split(",") if x.strip())
        except ValueError:
            raise ValueError("webhook_retry_schedule_s must be comma-separated seconds") from None
        if any(not (d >= 0 and d < 10**7) for d in delays):
            raise ValueError("webhook_retry_schedule_s: every delay must be between 0 and 1e7 s")
        return delays

    # -- derived values ----------------------------------------------------------------
    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'disasm.db').resolve()}"

    @property
    def resolved_storage_dir(self) -> Path:
        return (self.storage_dir or self.data_dir / "files").resolve()

    @property
    def embedded_broker(self) -> bool:
        return not self.broker_url

    @property
    def resolved_broker_url(self) -> str:
        return self.broker_url or "filesystem://"

    @property
    def broker_transport_options(self) -> dict[str, object]:
        """Transport options; the visibility timeout stays above the hard time limit."""
        if self.embedded_broker:
            folder = (self.data_dir / "broker").resolve()
            return {
                "data_folder_in": str(folder / "out"),
                "data_folder_out": str(folder / "out"),
                "processed_folder": str(folder / "processed"),
                # kombu otherwise puts its broadcast (pidbox) exchanges in ./control
                "control_folder": str(folder / "control"),
                "store_processed": False,
            }
        return {"visibility_timeout": int(self.job_hard_time_limit_s * 1.5) + 60}

    def ensure_dirs(self) -> None:
        """Create the data, store and (embedded) broker directories."""
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self.resolved_storage_dir.mkdir(parents=True, exist_ok=True)
        if self.embedded_broker:
            for key in ("data_folder_in", "processed_folder", "control_folder"):
                Path(str(self.broker_transport_options[key])).mkdir(parents=True, exist_ok=True)


def settings_table() -> str:
    """Markdown table of every setting: variable, default, description (for the README)."""
    rows = ["| variable | default | description |", "|---|---|---|"]
    for name, info in Settings.model_fields.items():
        default = info.default
        rows.append(f"| `DISASM_{name.upper()}` | `{default}` | {info.description} |")
    return "\n".join(rows)
