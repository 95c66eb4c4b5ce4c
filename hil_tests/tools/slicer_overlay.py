#!/usr/bin/env python3
"""Checks that sonotrack's saved volumes and surfaces overlay its OpenIGTLink stream as 3D Slicer
shows them, reading every file with a reader we did not write.

3D Slicer's world is RAS. It reads a MetaImage (.mha) through ITK, whose origin and direction are
LPS physical coordinates (RAS = x and y negated); a NRRD by its `space` field (ITK's NrrdImageIO,
which Slicer uses, turns a RAS NRRD into LPS itself); an OpenIGTLink IMAGE as RAS; a model (STL,
PLY) by `SPACE=RAS` or `SPACE=LPS` in its header (LPS when it says nothing). This checker maps each
into RAS the same way and asks whether the pixels of the streamed frames land on voxels of the
saved volume that hold the same tissue.

    slicer_overlay.py volumes --connect HOST:PORT [--stride 6] [--min-r 0.8] VOLUME...
    slicer_overlay.py surface FILE [--inside VOLUME]

`volumes` connects to an OpenIGTLink server (the test's, serving a session's US frames as the
edge does), reads every message until the server closes (headers parsed and IMAGE bodies decoded by
pyigtl; an IMAGE's matrix taken as RAS whatever its coordinate field says, as Slicer's OpenIGTLinkIO
takes it), and samples the
frames' pixels on a grid of every --stride-th column and row. Each VOLUME is read by SimpleITK
(.mha, .mhd, and .nrrd too, as Slicer reads it) and, for .nrrd, also by pynrrd (its header's
`space`, `space directions`, `space origin`). For every sampled pixel it finds the pixel's RAS
point, the voxel of the volume containing it (the nearest voxel centre; a point outside the volume
gets the nearest border voxel and the value 0, as no data is there), and checks
  (a) the voxel's RAS centre is within one voxel diagonal of the pixel's point, for every pixel
      (a point outside the volume fails), and
  (b) the volume's values at those points correlate with the pixels' values: Pearson r > --min-r.
A mirrored file (x and y of the wrong sign, as the old LPS-declared board volumes were in Slicer)
lies elsewhere: (a) fails for most points and r is near 0. Every figure is printed, one line per
volume and reader ending in PASS or FAIL; the exit status is 0 only when every one passes (1 when a
check fails, 2 for a bad command line or a missing package).

`surface` reads a binary STL (the 80-byte header) or a binary little-endian PLY (its comments),
takes `SPACE=LPS` / `SPACE=RAS` from there as Slicer does (LPS when absent), and prints one JSON
line: the space found, the vertex count and the first vertices in RAS. With --inside VOLUME (read
by SimpleITK) it also checks every vertex lies within the volume's RAS bounds (one voxel of
margin) and exits 1 when one does not.
"""

import argparse
import json
import socket
import struct
import sys

try:
    import nrrd
    import numpy as np
    import pyigtl  # noqa: F401  (the package; its message classes are used below)
    import SimpleITK as sitk
    from pyigtl.messages import MessageBase
except ImportError as missing:
    print(
        f"slicer_overlay.py: needs numpy, SimpleITK, pynrrd and pyigtl ({missing}); "
        "run scripts/bootstrap.sh or: python3 -m pip install numpy SimpleITK pynrrd pyigtl",
        file=sys.stderr,
    )
    sys.exit(2)

# LPS <-> RAS: x and y negated (its own inverse).
FLIP = np.diag([-1.0, -1.0, 1.0])


def read_exact(sock, n):
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def receive_images(host, port):
    """Every IMAGE the server sends until it closes: (ijk_to_ras 4x4, pixels [row, column])."""
    sock = socket.create_connection((host, port), timeout=60)
    images = []
    while True:
        header = read_exact(sock, MessageBase.IGTL_HEADER_SIZE)
        if header is None:
            break
        fields = MessageBase.parse_header(header)
        body = read_exact(sock, fields["body_size"])
        if body is None:
            raise SystemExit("FAIL: a message cut short by the server")
        if fields["message_type"] != "IMAGE":
            continue
        message = MessageBase.create_message("IMAGE")
        message.unpack(fields, body)
        m = np.asarray(message.ijk_to_world_matrix, dtype=float)
        images.append((m, np.asarray(message.image)[0]))
    return images


