#!/usr/bin/env python3
"""Judges a reconstructed volume against a reference volume, reading both with SimpleITK.

host/tests/plus_parity.rs runs it on our reconstruction of PLUS's spine phantom sequence and
PLUS's own output volume (testdata/plus), so the comparison goes through an image reader that is
not ours (SimpleITK, with numpy; both installed by scripts/bootstrap.sh). Any format SimpleITK
reads works: MetaImage (.mha/.mhd), NRRD, NIfTI.

    compare_volumes.py TEST REFERENCE [--tolerance 2] [--min-fraction 0.999] [--origin-eps 1e-3]

The volumes agree (exit status 0) when
  * they have the same dimension, voxel counts along each axis and number of components,
  * their voxel spacings agree to 1e-6 mm and their direction cosines to 1e-6,
  * their origins differ by no more than --origin-eps mm along any axis, and
  * at least --min-fraction of the voxels differ by no more than --tolerance grey levels.
Otherwise the exit status is 1 (2 for a wrong command line). It prints each figure on its own
line and ends with one verdict line starting with PASS or FAIL.
"""

import argparse
import sys

try:
    import numpy as np
    import SimpleITK as sitk
except ImportError as missing:
    print(
        f"compare_volumes.py: needs numpy and SimpleITK ({missing}); "
        "run scripts/bootstrap.sh or: python3 -m pip install numpy SimpleITK",
        file=sys.stderr,
    )
    sys.exit(2)

GEOMETRY_EPS = 1e-6


def load(path):
    try:
        return sitk.ReadImage(str(path))
    except RuntimeError as e:
        first = str(e).strip().splitlines()[-1] if str(e).strip() else "unreadable"
        print(f"FAIL: SimpleITK cannot read {path}: {first}")
        sys.exit(1)


def fmt(values):
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


def main():
    parser = argparse.ArgumentParser(description="Compare a volume with a reference volume (SimpleITK).")
    parser.add_argument("test", help="the volume under test")
    parser.add_argument("reference", help="the volume it should match")
    parser.add_argument("--tolerance", type=float, default=2.0, help="grey levels a voxel may differ by (default 2)")
    parser.add_argument("--min-fraction", type=float, default=0.999,
                        help="fraction of voxels that must be within the tolerance (default 0.999)")
    parser.add_argument("--origin-eps", type=float, default=1e-3,
                        help="largest origin difference along an axis, in mm (default 1e-3)")
    args = parser.parse_args()

    test, ref = load(args.test), load(args.reference)
    problems = []

    def geometry(name, a, b, eps, exact=False):
        if exact:
            same = tuple(a) == tuple(b)
        else:
            same = len(a) == len(b) and bool(np.all(np.abs(np.subtract(a, b)) <= eps))
        print(f"{name}: test {fmt(a)}, reference {fmt(b)}: {'same' if same else 'DIFFERENT'}")
        if not same:
            problems.append(f"{name} differs")
        return same

    print(f"pixel type: test {test.GetPixelIDTypeAsString()}, reference {ref.GetPixelIDTypeAsString()}")
    same_shape = geometry("dimension", [test.GetDimension()], [ref.GetDimension()], 0, exact=True)
    same_shape &= geometry("size", test.GetSize(), ref.GetSize(), 0, exact=True)
    same_shape &= geometry("components", [test.GetNumberOfComponentsPerPixel()],
                           [ref.GetNumberOfComponentsPerPixel()], 0, exact=True)
    if same_shape:
        geometry("spacing", test.GetSpacing(), ref.GetSpacing(), GEOMETRY_EPS)
        geometry("direction", test.GetDirection(), ref.GetDirection(), GEOMETRY_EPS)
        shift = float(np.max(np.abs(np.subtract(test.GetOrigin(), ref.GetOrigin()))))
        ok = shift <= args.origin_eps
        print(f"origin: test {fmt(test.GetOrigin())}, reference {fmt(ref.GetOrigin())}: "
              f"largest difference {shift:.6f} mm (allowed {args.origin_eps:g})")
        if not ok:
            problems.append(f"origins {shift:.6f} mm apart")
    if not same_shape:
        print(f"FAIL: the volumes are not the same shape ({'; '.join(problems)}); voxels not compared")
        sys.exit(1)

    a = sitk.GetArrayViewFromImage(test).astype(np.float64)
    b = sitk.GetArrayViewFromImage(ref).astype(np.float64)
    diff = np.abs(a - b)
    within = int(np.count_nonzero(diff <= args.tolerance))
    fraction = within / diff.size
    print(f"voxels: {diff.size}, {diff.size - within} differ by more than {args.tolerance:g}; "
          f"largest difference {diff.max():g}, mean {diff.mean():.4f}")
    print(f"non-zero voxels: test {int(np.count_nonzero(a))}, reference {int(np.count_nonzero(b))}")
    if fraction < args.min_fraction:
        problems.append(f"only {fraction * 100:.3f} % of voxels within {args.tolerance:g} "
                        f"(needed {args.min_fraction * 100:.3f} %)")

    if problems:
        print("FAIL: " + "; ".join(problems))
        sys.exit(1)
    print(f"PASS: same geometry, {fraction * 100:.3f} % of voxels within {args.tolerance:g} grey levels")
    sys.exit(0)


if __name__ == "__main__":
    main()
