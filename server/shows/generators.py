"""The studio's generator parameters: one pydantic model per planner generator (``kind``),
each building its :class:`planner.formations.Formation` with the planner's own function.

Units: metres (``spacing_m``, ``size_m``, ``center_m`` with z up), colours 0..255. The size is
the kind's one size (``SIZE_OF``: pitch, length, radius, height, width or longest side); left
out, the planner makes the shape just large enough. Every model refuses unknown fields and
out-of-range values (the API answers 422 naming the field); what only the generator can tell
(text without glyphs, an image without ink, a formation below ground) is a :class:`ParamError`
naming the field too. A formation that cannot keep ``spacing_m`` is not an error here: it is
the planner's ``SpacingError``, which :mod:`server.shows.preview` turns into per-drone problems.
"""

from __future__ import annotations

import abc
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from planner import formations as fm
from planner.formations import Formation

#: Most drones the studio makes in one formation (a preview answers within about a second).
MAX_DRONES = 2000
Channel = Annotated[int, Field(ge=0, le=255)]
RGB = tuple[Channel, Channel, Channel]
Metres = Annotated[float, Field(ge=-10_000, le=10_000, allow_inf_nan=False)]
Vec3 = tuple[Metres, Metres, Metres]
Plane = Literal["vertical", "horizontal"]
Fill = Literal["inside", "outline"]
#: Which keyword of the planner generator ``size_m`` is.
SIZE_OF = {"grid": "pitch_m", "grid3d": "pitch_m", "line": "length_m", "ring": "radius_m",
           "polygon": "radius_m", "star": "radius_m", "heart": "height_m",
           "sphere": "radius_m", "helix": "radius_m", "text": "height_m", "image": "width_m",
           "mesh": "size_m"}
#: Kinds made from an uploaded file, and the upload kind each takes.
UPLOADED = {"image": "image", "mesh": "mesh", "csv": "csv"}
WHITE = (255, 255, 255)
#: A line of text with something visible on it and no control characters.
ONE_LINE = r"^[^\x00-\x1f\x7f]*\S[^\x00-\x1f\x7f]*$"


class ParamError(ValueError):
    """A parameter the generator refused: ``field`` is its name in the request body."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Solid(_In):
    """Every drone one colour."""

    mode: Literal["solid"] = "solid"
    color: RGB = WHITE


class Gradient(_In):
    """From ``start`` at the lowest coordinate along ``axis`` to ``end`` at the highest."""

    mode: Literal["gradient"]
    axis: Literal["x", "y", "z"] = "z"
    start: RGB = (0, 90, 255)
    end: RGB = (255, 40, 90)


class FromSource(_In):
    """The uploaded file's colours: the picture's pixels (image), the r,g,b columns (csv)."""

    mode: Literal["source"]


Coloring = Annotated[Solid | Gradient | FromSource, Field(discriminator="mode")]


class Generator(_In, abc.ABC):
    kind: str
    drones: int = Field(ge=1, le=MAX_DRONES, description="number of drones")
    spacing_m: float = Field(2.0, ge=0.2, le=50, description="minimum distance between drones")
    size_m: float | None = Field(None, gt=0, le=2000, description="the kind's size (SIZE_OF); "
                                 "none: just large enough")
    center_m: Vec3 = (0.0, 0.0, 30.0)
    coloring: Coloring = Solid()
    name: str | None = Field(None, min_length=1, max_length=200)

    @field_validator("coloring")
    @classmethod
    def _source_colours(cls, coloring: Solid | Gradient | FromSource,
                        info: ValidationInfo) -> Solid | Gradient | FromSource:
        if isinstance(coloring, FromSource) and info.data.get("kind") not in ("image", "csv"):
            raise ValueError("'source' colours are for image and csv formations (their file's "
                             "colours); use 'solid' or 'gradient'")
        return coloring

    @abc.abstractmethod
    def made(self, source: Path | None) -> Formation:
        """The planner generator's formation (its own colours)."""

    def common(self) -> dict[str, Any]:
        """Keywords every planner generator takes: size, centre, name."""
        size = {} if self.size_m is None else {SIZE_OF[self.kind]: self.size_m}
        return {**size, "center_m": self.center_m, **({"name": self.name} if self.name else {})}

    def build(self, source: Path | None = None) -> Formation:
        """The formation, coloured; ``source`` is the uploaded file of image/mesh/csv.
        Raises the planner's SpacingError, or ParamError naming a field."""
        try:
            f = self.made(source)
        except (fm.SpacingError, ParamError):
            raise
        except (ValueError, OSError) as exc:
            message = str(exc) if source is None else str(exc).replace(str(source),
                                                                        "the uploaded file")
            raise ParamError(self.blame, message) from None
        if isinstance(self.coloring, Solid):
            f = fm.solid(f, self.coloring.color)
        elif isinstance(self.coloring, Gradient):
            f = fm.gradient(f, self.coloring.axis, self.coloring.start, self.coloring.end)
        low = float(f.points[:, 2].min())
        if low < 0:
            raise ParamError("center_m", f"the formation reaches {-low:.1f} m below ground; raise "
                             f"center_m (the formation is {np.ptp(f.points[:, 2]):.1f} m tall)")
        return f

    @property
    def blame(self) -> str:
        """The field a generator's own ValueError is about."""
        return "upload" if self.kind in UPLOADED else "drones"