class Volume:
    """A volume in RAS: voxel (i, j, k) at origin + axes @ (i, j, k); values[i, j, k]."""

    def __init__(self, name, origin, axes, values, space):
        self.name, self.origin, self.axes, self.values, self.space = name, origin, axes, values, space
        self.inverse = np.linalg.inv(axes)
        self.diagonal = float(np.linalg.norm(axes @ np.ones(3)))

    def lookup(self, points):
        """Per RAS point: the nearest voxel's RAS centre distance and value (0 outside)."""
        ijk = np.rint((points - self.origin) @ self.inverse.T).astype(np.int64)
        shape = np.array(self.values.shape)
        inside = np.all((ijk >= 0) & (ijk < shape), axis=1)
        clamped = np.clip(ijk, 0, shape - 1)
        centres = self.origin + clamped @ self.axes.T
        distance = np.linalg.norm(centres - points, axis=1)
        values = np.where(inside, self.values[clamped[:, 0], clamped[:, 1], clamped[:, 2]], 0).astype(float)
        return distance, values, inside

    def bounds(self):
        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)]) * (np.array(self.values.shape) - 1)
        ras = self.origin + corners @ self.axes.T
        return ras.min(axis=0), ras.max(axis=0)


def with_simpleitk(path):
    """As Slicer reads a file through ITK: LPS physical coordinates, taken to RAS."""
    image = sitk.ReadImage(str(path))
    if image.GetDimension() != 3 or image.GetNumberOfComponentsPerPixel() != 1:
        raise SystemExit(f"FAIL: {path}: expected a 3-D single-component volume")
    direction = np.array(image.GetDirection(), dtype=float).reshape(3, 3)
    axes_lps = direction @ np.diag(image.GetSpacing())
    origin_lps = np.array(image.GetOrigin(), dtype=float)
    values = np.transpose(sitk.GetArrayFromImage(image), (2, 1, 0))  # [k, j, i] -> [i, j, k]
    return Volume(f"{path} (SimpleITK)", FLIP @ origin_lps, FLIP @ axes_lps, values, "LPS physical")


NRRD_SPACES = {
    "right-anterior-superior": np.eye(3),
    "ras": np.eye(3),
    "left-posterior-superior": FLIP,
    "lps": FLIP,
    "left-anterior-superior": np.diag([-1.0, 1.0, 1.0]),
    "las": np.diag([-1.0, 1.0, 1.0]),
}


def with_pynrrd(path):
    """A NRRD by its header: `space` says what its directions and origin are in."""
    values, header = nrrd.read(str(path))  # index order F: values[i, j, k]
    space = str(header.get("space", "")).lower()
    if space not in NRRD_SPACES:
        raise SystemExit(f"FAIL: {path}: space {space!r} is not one 3D Slicer maps to RAS here")
    to_ras = NRRD_SPACES[space]
    directions = np.asarray(header["space directions"], dtype=float)  # one row per axis
    origin = np.asarray(header["space origin"], dtype=float)
    return Volume(f"{path} (pynrrd)", to_ras @ origin, to_ras @ directions.T, values, space)


def volumes(args):
    host, _, port = args.connect.rpartition(":")
    images = receive_images(host or "127.0.0.1", int(port))
    if not images:
        print("FAIL: the server sent no IMAGE")
        return 1
    points, pixels = [], []
    for m, image in images:
        rows, cols = image.shape
        j, i = np.mgrid[0 : rows : args.stride, 0 : cols : args.stride]
        ijk = np.stack([i.ravel(), j.ravel(), np.zeros(i.size), np.ones(i.size)]).astype(float)
        points.append((m @ ijk)[:3].T)
        pixels.append(image[j.ravel(), i.ravel()].astype(float))
    points, pixels = np.concatenate(points), np.concatenate(pixels)
    bright, dark = int(np.count_nonzero(pixels >= 128)), int(np.count_nonzero(pixels < 32))
    print(f"stream: {len(images)} IMAGE frames, {len(pixels)} pixels sampled (every {args.stride}th column and row), "
          f"{bright} bright (>= 128), {dark} dark (< 32), grey mean {pixels.mean():.1f} sd {pixels.std():.1f}")
    failed = 0
    if bright < 10 or dark < 10:
        print("FAIL: the sampled pixels are not both bright and dark: a correlation would say little")
        failed += 1
    for path in args.volume:
        readers = [with_simpleitk]
        if str(path).lower().endswith((".nrrd", ".nhdr")):
            readers.append(with_pynrrd)
        for reader in readers:
            v = reader(path)
            distance, values, inside = v.lookup(points)
            within = distance <= v.diagonal
            r = float(np.corrcoef(pixels, values)[0, 1]) if values.std() > 0 else float("nan")
            ok = bool(np.all(within)) and r > args.min_r
            failed += not ok
            lo, hi = v.bounds()
            print(f"{v.name}: space {v.space}; RAS bounds ({lo[0]:.2f}, {lo[1]:.2f}, {lo[2]:.2f})..({hi[0]:.2f}, {hi[1]:.2f}, {hi[2]:.2f}); "
                  f"{np.count_nonzero(inside)} of {len(pixels)} pixel points inside; voxel centre to pixel point "
                  f"median {np.median(distance):.3f} mm, max {distance.max():.3f} mm (voxel diagonal {v.diagonal:.3f}), "
                  f"{np.count_nonzero(within)} within it; Pearson r {r:.4f} (needed > {args.min_r:g}): {'PASS' if ok else 'FAIL'}")
    return 1 if failed else 0


