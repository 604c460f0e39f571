"""What the virtual display shows, read from Xvfb's own framebuffer file (`Xvfb -fbdir DIR`
keeps the screen as DIR/Xvfb_screen0, an XWD image), saved as PNG.

The UI test used bpy.ops.screen.screenshot while Track ran; it reads the window's front buffer
through Mesa's software GL, and once in CI that read crashed Blender. Reading the server's
memory involves no GL and no Blender at all."""

import struct
import zlib

import numpy as np


def read_xwd(path):
    """An XWD file (32-bit TrueColor ZPixmap, as Xvfb writes at depth 24) as H x W x 3 uint8."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 100:
        raise ValueError(f"{path}: {len(data)} bytes, not an XWD image")
    header = struct.unpack(">25I", data[:100])
    header_size, version, pixmap_format = header[0], header[1], header[2]
    width, height, byte_order = header[4], header[5], header[7]
    bits_per_pixel, bytes_per_line, ncolors = header[11], header[12], header[19]
    masks = header[14:17]
    if version != 7 or pixmap_format != 2 or bits_per_pixel != 32:
        raise ValueError(f"{path}: XWD version {version}, format {pixmap_format}, "
                         f"{bits_per_pixel} bits per pixel; expected 7, 2 (ZPixmap), 32")
    start = header_size + 12 * ncolors
    rows = np.frombuffer(data, dtype="<u4" if byte_order == 0 else ">u4",
                         count=height * bytes_per_line // 4, offset=start)
    pixels = rows.reshape(height, bytes_per_line // 4)[:, :width]
    shifts = [(m & -m).bit_length() - 1 for m in masks]  # lowest set bit of each mask
    channels = [(pixels & m) >> s for m, s in zip(masks, shifts)]
    return np.stack(channels, axis=-1).astype(np.uint8)


def write_png(path, rgb):
    """H x W x 3 uint8 as an 8-bit RGB PNG (no filter)."""
    height, width, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(height))

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 6)))
        f.write(chunk(b"IEND", b""))


def save_screen(fbdir, png_path, screen=0):
    """Saves screen `screen` of the Xvfb started with -fbdir fbdir; returns the image."""
    import os
    rgb = read_xwd(os.path.join(fbdir, f"Xvfb_screen{screen}"))
    write_png(png_path, rgb)
    return rgb
