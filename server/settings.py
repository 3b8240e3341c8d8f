"""The course server's settings: every one defaulted, each overridable by a ``SHOWLAB_*``
environment variable (``SHOWLAB_DATA_DIR``, ``SHOWLAB_DATABASE_URL``, ``SHOWLAB_DEMO``, ...).

With no configuration at all the server keeps everything in ``./showlab-data``: the SQLite
database ``showlab.db``, the secret key ``secret_key`` (generated on first use, mode 0600) and,
later, recordings, reports and logs as files beside them.
"""

from __future__ import annotations

import os
import secrets
from functools import cached_property
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from server.errors import ConfigError

#: Name of the SQLite file in the data folder (the embedded default database).
SQLITE_FILE = "showlab.db"
#: The repository's assignment folders (the default of ``assignments_dir``).
REPO_ASSIGNMENTS = Path(__file__).resolve().parents[1] / "assignments"
#: Name of the secret key file in the data folder.
SECRET_KEY_FILE = "secret_key"


class Settings(BaseSettings):
    """Server settings. Durations are in seconds unless the name says otherwise; sizes in bytes."""

    model_config = SettingsConfigDict(env_prefix="SHOWLAB_", extra="ignore")

    data_dir: Path = Path("showlab-data")
    #: SQLAlchemy URL; empty means the SQLite file in ``data_dir``. PostgreSQL:
    #: ``postgresql+psycopg://user:password@host/dbname``.
    database_url: str = ""
    #: Key for the CSRF tokens' HMAC. Empty: read from (or generated once into) the data folder.
    secret_key: str = ""
    #: Create demo logins and a demo course on first start. ``None``: only for the embedded
    #: SQLite default, never for an external database unless asked with ``SHOWLAB_DEMO=1``.
    demo: bool | None = None

    # --- sessions and cookies
    session_cookie: str = "showlab_session"
    csrf_cookie: str = "showlab_csrf"
    csrf_header: str = "X-CSRF-Token"
    #: ``auto``: the cookies are Secure when the request came over https (directly or as
    #: reported by a trusted proxy's X-Forwarded-Proto); ``always`` / ``never`` force it.
    cookie_secure: Literal["auto", "always", "never"] = "auto"
    session_lifetime_s: int = Field(default=12 * 3600, gt=0)

    # --- API tokens
    #: Lifetime of a new token when the request names none (at most
    #: ``server.accounts.tokens.MAX_LIFETIME_DAYS``).
    token_default_lifetime_days: int = Field(default=90, gt=0, le=366)

    # --- login rate limits: failed attempts within the window, per account and per address
    login_window_s: int = Field(default=15 * 60, gt=0)
    login_max_failures_per_account: int = Field(default=5, gt=0)
    login_max_failures_per_address: int = Field(default=20, gt=0)

    # --- password hashing (argon2id; the defaults are argon2-cffi's RFC 9106 low-memory profile)
    argon2_time_cost: int = Field(default=3, gt=0)
    argon2_memory_kib: int = Field(default=64 * 1024, ge=8)
    argon2_parallelism: int = Field(default=4, gt=0)

    # --- request limits
    max_request_bytes: int = Field(default=4 * 1024 * 1024, gt=0)
    max_formation_points: int = Field(default=10_000, gt=0)
    page_size_default: int = Field(default=50, gt=0)
    page_size_max: int = Field(default=200, gt=0)

    # --- assignments and grading
    #: Folder of ``<slug>/assignment.yaml`` folders, loaded at start (a bad one is logged and
    #: skipped).
    assignments_dir: Path = REPO_ASSIGNMENTS
    #: Grading worker threads of ``showlab serve`` (0: none; runs stay queued).
    workers: int = Field(default=2, ge=0, le=64)
    #: Largest submitted script, bytes (UTF-8).
    max_script_bytes: int = Field(default=256 * 1024, gt=0)
    #: How often an idle worker looks for a queued run, s.
    worker_poll_s: float = Field(default=0.5, gt=0)
    #: Who carries "grade run N" to the workers: ``embedded`` (the server's own threads
    #: take runs from the ``runs`` table; SQLite or PostgreSQL) or ``procrastinate`` (a
    #: PostgreSQL job queue that ``showlab worker`` processes on any machine take from;
    #: PostgreSQL only). See docs/workers.md.
    queue: Literal["embedded", "procrastinate"] = "embedded"
    #: procrastinate queue: how often a worker proves it is alive, s.
    worker_heartbeat_s: float = Field(default=10.0, gt=0)
    #: procrastinate queue: a worker silent this long is dead, and its run is retried once
    #: (then failed), s. Must exceed ``worker_heartbeat_s``.
    worker_stalled_s: float = Field(default=30.0, gt=0)

    # --- live sessions (WS /api/v1/sessions): limits per user and per server
    #: Live sessions at once on the server, and per user.
    live_max_sessions: int = Field(default=32, ge=1)
    live_max_sessions_per_user: int = Field(default=2, ge=1)
    #: Drones in live sessions at once on the server, and per user (over their sessions).
    live_max_drones: int = Field(default=2000, ge=1)
    live_max_drones_per_user: int = Field(default=500, ge=1)
    #: Longest show time limit a live session may have, s of show time.
    live_max_show_s: float = Field(default=600.0, gt=0)
    #: Messages per second a user may send over all their live sessions (bursts of 1 s).
    live_max_messages_per_s: float = Field(default=2000.0, gt=0)
    #: A live session whose script sends nothing for this long (wall s) is ended.
    live_idle_timeout_s: float = Field(default=120.0, gt=0)
    #: Ended sessions kept in the list (with their kept recordings), newest first.
    live_recent_sessions: int = Field(default=200, ge=0)
    #: The interpreter's thread switch interval once live sessions run, s (Python's default
    #: is 0.005): every session steps in a thread of this process, and a message waits for
    #: the interpreter lock behind each stepping session for up to one interval.
    live_switch_interval_s: float = Field(default=0.0005, gt=0, le=0.1)

    # --- `showlab serve`
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)

    @model_validator(mode="after")
    def _heartbeat_before_stalled(self) -> Settings:
        if self.worker_stalled_s <= self.worker_heartbeat_s:
            raise ValueError(f"SHOWLAB_WORKER_STALLED_S ({self.worker_stalled_s}) must be more "
                             f"than SHOWLAB_WORKER_HEARTBEAT_S ({self.worker_heartbeat_s}), or "
                             "every busy worker would look dead")
        return self

    @property
    def database(self) -> str:
        """The SQLAlchemy URL actually used (the SQLite file in the data folder by default)."""
        return self.database_url or f"sqlite:///{(self.data_dir / SQLITE_FILE).resolve()}"

    @property
    def is_embedded(self) -> bool:
        """True for the zero-configuration default: the SQLite file in the data folder."""
        return not self.database_url

    @property
    def demo_enabled(self) -> bool:
        """Whether first start seeds demo data (see :attr:`demo`)."""
        return self.is_embedded if self.demo is None else self.demo

    @cached_property
    def secret(self) -> bytes:
        """The secret key: ``SHOWLAB_SECRET_KEY``, or the data folder's key (created once)."""
        if self.secret_key:
            if len(self.secret_key) < 32:
                raise ConfigError("SHOWLAB_SECRET_KEY must have at least 32 characters "
                                  "(e.g. python -c 'import secrets; print(secrets.token_hex(32))')")
            return self.secret_key.encode()
        return load_or_create_secret(self.data_dir / SECRET_KEY_FILE)

    def ensure_data_dir(self) -> Path:
        """Create the data folder (owner-only) if needed and return it."""
        self.data_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
        return self.data_dir


def load_or_create_secret(path: Path) -> bytes:
    """Read the key at ``path``; create a new random 256-bit one (mode 0600) if there is none.

    The new key is written to a private temporary file and hard-linked into place, which fails
    if another process got there first: then that process's key is read, so concurrent first
    starts agree on one key and no reader ever sees a half-written file.
    """
    if not path.exists():
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{secrets.token_hex(8)}.partial")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            with os.fdopen(fd, "w") as f:
                f.write(secrets.token_hex(32) + "\n")
            try:
                os.link(tmp, path)
            except FileExistsError:
                pass
        finally:
            tmp.unlink(missing_ok=True)
    key_text = path.read_text().strip()
    if len(key_text) < 32:
        raise ValueError(f"{path}: the secret key is too short (delete the file to make a new one)")
    return key_text.encode()
