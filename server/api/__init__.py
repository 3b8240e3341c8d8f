"""The course server's JSON API under ``/api/v1``: ``create_app(settings)`` builds it."""

from server.api.app import create_app

__all__ = ["create_app"]
