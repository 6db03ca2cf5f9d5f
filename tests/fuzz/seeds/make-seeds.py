#!/usr/bin/env python3
"""Writes the project's own small fuzz seeds (tests/fuzz/seeds/<target>/),
so each target replays valid inputs of its format even without the shared
data: grey PNGs (8-bit, 16-bit with a tRNS nodata, 1-bit, Adam7) and
little-endian TIFFs of one uncompressed strip (uint16, int16, float32 with
the GDAL nodata tag and a GeoTIFF pixel scale); pyramid files written from
docs/PYRAMID.md alone (an independent writer: terrabox must read them).
Plain Python (zlib, struct);
run once, the outputs are committed."""
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png(name, w, h, depth, rows, trns=None, interlace=0):
    ihdr = struct.pack(">IIBBBBB", w, h, depth, 0, 0, 0, interlace)
    raw = b"".join(b"\0" + r for r in rows)
    body = chunk(b"IHDR", ihdr) + (chunk(b"tRNS", struct.pack(">H", trns)) if trns is not None else b"")
    with open(os.path.join(HERE, "png", name), "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + body + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def tiff(name, w, h, bps, fmt, samples, extra=()):
    """One strip, uncompressed; extra: (tag, type, count, bytes) entries."""
    data = b"".join(samples)
    entries = [(256, 3, 1, struct.pack("<H", w)), (257, 3, 1, struct.pack("<H", h)),
               (258, 3, 1, struct.pack("<H", bps)), (259, 3, 1, struct.pack("<H", 1)),
               (262, 3, 1, struct.pack("<H", 1)), (273, 4, 1, None), (277, 3, 1, struct.pack("<H", 1)),
               (278, 3, 1, struct.pack("<H", h)), (279, 4, 1, struct.pack("<I", len(data))),
               (339, 3, 1, struct.pack("<H", fmt))] + list(extra)
    entries.sort(key=lambda e: e[0])
    ifd_at = 8
    ifd_len = 2 + 12 * len(entries) + 4
    blobs = b""
    out = []
    for tag, typ, count, val in entries:
        if val is not None and len(val) > 4:  # stored after the IFD
            out.append((tag, typ, count, None, ifd_at + ifd_len + len(blobs)))
            blobs += val + (b"\0" if len(val) % 2 else b"")
        else:
            out.append((tag, typ, count, val, None))
    data_at = ifd_at + ifd_len + len(blobs)
    ifd = struct.pack("<H", len(out))
    for tag, typ, count, val, off in out:
        if tag == 273:
            val = struct.pack("<I", data_at)
        field = struct.pack("<I", off) if off is not None else val.ljust(4, b"\0")
        ifd += struct.pack("<HHI", tag, typ, count) + field
    ifd += struct.pack("<I", 0)
    with open(os.path.join(HERE, "tiff", name), "wb") as f:
        f.write(b"II*\0" + struct.pack("<I", ifd_at) + ifd + blobs + data)


def fnv1a(data, words=False):
    h = 2166136261
    if words:
        for (w,) in struct.iter_unpack("<I", data):
            h = ((h ^ w) * 16777619) & 0xFFFFFFFF
    else:
        for b in data:
            h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h


def pyramid(name, w, h, t, samples, sx=30.0, sy=30.0, sz=1.0):
    """docs/PYRAMID.md, version 3: samples row by row, north first as a DEM
    holds them (None = nodata), no sources; the file is in grid order."""
    nan, inf = float("nan"), float("inf")

    def side(n, m):
        return 1 if n == 1 else -(-(n - 1) // (1 << m)) + 1

    def tiles(n):
        return 1 if n == 1 else -(-(n - 1) // t)

    vals = [nan if v is None else float(v) for v in samples]

    def grid(x, y):  # grid sample (x, y): column x, row y from the south
        return vals[(h - 1 - y) * w + x]

    levels = []
    m = 0
    while True:
        lw, lh = side(w, m), side(h, m)
        levels.append((m, lw, lh))
        if lw <= t + 1 and lh <= t + 1:
            break
        m += 1
    ntiles = sum(tiles(lw) * tiles(lh) for _, lw, lh in levels)
    record = -(-(16 + 4 * (t + 1) ** 2) // 64) * 64
    dir_at = 256
    data_at = -(-(dir_at + 8 * ntiles) // 4096) * 4096
    mip_at = data_at + ntiles * record
    # The max mipmap: levels k of ceil(cw0 / 2^k) x ceil(ch0 / 2^k) nodes up to 1 x 1, from level min(2, top).
    mips = []
    if w >= 2 and h >= 2:
        cw, ch, k = w - 1, h - 1, 0
        sizes = []
        while True:
            sizes.append((k, cw, ch))
            if cw == 1 and ch == 1:
                break
            cw, ch, k = (cw + 1) // 2, (ch + 1) // 2, k + 1
        first = min(2, len(sizes) - 1)
        for k, cw, ch in sizes[first:]:
            node = []
            for j in range(ch):
                for i in range(cw):
                    best = -inf
                    for y in range(j << k, min((j + 1) << k, h - 1) + 1):
                        for x in range(i << k, min((i + 1) << k, w - 1) + 1):
                            v = grid(x, y)
                            if v == v and v > best:
                                best = v
                    node.append(best)
            mips.append(struct.pack("<%df" % len(node), *node))
    else:
        first = 0
    mip_bytes = sum(-(-(8 + len(v)) // 64) * 64 for v in mips)
    size = mip_at + mip_bytes
    present = [v for v in vals if v == v]
    stride = len(vals) // (1 << 20) if len(vals) > (1 << 20) else 1
    picked = sorted(v for v in vals[::stride] if v == v)
    median = picked[(len(picked) - 1) // 2] if picked else present[0] if present else 0.0
    integral = all(v == int(v) for v in present)
    head = bytearray(256)
    head[0:8] = b"TBPYR\r\n\x1a"
    struct.pack_into("<7I", head, 8, 3, t, w, h, len(levels), 0, 0)
    struct.pack_into("<5Q", head, 32, ntiles, dir_at, data_at, size, record)
    struct.pack_into("<3d", head, 72, sx, sy, sz)
    struct.pack_into("<I", head, 96, 16 if integral else 0)
    struct.pack_into("<5d", head, 104, 0.0, 0.0, 0.0, 1.0, 1.0)
    struct.pack_into("<Q2f", head, 144, len(vals) - len(present), min(present) if present else nan,
                     max(present) if present else nan)
    head[160:160 + 9] = b"synthetic"
    head[192:192 + 7] = b"float32"
    struct.pack_into("<d2IQ", head, 208, median, first, first + len(mips) if mips else 0, mip_at)
    # The largest neighbour differences along rows and columns, NaN with voids.
    if len(present) < len(vals):
        lip_u = lip_v = nan
    else:
        lip_u = max([abs(grid(x + 1, y) - grid(x, y)) for y in range(h) for x in range(w - 1)] or [0.0])
        lip_v = max([abs(grid(x, y + 1) - grid(x, y)) for y in range(h - 1) for x in range(w)] or [0.0])
    struct.pack_into("<2f", head, 232, lip_u, lip_v)
    body = bytearray()
    offsets = []
    for m, lw, lh in levels:
        for ty in range(tiles(lh)):
            for tx in range(tiles(lw)):
                tile = []
                for r in range(t + 1):
                    for c in range(t + 1):
                        x, y = tx * t + c, ty * t + r
                        if x < lw and y < lh:
                            tile.append(grid(min(x << m, w - 1), min(y << m, h - 1)))
                        else:
                            tile.append(nan)
                real = [v for v in tile if v == v]
                rec = struct.pack("<I2f", 0, max(real) if real else float("-inf"), min(real) if real else float("inf"))
                rec += struct.pack("<%df" % len(tile), *tile)
                rec = rec.ljust(record - 4, b"\0")
                offsets.append(data_at + len(body))
                body += struct.pack("<I", fnv1a(rec, words=True)) + rec
    for v in mips:
        body += (struct.pack("<2I", fnv1a(v, words=True), 0) + v).ljust(-(-(8 + len(v)) // 64) * 64, b"\0")
    out = bytearray(data_at)
    out[0:256] = head
    for i, off in enumerate(offsets):
        struct.pack_into("<Q", out, dir_at + 8 * i, off)
    struct.pack_into("<I", out, 100, fnv1a(bytes(out)))
    with open(os.path.join(HERE, "pyramid", name), "wb") as f:
        f.write(bytes(out) + bytes(body))


def main():
    os.makedirs(os.path.join(HERE, "png"), exist_ok=True)
    os.makedirs(os.path.join(HERE, "tiff"), exist_ok=True)
    os.makedirs(os.path.join(HERE, "pyramid"), exist_ok=True)
    pyramid("one-1x1.tbpyr", 1, 1, 1, [42])
    pyramid("voids-5x3-t2.tbpyr", 5, 3, 2, [1, None, 3, 4, 5, 6, 7, 8, None, 10, 11, 12, 13, 14, 15.5])
    pyramid("ramp-9x6-t4.tbpyr", 9, 6, 4, [x * 10 - y for y in range(6) for x in range(9)], sx=10.0, sy=12.5, sz=0.5)
    png("grey8-4x3.png", 4, 3, 8, [bytes([10 * r + c for c in range(4)]) for r in range(3)])
    png("grey16-trns-3x3.png", 3, 3, 16,
        [b"".join(struct.pack(">H", v) for v in row) for row in ([0, 1000, 65535], [7, 0, 300], [1, 2, 3])], trns=0)
    png("grey1-8x2.png", 8, 2, 1, [b"\xa5", b"\x3c"])
    png("grey8-adam7-9x9.png", 9, 9, 8, [bytes([(r * c) % 256 for c in range(9)]) for r in range(9)], interlace=1)
    tiff("uint16-3x2.tif", 3, 2, 16, 1, [struct.pack("<H", v) for v in (0, 100, 200, 300, 65535, 7)])
    tiff("int16-2x2.tif", 2, 2, 16, 2, [struct.pack("<h", v) for v in (-32768, -5, 0, 1200)])
    nodata = b"-9999\0"
    scale = struct.pack("<3d", 30.0, 30.0, 0.0)
    tiff("float32-nodata-3x3.tif", 3, 3, 32, 3,
         [struct.pack("<f", v) for v in (1.5, -9999, 3, 4, 5.25, 6, 7, 8, float("nan"))],
         extra=[(42113, 2, len(nodata), nodata), (33550, 12, 3, scale)])


if __name__ == "__main__":
    main()
