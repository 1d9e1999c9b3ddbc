"""camera: images from a robot's camera (Player interface 040, ``camera``).

data   CameraData   one image: width, height, pixel format and the pixel bytes
                    (PUSH, at the rate the server is asked for: ``aisd serve --image-hz``;
                    none by default, so a lockstep experiment does not pay for images)

Pixels are row-major from the top-left corner, no padding between rows: ``rgb8`` is three
bytes per pixel (R, G, B), ``mono8`` one. The blobfinder of the same camera stays its own
device (blobfinder.py): it sees every step's image, at the description's resolution.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ais.proto.codec import register
from ais.proto.common import Message, Stamp


PixelFormat = Literal["rgb8", "mono8"]
"""How the image bytes are laid out (Player's PLAYER_CAMERA_FORMAT_RGB888 / MONO8); a plain
string, as a binary message's body holds msgpack-native values only."""

BYTES_PER_PIXEL: dict[str, int] = {"rgb8": 3, "mono8": 1}


@register("camera.data", binary=True)
class CameraData(Message):
    """One camera image (uncompressed)."""

    stamp: Stamp
    width: int = Field(gt=0, le=8192, description="[px] image width")
    height: int = Field(gt=0, le=8192, description="[px] image height")
    format: PixelFormat = Field(description="pixel layout: 'rgb8' (R, G, B bytes) or 'mono8'")
    fov: float = Field(0.0, ge=0, description="[rad] horizontal field of view, 0 when unknown")
    image: bytes = Field(description="row-major pixels from the top-left, width * height * bytes per pixel")

    @model_validator(mode="after")
    def _size(self) -> "CameraData":
        want = self.width * self.height * BYTES_PER_PIXEL[self.format]
        if len(self.image) != want:
            raise ValueError(f"image holds {len(self.image)} bytes; {self.width} x {self.height}"
                             f" {self.format} needs {want}")
        return self
