"""The course server's storage: SQLAlchemy models (``models``), engines and sessions
(``engine``), Alembic migrations (``migrate``, scripts in ``migrations/``)."""