def surface_ras(path):
    """(space, vertices in RAS) of a binary STL or binary little-endian PLY."""
    data = open(path, "rb").read()
    if data.startswith(b"ply\n"):
        end = data.index(b"end_header\n") + len(b"end_header\n")
        lines = data[:end].decode("ascii", "replace").splitlines()
        if "format binary_little_endian 1.0" not in lines:
            raise SystemExit(f"FAIL: {path}: only binary little-endian PLY is read")
        comments = [line for line in lines if line.startswith("comment")]
        count = next(int(line.split()[2]) for line in lines if line.startswith("element vertex"))
        vertices = np.frombuffer(data, dtype="<f4", count=3 * count, offset=end).reshape(-1, 3)
        text = "\n".join(comments)
    else:
        text = data[:80].split(b"\0")[0].decode("ascii", "replace")
        count = struct.unpack("<I", data[80:84])[0]
        records = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=count, offset=84)
        vertices = records["v"].reshape(-1, 3)
    # As Slicer's model reader: SPACE=RAS, else SPACE=LPS, else LPS.
    space = "RAS" if "SPACE=RAS" in text else "LPS"
    ras = vertices.astype(float) @ (np.eye(3) if space == "RAS" else FLIP)
    return space, ras


def surface(args):
    space, ras = surface_ras(args.file)
    out = {"file": str(args.file), "space": space, "vertices": len(ras), "first_ras": ras[:6].tolist()}
    status = 0
    if args.inside:
        v = with_simpleitk(args.inside)
        lo, hi = v.bounds()
        margin = v.diagonal
        inside = np.all((ras >= lo - margin) & (ras <= hi + margin), axis=1)
        out["inside"] = int(np.count_nonzero(inside))
        out["volume_ras_bounds"] = [lo.tolist(), hi.tolist()]
        status = 0 if len(ras) and bool(np.all(inside)) else 1
        out["verdict"] = "PASS" if status == 0 else "FAIL"
    print(json.dumps(out))
    return status


def main():
    parser = argparse.ArgumentParser(description="Do saved volumes and surfaces overlay the OpenIGTLink stream in 3D Slicer's RAS?")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("volumes", help="volumes against the frames an OpenIGTLink server streams")
    p.add_argument("--connect", required=True, help="HOST:PORT of the OpenIGTLink server")
    p.add_argument("--stride", type=int, default=6, help="sample every n-th column and row of each frame (default 6)")
    p.add_argument("--min-r", type=float, default=0.8, help="least Pearson r of voxel against pixel values (default 0.8)")
    p.add_argument("volume", nargs="+", help=".mha / .mhd (SimpleITK) or .nrrd (SimpleITK and pynrrd)")
    s = sub.add_parser("surface", help="a surface's vertices in RAS, per its SPACE header")
    s.add_argument("file", help="binary STL or binary little-endian PLY")
    s.add_argument("--inside", help="a volume (SimpleITK) whose RAS bounds every vertex must lie in")
    args = parser.parse_args()
    sys.exit(volumes(args) if args.command == "volumes" else surface(args))


if __name__ == "__main__":
    main()
