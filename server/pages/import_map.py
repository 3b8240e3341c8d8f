"""Letting a page's import map through the Content-Security-Policy of
:data:`server.pages.templating.SECURITY_HEADERS` (``default-src 'self'``: no inline script).

Browsers read an import map only inline (``<script type="importmap">``), and the 3D views'
modules import three.js by its bare name through one (``web/templates/studio/_three.html``).
:func:`allow_import_map` adds the SHA-256 of exactly that map's text to ``script-src`` of the
response: that one script runs, any other inline script (injected markup) still does not.
"""

from __future__ import annotations

import base64
import hashlib
import re

from fastapi.responses import HTMLResponse

CSP = "Content-Security-Policy"
_MAP = re.compile(r'<script type="importmap">(.*?)</script>', re.DOTALL)


def allow_import_map(response: HTMLResponse) -> HTMLResponse:
    """``response`` with its import map (if any) allowed by hash in ``script-src``."""
    found = _MAP.search(response.body.decode())
    policy = response.headers.get(CSP)
    if found is None or policy is None:
        return response
    digest = base64.b64encode(hashlib.sha256(found.group(1).encode()).digest()).decode()
    response.headers[CSP] = f"{policy}; script-src 'self' 'sha256-{digest}'"
    return response
