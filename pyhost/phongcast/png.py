"""The PNG preview's encoder: 8-bit RGB, every row under PNG's Up filter, deflated in bands of
rows on every core.

One zlib stream may be cut into pieces compressed independently, each ended on a byte
boundary (a sync flush) and the last one finished, as pigz does: the pieces are the chunks of
the image data. Pillow's encoder deflates on one thread: a 1920x1080 preview took it 58 ms
for 583 kB, this 20 ms (28 ms of CPU on 2 cores) for 576 kB, measured in one process.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .cores import cores

SIGNATURE = b"\x89PNG\r\n\x1a\n"
UP = 2  # PNG's filter type 2: each byte minus the byte above it, modulo 256
LEVEL = 1  # zlib's fastest: a preview, not an archive
ZLIB_HEADER = b"\x78\x01"  # deflate, 32 kB window, level hint "fastest"; (0x7801 % 31 == 0)
BAND_ROWS = 64  # the fewest rows worth a thread of their own


def up_filtered(rgb8: np.ndarray) -> np.ndarray:
    """The rows of an (h, w, 3) uint8 image as PNG stores them: a filter-type byte, then the
    row minus the row above (the first row minus zeros)."""
    height = rgb8.shape[0]
    rows = rgb8.reshape(height, -1)
    out = np.empty((height, rows.shape[1] + 1), np.uint8)
    out[:, 0] = UP
    out[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=out[1:, 1:])  # uint8 arithmetic wraps modulo 256
    return out


def chunk(kind: bytes, data: bytes) -> bytes:
    """A PNG chunk: length, type, data, and the CRC-32 of type and data."""
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind))))


def _deflated(band: memoryview, last: bool) -> bytes:
    compressor = zlib.compressobj(LEVEL, zlib.DEFLATED, -15)  # raw deflate: one stream's piece
    return compressor.compress(band) + compressor.flush(zlib.Z_FINISH if last else
                                                        zlib.Z_SYNC_FLUSH)


def png_chunks(rgb8: np.ndarray, threads: int | None = None) -> Iterator[bytes]:
    """The PNG file of an (h, w, 3) uint8 image, as the byte strings to write one after the
    other. zlib releases the GIL while it deflates, so the bands compress side by side."""
    height, width, _ = rgb8.shape
    filtered = up_filtered(rgb8)
    threads = threads or cores()
    bands = max(1, min(threads, height // BAND_ROWS))
    edges = np.linspace(0, height, bands + 1).astype(int)
    pieces = [memoryview(filtered[a:b].reshape(-1)) for a, b in itertools.pairwise(edges)]
    with ThreadPoolExecutor(bands) as pool:
        deflated = list(pool.map(_deflated, pieces, [i == bands - 1 for i in range(bands)]))
    adler = zlib.adler32(memoryview(filtered.reshape(-1)))
    deflated[0] = ZLIB_HEADER + deflated[0]
    deflated[-1] += struct.pack(">I", adler)
    yield SIGNATURE
    # width, height, 8 bits a sample, colour type 2 (RGB), deflate, adaptive filters, no
    # interlace
    yield chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
    for data in deflated:
        yield chunk(b"IDAT", data)
    yield chunk(b"IEND", b"")
