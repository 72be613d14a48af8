"""Reading the renders Blender writes (uncompressed 24/32-bit BMP) without bpy."""
import struct

import numpy as np

from .errors import FaceKeepError


def read_bmp(path):
    """An uncompressed BMP as (H, W, 3) uint8 RGB, top row first."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:2] != b"BM" or len(data) < 54:
        raise FaceKeepError(f"{path} is not a BMP file")
    offset, = struct.unpack_from("<I", data, 10)
    width, height, _, bpp, compression = struct.unpack_from("<iiHHI", data, 18)
    if bpp not in (24, 32) or compression not in (0, 3):
        raise FaceKeepError(f"{path}: only uncompressed 24/32-bit BMP files are read (got {bpp} bit, "
                            f"compression {compression})")
    channels = bpp // 8
    stride = (width * channels + 3) & ~3
    rows = abs(height)
    raw = np.frombuffer(data, np.uint8, stride * rows, offset).reshape(rows, stride)[:, : width * channels]
    img = raw.reshape(rows, width, channels)[:, :, 2::-1]  # BGR(A) -> RGB
    if height > 0:  # stored bottom-up
        img = img[::-1]
    return np.ascontiguousarray(img)
