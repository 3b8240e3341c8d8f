"""Helpers of the browser tests: waiting for the client, reading pixels, projecting drones."""

from __future__ import annotations

import io
import time

import numpy as np
import viser
from PIL import Image

#: Where the scene is not covered by the control panel (right) or the software-WebGL notice
#: (top left) or the axes gizmo (bottom left) in the 1000x700 test viewport: x0, y0, x1, y1.
SCENE_REGION = (0, 160, 640, 640)


def pause(page, seconds: float) -> None:  # noqa: ANN001 - a Playwright page or None
    """Wait; through Playwright when a page is given, so its event handlers (routes, console)
    run meanwhile (the sync API dispatches events only inside its own calls)."""
    if page is None:
        time.sleep(seconds)
    else:
        page.wait_for_timeout(seconds * 1000.0)


def wait_for(predicate, timeout_s: float = 20.0, what: str = "condition", page=None):  # noqa: ANN001
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()  # not ready: None or False
        if value is not None and value is not False and value is not np.False_:
            return value
        pause(page, 0.1)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def connected_client(server: viser.ViserServer) -> viser.ClientHandle:
    """The first browser client once it has reported its camera."""
    return wait_for(lambda: next(iter(server.get_clients().values()), None),
                    what="the browser to connect")


def screenshot(page) -> np.ndarray:  # noqa: ANN001 - a Playwright page
    """The viewport as an (H, W, 3) uint8 array."""
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


def wait_until_still(page, what: str = "the picture to settle") -> np.ndarray:  # noqa: ANN001
    """The scene region (SCENE_REGION) once two screenshots in a row are identical: the
    camera logged where it should be is not yet proof that the frame on screen was drawn
    from there (a preset's camera glides to it)."""
    last: list[np.ndarray] = []

    def still() -> np.ndarray | None:
        now = in_region(screenshot(page))
        same = bool(last) and np.array_equal(now, last[0])
        last[:] = [now]
        return now if same else None
    return wait_for(still, what=what, page=page)


def in_region(mask: np.ndarray, region: tuple[int, int, int, int] = SCENE_REGION) -> np.ndarray:
    x0, y0, x1, y1 = region
    out = np.zeros_like(mask)
    out[y0:y1, x0:x1] = mask[y0:y1, x0:x1]
    return out


def green(img: np.ndarray) -> np.ndarray:
    """Pixels of a green LED core (the test shows use pure green)."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (g > 150) & (r < 110) & (b < 110)


def lit(img: np.ndarray) -> np.ndarray:
    """Bright pixels (an LED core of any colour, or a white label)."""
    return img.max(axis=2) > 150


def hotspot_red(img: np.ndarray) -> np.ndarray:
    """Pixels in the colour of a pair closer than d_safe (line and tinted glow)."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (r > 120) & (g < 90) & (b < 90) & (r - g > 80)


def project(camera: viser.CameraHandle, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (M, 2) of world points seen by a client's camera (OpenCV camera frame:
    x right, y down, z forward; square pixels; vertical field of view ``camera.fov``)."""
    w, x, y, z = camera.wxyz
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    cam = (np.asarray(points, np.float64) - camera.position) @ rot  # R^T (p - t), row-wise
    f = (camera.image_height / 2.0) / np.tan(camera.fov / 2.0)
    u = f * cam[:, 0] / cam[:, 2] + camera.image_width / 2.0
    v = f * cam[:, 1] / cam[:, 2] + camera.image_height / 2.0
    return np.stack([u, v], axis=1)


def near(mask: np.ndarray, uv: np.ndarray, radius_px: int = 4) -> np.ndarray:
    """For each pixel position, whether ``mask`` has a hit within ``radius_px``."""
    h, w = mask.shape
    hits = []
    for u, v in np.round(uv).astype(int):
        y0, y1, x0, x1 = max(v - radius_px, 0), min(v + radius_px + 1, h), \
            max(u - radius_px, 0), min(u + radius_px + 1, w)
        hits.append(bool(mask[y0:y1, x0:x1].any()) if y0 < y1 and x0 < x1 else False)
    return np.array(hits)
