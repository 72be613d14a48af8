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


def encode_png(img):
    """(H, W, 3) or (H, W) uint8 -> PNG bytes (no filter, zlib level 6)."""
    import zlib
    img = np.ascontiguousarray(img, np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    h, w = img.shape[:2]
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def gray(img):
    img = np.asarray(img, np.float64)
    return img if img.ndim == 2 else img[:, :, :3] @ np.array([0.299, 0.587, 0.114])


def ssim(a, b):
    """Mean structural similarity (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5,
    K1 = 0.01, K2 = 0.03, L = 255) of two gray or RGB images of one size."""
    a, b = gray(a), gray(b)
    if a.shape != b.shape or min(a.shape) < 11:
        raise FaceKeepError(f"ssim needs two images of one size >= 11 px, got {a.shape} and {b.shape}")
    x = np.arange(11) - 5
    g = np.exp(-x * x / (2 * 1.5 ** 2))
    g /= g.sum()

    def blur(m):  # separable 'valid' convolution
        m = np.apply_along_axis(lambda r: np.convolve(r, g, "valid"), 1, m)
        return np.apply_along_axis(lambda c: np.convolve(c, g, "valid"), 0, m)

    c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2
    mu_a, mu_b = blur(a), blur(b)
    saa, sbb, sab = blur(a * a) - mu_a ** 2, blur(b * b) - mu_b ** 2, blur(a * b) - mu_a * mu_b
    s = ((2 * mu_a * mu_b + c1) * (2 * sab + c2)) / ((mu_a ** 2 + mu_b ** 2 + c1) * (saa + sbb + c2))
    return float(s.mean())


def heat_colors(w):
    """Importance in [0, 1] -> RGB in [0, 1]: blue (0), green, yellow, red (1)."""
    w = np.clip(np.asarray(w, np.float32), 0, 1)[:, None]
    stops = np.array([[0.1, 0.2, 0.8], [0.1, 0.8, 0.3], [0.95, 0.85, 0.1], [0.9, 0.1, 0.1]], np.float32)
    t = w * 3
    i = np.minimum(t.astype(int), 2)
    f = t - i
    return stops[i[:, 0]] * (1 - f) + stops[i[:, 0] + 1] * f


# A softened copy of a head view (soften): a face painted in a few texels is hard-edged pixel
# art, which BlazeFace, trained on photographs, scores low (generated block heads framed on the
# head: 0.1-0.4); stretched to the image's range and blurred over a sixty-fourth of its side
# (about a texel of a face 8 texels wide in a head view), the same faces scored 0.5-0.8.
SOFTEN_SIGMA = 1.0 / 64


def gaussian_blur(img, sigma):
    """(H, W, C) uint8 blurred by a Gaussian of `sigma` pixels (separable, edges repeated)."""
    r = max(1, int(3 * sigma))
    x = np.arange(-r, r + 1)
    k = np.exp(-x * x / (2 * sigma * sigma))
    k /= k.sum()
    f = np.pad(img.astype(np.float32), ((r, r), (r, r), (0, 0)), mode="edge")
    h, w = img.shape[:2]
    rows = sum(k[i] * f[i:i + h] for i in range(2 * r + 1))
    out = sum(k[i] * rows[:, i:i + w] for i in range(2 * r + 1))
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def soften(img):
    """The image stretched so that its 1st and 99th percentiles span 0-255, then blurred
    (SOFTEN_SIGMA of its side)."""
    lo, hi = np.percentile(img, (1, 99))
    if hi - lo < 1:
        return img
    stretched = np.clip((img.astype(np.float32) - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
    return gaussian_blur(stretched, SOFTEN_SIGMA * max(img.shape[:2]))


# face_detail: the eyes-to-mouth rectangle, grown by this share of the eye distance, and the
# least detail that makes a face there, as a share of the image's range. Chosen on the tune set
# of blend_samples/build_stylised.py and the painted-cube fixture (tests/blender/test_hard_faces):
# heads with skin where the eyes would be gave 0.07-0.08, the faces' boxes 0.21-0.87 and the
# fixture's (an untextured face, eyes no darker than its cheeks) 0.24.
DETAIL_PAD = 0.25
DETAIL_FLOOR = 0.15


def face_detail(img, marks):
    """How much happens in `img` between BlazeFace's eyes and mouth (marks: its six landmarks,
    pixels): the 90th percentile of the pixels' colour distance from their median in the
    rectangle spanning the eyes and the mouth, over the image's range (its 1st to 99th
    percentile, per channel): eyes, brows, a nose, a mouth or the shading of a face's shape
    give some, a blank head of skin under a fringe next to none. 0 for missing landmarks."""
    marks = np.asarray(marks, np.float64)
    if marks.shape[0] < 4 or not np.isfinite(marks[:4]).all():
        return 0.0
    pts = marks[[0, 1, 3]]
    d = float(np.linalg.norm(marks[0] - marks[1]))
    pad = DETAIL_PAD * d
    h, w = img.shape[:2]
    x0, y0 = (int(max(0, v)) for v in pts.min(axis=0) - pad)
    x1, y1 = (int(v) for v in np.minimum(pts.max(axis=0) + pad, (w, h)))
    patch = img[y0:y1, x0:x1].reshape(-1, img.shape[2]).astype(np.float64)
    if len(patch) < 4:
        return 0.0
    lo, hi = np.percentile(img, (1, 99))
    spread = np.linalg.norm(patch - np.median(patch, axis=0), axis=1)
    return float(np.percentile(spread, 90) / (max(float(hi - lo), 1.0) * np.sqrt(img.shape[2])))


def has_face_detail(img, marks):
    return face_detail(img, marks) > DETAIL_FLOOR
