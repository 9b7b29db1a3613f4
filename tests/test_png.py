"""The PNG encoder (png.py) against an independent decoder (Pillow) and against the format's
own definition (zlib stream of Up-filtered rows)."""

import io
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from phongcast.png import SIGNATURE, png_chunks


def random_image(height: int, width: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


@pytest.mark.parametrize("height,width", [(1, 1), (3, 5), (64, 7), (200, 33), (129, 1)])
@pytest.mark.parametrize("threads", [1, 2, 8])
def test_pillow_decodes_every_pixel(height, width, threads):
    image = random_image(height, width, seed=height * width)
    data = b"".join(png_chunks(image, threads))
    decoded = Image.open(io.BytesIO(data))
    assert decoded.mode == "RGB" and decoded.size == (width, height)
    np.testing.assert_array_equal(np.asarray(decoded), image)
    Image.open(io.BytesIO(data)).verify()  # every chunk's CRC


def chunks_of(data: bytes) -> list[tuple[bytes, bytes]]:
    assert data.startswith(SIGNATURE)
    at, out = len(SIGNATURE), []
    while at < len(data):
        (length,) = struct.unpack(">I", data[at:at + 4])
        kind, body = data[at + 4:at + 8], data[at + 8:at + 8 + length]
        (crc,) = struct.unpack(">I", data[at + 8 + length:at + 12 + length])
        assert crc == zlib.crc32(kind + body), kind
        out.append((kind, body))
        at += 12 + length
    return out


def test_the_bands_form_one_zlib_stream_of_up_filtered_rows():
    """Concatenated, the IDAT chunks are one zlib stream (its Adler-32 checked by zlib); each
    row is a filter byte 2 and the row's difference from the row above, which a running sum
    modulo 256 undoes."""
    image = random_image(300, 40, seed=3)
    chunks = chunks_of(b"".join(png_chunks(image, threads=4)))
    kinds = [kind for kind, _ in chunks]
    assert kinds[0] == b"IHDR" and kinds[-1] == b"IEND"
    assert kinds[1:-1] == [b"IDAT"] * 4  # one chunk a band
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    rows = np.frombuffer(raw, np.uint8).reshape(300, 40 * 3 + 1)
    assert np.all(rows[:, 0] == 2)
    undone = np.cumsum(rows[:, 1:].astype(np.int64), axis=0) % 256
    np.testing.assert_array_equal(undone.reshape(image.shape), image)


def test_a_smooth_image_compresses():
    """The Up filter turns a vertical gradient into rows of near-constant bytes."""
    ramp = np.broadcast_to(np.arange(256, dtype=np.uint8)[:, None, None], (256, 512, 3))
    data = b"".join(png_chunks(np.ascontiguousarray(ramp)))
    assert len(data) < ramp.nbytes / 50, len(data)
