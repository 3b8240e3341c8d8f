"""The page routers, one per page group (see docs/pages.md)."""