class _Flat(Generator):
    plane: Plane = "vertical"


class Grid(_Flat):
    kind: Literal["grid"]
    plane: Plane = "horizontal"
    columns: int | None = Field(None, ge=1, le=MAX_DRONES)

    def made(self, source: Path | None) -> Formation:
        return fm.grid(self.drones, self.spacing_m, columns=self.columns, plane=self.plane,
                       **self.common())


class Grid3d(Generator):
    kind: Literal["grid3d"]
    columns: int | None = Field(None, ge=1, le=MAX_DRONES)
    rows: int | None = Field(None, ge=1, le=MAX_DRONES)

    def made(self, source: Path | None) -> Formation:
        return fm.grid3d(self.drones, self.spacing_m, columns=self.columns, rows=self.rows,
                         **self.common())


class Line(_Flat):
    kind: Literal["line"]

    def made(self, source: Path | None) -> Formation:
        return fm.line(self.drones, self.spacing_m, plane=self.plane, **self.common())


class Ring(_Flat):
    kind: Literal["ring"]

    def made(self, source: Path | None) -> Formation:
        return fm.ring(self.drones, self.spacing_m, plane=self.plane, **self.common())


class Polygon(_Flat):
    kind: Literal["polygon"]
    sides: int = Field(5, ge=3, le=64)

    def made(self, source: Path | None) -> Formation:
        return fm.polygon(self.drones, self.spacing_m, sides=self.sides, plane=self.plane,
                          **self.common())


class Star(_Flat):
    kind: Literal["star"]
    arms: int = Field(5, ge=3, le=32)
    inner_ratio: float = Field(0.45, ge=0.05, le=0.95)

    def made(self, source: Path | None) -> Formation:
        return fm.star(self.drones, self.spacing_m, arms=self.arms, inner_ratio=self.inner_ratio,
                       plane=self.plane, **self.common())


class Heart(_Flat):
    kind: Literal["heart"]

    def made(self, source: Path | None) -> Formation:
        return fm.heart(self.drones, self.spacing_m, plane=self.plane, **self.common())


class Sphere(Generator):
    kind: Literal["sphere"]

    def made(self, source: Path | None) -> Formation:
        return fm.sphere(self.drones, self.spacing_m, **self.common())


class Helix(Generator):
    kind: Literal["helix"]
    turns: float = Field(3.0, gt=0, le=50)
    height_m: float | None = Field(None, gt=0, le=2000, description="with size_m (the radius)")

    @field_validator("height_m")
    @classmethod
    def _height_needs_radius(cls, height_m: float | None, info: ValidationInfo) -> float | None:
        if height_m is not None and info.data.get("size_m") is None:
            raise ValueError("a height needs the radius (size_m) too")
        return height_m

    def made(self, source: Path | None) -> Formation:
        return fm.helix(self.drones, self.spacing_m, turns=self.turns, height_m=self.height_m,
                        **self.common())


class Text(_Flat):
    kind: Literal["text"]
    text: str = Field(min_length=1, max_length=40, pattern=ONE_LINE,
                      description="one line, at least one visible character")
    fill: Fill = "inside"

    @property
    def blame(self) -> str:
        return "text"

    def made(self, source: Path | None) -> Formation:
        return fm.text(self.text, self.drones, self.spacing_m, fill=self.fill, plane=self.plane,
                       **self.common())


UploadId = Annotated[str, Field(pattern=r"^[0-9a-f]{64}\.[a-z0-9]{2,4}$",
                                description="the id POST /formations/uploads answered")]


class Image(_Flat):
    kind: Literal["image"]
    upload: UploadId
    mode: Literal["auto", "dark"] = "auto"
    threshold: float | None = Field(None, ge=0, le=255)
    fill: Fill = "inside"
    coloring: Coloring = FromSource(mode="source")

    def made(self, source: Path | None) -> Formation:
        return fm.image(source, self.drones, self.spacing_m, mode=self.mode,
                        threshold=self.threshold, fill=self.fill, plane=self.plane,
                        use_image_colors=isinstance(self.coloring, FromSource), **self.common())


class Mesh(Generator):
    kind: Literal["mesh"]
    upload: UploadId

    def made(self, source: Path | None) -> Formation:
        return fm.mesh(source, self.drones, self.spacing_m, **self.common())


class Csv(Generator):
    kind: Literal["csv"]
    upload: UploadId
    drones: int | None = Field(None, ge=1, le=MAX_DRONES, description="none: every row")
    center_m: Vec3 | None = Field(None, description="none: where the file puts the points")
    coloring: Coloring = FromSource(mode="source")

    def made(self, source: Path | None) -> Formation:
        f = fm.from_csv(source, self.spacing_m, self.drones, name=self.name)
        if self.drones is None and len(f) > MAX_DRONES:
            raise ParamError("drones", f"the file holds {len(f)} points; pick at most "
                             f"{MAX_DRONES} of them with drones")
        return f if self.center_m is None else fm.center_at(f, self.center_m)


GeneratorParams = Annotated[
    Grid | Grid3d | Line | Ring | Polygon | Star | Heart | Sphere | Helix | Text | Image | Mesh
    | Csv, Field(discriminator="kind")]
#: Every kind the studio offers, in the order it lists them.
KINDS = ("grid", "grid3d", "line", "ring", "polygon", "star", "heart", "sphere", "helix",
         "text", "image", "mesh", "csv")
