"""A frame's parts from numpy arrays or from files.

The server reads PNG and JPEG images (and a 32-bit float TIFF for depth). Arrays are sent as
lossless PNG, written here with the standard library's zlib (this package depends on requests
and numpy alone); files are sent as they are on disk.

Images, all of the depth image's size (the intrinsics' width and height):

- colour: ``HxWx3 uint8`` RGB (or ``HxW uint8`` grey).
- depth: ``HxW uint16`` in units of ``1 / depth_scale`` m (TUM: 5000 per metre; 0 = no
  reading), or ``HxW float32`` / ``float64`` in metres, sent as 16-bit PNG at ``depth_scale``
  (so 0.2 mm steps up to 13.1 m at 5000; NaN, infinite, non-positive or farther values are
  sent as no reading).
- instances: an instance-id array (``HxW uint8`` or ``uint16``; 0 = no instance) with an
  :class:`Instance` per id, or :class:`Instance` objects carrying their own boolean ``HxW``
  mask (sent as COCO run-length encoding) or a box (x, y, width, height in pixels).
"""
from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Union

import numpy as np

ImageLike = Union[np.ndarray, bytes, bytearray, str, "os.PathLike[str]"]


@dataclass
class Instance:
    """One detected instance of a frame.

    ``class_name``: its class ("chair", ...). ``score``: in [0, 1]. Give it one of
    ``mask`` (``HxW`` bool), ``box`` (x, y of its top-left corner, width, height; pixels) or an
    ``id`` that the frame's instance-id array holds. ``id`` (1 to 65535) is assigned in order
    when left 0 for a mask or a box.
    """

    class_name: str
    score: float = 1.0
    id: int = 0
    mask: Optional[np.ndarray] = None
    box: Optional[Sequence[float]] = None


def png(image: np.ndarray) -> bytes:
    """A PNG of an ``HxW`` or ``HxWx3`` uint8 image or an ``HxW`` uint16 image (lossless)."""
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if a.dtype == np.bool_:
        a = a.astype(np.uint8)
    if a.dtype == np.uint8 and a.ndim == 2:
        depth, colour_type = 8, 0
    elif a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3:
        depth, colour_type = 8, 2
    elif a.dtype == np.uint16 and a.ndim == 2:
        depth, colour_type = 16, 0
        a = a.astype(">u2")
    else:
        raise ValueError("png: an HxW or HxWx3 uint8 or an HxW uint16 array, not %s %s"
                         % (a.dtype, a.shape))
    height, width = a.shape[:2]
    if height < 1 or width < 1:
        raise ValueError("png: an empty image")
    rows = np.ascontiguousarray(a).view(np.uint8).reshape(height, -1)
    # Each row starts with its filter type, 0 (none).
    raw = np.concatenate([np.zeros((height, 1), np.uint8), rows], axis=1).tobytes()

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, depth, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 6))
            + chunk(b"IEND", b""))


def rle(mask: np.ndarray) -> Dict[str, Any]:
    """The COCO run-length encoding of a boolean ``HxW`` mask (column-major counts starting
    with a run of zeros, uncompressed)."""
    m = np.asarray(mask)
    if m.ndim != 2:
        raise ValueError("a mask is an HxW array, not of shape %s" % (m.shape,))
    flat = m.astype(bool).ravel(order="F")
    if flat.size == 0:
        raise ValueError("an empty mask")
    changes = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    counts = np.diff(np.concatenate([[0], changes, [flat.size]])).tolist()
    if flat[0]:
        counts.insert(0, 0)
    return {"size": [int(m.shape[0]), int(m.shape[1])], "counts": counts}


def read_bytes(part: ImageLike) -> bytes:
    """A file's bytes (a path), or bytes as they are."""
    if isinstance(part, (bytes, bytearray)):
        return bytes(part)
    with open(os.fspath(part), "rb") as f:  # type: ignore[arg-type]
        return f.read()


def colour_part(colour: ImageLike) -> bytes:
    """The colour part: an ``HxWx3 uint8`` RGB (or ``HxW uint8``) array as PNG, or a PNG or
    JPEG file or its bytes."""
    if isinstance(colour, np.ndarray):
        if colour.dtype != np.uint8 or not (colour.ndim == 2 or (colour.ndim == 3
                                                                  and colour.shape[2] == 3)):
            raise ValueError("colour: an HxWx3 (or HxW) uint8 array, not %s %s"
                             % (colour.dtype, colour.shape))
        return png(colour)
    return read_bytes(colour)


def depth_part(depth: ImageLike, depth_scale: float) -> bytes:
    """The depth part: ``HxW uint16`` (units of 1 / depth_scale m) or float metres as a 16-bit
    PNG, or a 16-bit PNG / float TIFF file or its bytes."""
    if not isinstance(depth, np.ndarray):
        return read_bytes(depth)
    if depth.ndim != 2:
        raise ValueError("depth: an HxW array, not of shape %s" % (depth.shape,))
    if depth.dtype == np.uint16:
        return png(depth)
    if depth.dtype in (np.float32, np.float64):
        if not depth_scale > 0:
            raise ValueError("depth_scale must be > 0")
        units = np.asarray(depth, np.float64) * depth_scale
        valid = np.isfinite(units) & (units > 0) & (units <= 65535)
        out = np.zeros(depth.shape, np.uint16)
        out[valid] = np.rint(units[valid]).astype(np.uint16)
        return png(out)
    raise ValueError("depth: uint16 (with depth_scale) or float32 metres, not %s" % depth.dtype)


def ids_part(ids: ImageLike) -> bytes:
    """The masks part: an instance-id ``HxW uint8 / uint16`` array as PNG, or a PNG file."""
    if isinstance(ids, np.ndarray):
        if ids.ndim != 2 or ids.dtype not in (np.uint8, np.uint16):
            raise ValueError("instance ids: an HxW uint8 or uint16 array, not %s %s"
                             % (ids.dtype, ids.shape))
        return png(ids)
    return read_bytes(ids)


def instances_json(instances: Sequence[Union[Instance, Dict[str, Any]]]) -> list:
    """The meta's "instances": masks become RLE, ids are given in order where left 0."""
    out = []
    taken = {int(i.id) for i in instances if isinstance(i, Instance) and i.id}
    taken |= {int(i["id"]) for i in instances if isinstance(i, dict) and "id" in i}
    next_id = 1
    for inst in instances:
        if isinstance(inst, dict):
            out.append(dict(inst))
            continue
        ident = int(inst.id)
        if ident == 0:
            while next_id in taken:
                next_id += 1
            ident = next_id
            taken.add(ident)
        j: Dict[str, Any] = {"id": ident, "class": inst.class_name, "score": float(inst.score)}
        if inst.mask is not None:
            j["rle"] = rle(inst.mask)
        if inst.box is not None:
            j["box"] = [float(v) for v in inst.box]
        out.append(j)
    return out
