//! Isosurfaces of compounded volumes and the paper's reconstruction metrics on them.
//!
//! The surface at a level is extracted by marching tetrahedra (each voxel cube split into six
//! tetrahedra around its main diagonal, so neighbouring cubes share faces and the surface has no
//! cracks; no ambiguous cases, no case table to get wrong), vertices placed by linear
//! interpolation on the edges, in millimetres of the grid's frame. Written as binary STL and PLY,
//! in LPS with `SPACE=LPS` in the header (3D Slicer's tag; see `crate::metaimage` for the
//! convention): a sonotrack session's board (RAS) coordinates have x and y negated on the way out.
//! Surface distances use a k-d tree over the other surface's vertices.

use std::io::Write;
use std::path::Path;

use crate::compound::{Grid, VoxelMask};
use crate::metaimage::ReferenceSpace;

/// A triangle mesh, millimetres.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub triangles: Vec<[[f32; 3]; 3]>,
}

impl Mesh {
    /// Every vertex (each triangle's three; shared vertices repeat).
    pub fn vertices(&self) -> Vec<[f64; 3]> {
        self.triangles.iter().flatten().map(|v| [v[0] as f64, v[1] as f64, v[2] as f64]).collect()
    }

    /// The triangles as a file stores them: in LPS, from coordinates given in `space` (x and y
    /// negated from RAS, a rotation about z, so the winding and the outward side stay).
    fn in_lps(&self, space: ReferenceSpace) -> impl Iterator<Item = [[f32; 3]; 3]> + '_ {
        let flip = if space == ReferenceSpace::Ras { -1.0 } else { 1.0 };
        self.triangles.iter().map(move |t| t.map(|v| [flip * v[0], flip * v[1], v[2]]))
    }

    /// Binary STL of the mesh, its vertices given in `space` (a sonotrack session's: the board,
    /// RAS), written in LPS with `SPACE=LPS` in the 80-byte header, which 3D Slicer (4.11 on)
    /// reads as the file's coordinate system.
    pub fn write_stl(&self, path: &Path, space: ReferenceSpace) -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        let mut header = [0u8; 80];
        header[..STL_HEADER.len()].copy_from_slice(STL_HEADER.as_bytes());
        w.write_all(&header)?;
        w.write_all(&(self.triangles.len() as u32).to_le_bytes())?;
        for t in self.in_lps(space) {
            let (a, b, c) = (t[0], t[1], t[2]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-20);
            for x in n.iter().map(|x| x / len).chain(t.iter().flatten().copied()) {
                w.write_all(&x.to_le_bytes())?;
            }
            w.write_all(&[0, 0])?;
        }
        w.flush()
    }

    /// Binary PLY of the mesh, its vertices given in `space`, written in LPS with a
    /// `comment SPACE=LPS` line, as 3D Slicer writes and reads PLY models.
    pub fn write_ply(&self, path: &Path, space: ReferenceSpace) -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        let n = self.triangles.len();
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment sonotrack isosurface, mm\ncomment SPACE=LPS\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {n}\nproperty list uchar int vertex_indices\nend_header\n",
            3 * n
        )?;
        for t in self.in_lps(space) {
            for x in t.iter().flatten() {
                w.write_all(&x.to_le_bytes())?;
            }
        }
        for k in 0..n as i32 {
            w.write_all(&[3])?;
            for i in 0..3 {
                w.write_all(&(3 * k + i).to_le_bytes())?;
            }
        }
        w.flush()
    }
}

/// The first bytes of an STL's 80-byte header (zero-padded): what it is and the coordinate system
/// in 3D Slicer's tag. An STL header must not begin with `solid` (the ASCII format's keyword).
pub const STL_HEADER: &str = "sonotrack isosurface, mm, SPACE=LPS";

/// The six tetrahedra of a cube (corner k at offset (k & 1, k >> 1 & 1, k >> 2 & 1)), around the
/// diagonal from corner 0 to corner 7.
const TETRAHEDRA: [[usize; 4]; 6] = [[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]];

/// The surface where `values` cross `level` (`values` on `grid`, x fastest), only in cubes whose
/// eight corners are all `known` when given (a voxel no pixel reached is no evidence of a border:
/// a gap inside a vessel must not become a bubble of surface).
pub fn isosurface(grid: &Grid, values: &[f32], level: f32, known: Option<&VoxelMask>) -> Mesh {
    let [nx, ny, nz] = grid.dims;
    let at = |i: usize, j: usize, k: usize| values[(k * ny + j) * nx + i];
    let position = |i: usize, j: usize, k: usize| -> [f32; 3] {
        [
            (grid.origin[0] + i as f64 * grid.spacing[0]) as f32,
            (grid.origin[1] + j as f64 * grid.spacing[1]) as f32,
            (grid.origin[2] + k as f64 * grid.spacing[2]) as f32,
        ]
    };
    let mut mesh = Mesh::default();
    if nx < 2 || ny < 2 || nz < 2 {
        return mesh;
    }
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let corner = |c: usize| (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                let v: [f32; 8] = std::array::from_fn(|c| {
                    let (a, b, d) = corner(c);
                    at(a, b, d)
                });
                let above = v.iter().filter(|&&x| x > level).count();
                if above == 0 || above == 8 {
                    continue;
                }
                if let Some(known) = known {
                    if (0..8).any(|c| {
                        let (a, b, d) = corner(c);
                        !known.get((d * ny + b) * nx + a)
                    }) {
                        continue;
                    }
                }
                let p: [[f32; 3]; 8] = std::array::from_fn(|c| {
                    let (a, b, d) = corner(c);
                    position(a, b, d)
                });
                for t in &TETRAHEDRA {
                    tetrahedron(t.map(|c| (p[c], v[c])), level, &mut mesh);
                }
            }
        }
    }
    mesh
}

fn tetrahedron(t: [([f32; 3], f32); 4], level: f32, mesh: &mut Mesh) {
    let cross = |a: ([f32; 3], f32), b: ([f32; 3], f32)| -> [f32; 3] {
        let s = ((level - a.1) / (b.1 - a.1)).clamp(0.0, 1.0);
        [a.0[0] + s * (b.0[0] - a.0[0]), a.0[1] + s * (b.0[1] - a.0[1]), a.0[2] + s * (b.0[2] - a.0[2])]
    };
    let inside: Vec<usize> = (0..4).filter(|&c| t[c].1 > level).collect();
    let outside: Vec<usize> = (0..4).filter(|&c| t[c].1 <= level).collect();
    match inside.len() {
        1 | 3 => {
            // One corner apart from the other three: one triangle.
            let (lone, rest) = if inside.len() == 1 { (inside[0], &outside) } else { (outside[0], &inside) };
            mesh.triangles.push([cross(t[lone], t[rest[0]]), cross(t[lone], t[rest[1]]), cross(t[lone], t[rest[2]])]);
        }
        2 => {
            // Two against two: a quadrilateral, two triangles.
            let (a, b, c, d) = (inside[0], inside[1], outside[0], outside[1]);
            let (p0, p1, p2, p3) = (cross(t[a], t[c]), cross(t[a], t[d]), cross(t[b], t[d]), cross(t[b], t[c]));
            mesh.triangles.push([p0, p1, p2]);
            mesh.triangles.push([p0, p2, p3]);
        }
        _ => {}
    }
}

/// A 3-D k-d tree for nearest-point distances.
pub struct KdTree {
    points: Vec<[f64; 3]>,
}

impl KdTree {
    pub fn new(mut points: Vec<[f64; 3]>) -> KdTree {
        fn build(p: &mut [[f64; 3]], depth: usize) {
            if p.len() <= 1 {
                return;
            }
            let axis = depth % 3;
            let mid = p.len() / 2;
            p.select_nth_unstable_by(mid, |a, b| a[axis].total_cmp(&b[axis]));
            let (left, right) = p.split_at_mut(mid);
            build(left, depth + 1);
            build(&mut right[1..], depth + 1);
        }
        build(&mut points, 0);
        KdTree { points }
    }

    /// Distance from `q` to the nearest point (infinite for an empty tree).
    pub fn nearest(&self, q: &[f64; 3]) -> f64 {
        fn search(p: &[[f64; 3]], depth: usize, q: &[f64; 3], best: &mut f64) {
            if p.is_empty() {
                return;
            }
            let axis = depth % 3;
            let mid = p.len() / 2;
            let m = &p[mid];
            let d2 = (m[0] - q[0]).powi(2) + (m[1] - q[1]).powi(2) + (m[2] - q[2]).powi(2);
            *best = best.min(d2);
            let diff = q[axis] - m[axis];
            let (near, far) = if diff < 0.0 { (&p[..mid], &p[mid + 1..]) } else { (&p[mid + 1..], &p[..mid]) };
            search(near, depth + 1, q, best);
            if diff * diff < *best {
                search(far, depth + 1, q, best);
            }
        }
        let mut best = f64::INFINITY;
        search(&self.points, 0, q, &mut best);
        best.sqrt()
    }
}

/// The paper's reconstruction metrics (its appendix): of the predicted surface and volume against
/// the reference ones.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct ReconstructionMetrics {
    pub hd_surf_mm: f64,
    /// Sum of the two directed mean surface distances.
    pub chamfer_mm: f64,
    pub dice: f64,
    pub jaccard: f64,
    pub voxels_predicted: usize,
    pub voxels_reference: usize,
}

pub fn reconstruction_metrics(predicted: &Mesh, reference: &Mesh, v_predicted: &[bool], v_reference: &[bool]) -> ReconstructionMetrics {
    use rayon::prelude::*;
    let (sp, sr) = (predicted.vertices(), reference.vertices());
    let (tp, tr) = (KdTree::new(sp.clone()), KdTree::new(sr.clone()));
    let to_r: Vec<f64> = sp.par_iter().map(|p| tr.nearest(p)).collect();
    let to_p: Vec<f64> = sr.par_iter().map(|r| tp.nearest(r)).collect();
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
    let both = v_predicted.iter().zip(v_reference).filter(|(a, b)| **a && **b).count();
    let (np, nr) = (v_predicted.iter().filter(|&&a| a).count(), v_reference.iter().filter(|&&a| a).count());
    ReconstructionMetrics {
        hd_surf_mm: if sp.is_empty() || sr.is_empty() { f64::INFINITY } else { max(&to_r).max(max(&to_p)) },
        chamfer_mm: mean(&to_r) + mean(&to_p),
        dice: 2.0 * both as f64 / (np + nr).max(1) as f64,
        jaccard: both as f64 / (np + nr - both).max(1) as f64,
        voxels_predicted: np,
        voxels_reference: nr,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(grid: &Grid, centre: [f64; 3], r: f64) -> Vec<f32> {
        let [nx, ny, nz] = grid.dims;
        let mut v = vec![0f32; nx * ny * nz];
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = [i as f64 * grid.spacing[0], j as f64 * grid.spacing[1], k as f64 * grid.spacing[2]];
                    let d = ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2) + (p[2] - centre[2]).powi(2)).sqrt();
                    // A ramp across the surface, four voxels wide, as a compounded mask blurs one.
                    v[(k * ny + j) * nx + i] = (127.5 - 255.0 * (d - r) / (4.0 * grid.spacing[0])).clamp(0.0, 255.0) as f32;
                }
            }
        }
        v
    }

    #[test]
    fn a_sphere_surface_lies_at_its_radius_and_a_shifted_one_is_measured() {
        let grid = Grid { origin: [0.0; 3], spacing: [0.25; 3], dims: [48, 48, 48] };
        let a = sphere(&grid, [6.0, 6.0, 6.0], 4.0);
        let mesh = isosurface(&grid, &a, 127.5, None);
        let radii: Vec<f64> =
            mesh.vertices().iter().map(|p| ((p[0] - 6.0).powi(2) + (p[1] - 6.0).powi(2) + (p[2] - 6.0).powi(2)).sqrt()).collect();
        let worst = radii.iter().map(|r| (r - 4.0).abs()).fold(0.0, f64::max);
        assert!(worst < 0.05, "vertices within 0.05 mm of the radius (worst {worst})");
        let b = sphere(&grid, [6.5, 6.0, 6.0], 4.0);
        let mb = isosurface(&grid, &b, 127.5, None);
        let m = reconstruction_metrics(
            &mb,
            &mesh,
            &b.iter().map(|&x| x > 127.5).collect::<Vec<_>>(),
            &a.iter().map(|&x| x > 127.5).collect::<Vec<_>>(),
        );
        assert!((m.hd_surf_mm - 0.5).abs() < 0.06, "{m:?}");
        // Two spheres 0.5 mm apart, radius 4: Dice = 1 - overlap loss of a lens.
        assert!(m.dice > 0.85 && m.dice < 0.93 && m.jaccard < m.dice, "{m:?}");
        let same = reconstruction_metrics(&mesh, &mesh, &[true], &[true]);
        assert_eq!((same.hd_surf_mm, same.chamfer_mm, same.dice), (0.0, 0.0, 1.0));
    }

    #[test]
    fn the_kd_tree_finds_the_nearest_point_as_brute_force_does() {
        let pts: Vec<[f64; 3]> =
            (0..500).map(|i| [((i * 37) % 101) as f64 * 0.3, ((i * 53) % 97) as f64 * 0.2, ((i * 11) % 89) as f64 * 0.1]).collect();
        let tree = KdTree::new(pts.clone());
        for q in [[1.0, 2.0, 3.0], [30.0, 0.0, 8.0], [-5.0, 40.0, 1.0]] {
            let brute = pts
                .iter()
                .map(|p| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!((tree.nearest(&q) - brute).abs() < 1e-12);
        }
    }

    #[test]
    fn stl_and_ply_have_their_declared_sizes() {
        let grid = Grid { origin: [0.0; 3], spacing: [0.5; 3], dims: [12, 12, 12] };
        let mesh = isosurface(&grid, &sphere(&grid, [3.0, 3.0, 3.0], 2.0), 127.5, None);
        let dir = std::env::temp_dir().join(format!("sonotrack-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        mesh.write_stl(&dir.join("s.stl"), ReferenceSpace::Ras).unwrap();
        mesh.write_ply(&dir.join("s.ply"), ReferenceSpace::Ras).unwrap();
        let n = mesh.triangles.len() as u64;
        assert!(n > 100);
        assert_eq!(std::fs::metadata(dir.join("s.stl")).unwrap().len(), 84 + 50 * n);
        let ply = std::fs::read(dir.join("s.ply")).unwrap();
        let header_end = ply.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        assert_eq!((ply.len() - header_end) as u64, 36 * n + 13 * n);
        // Written in LPS: the first vertex is the board's (RAS) with x and y negated, in both
        // files, and each header says so; from LPS coordinates the vertices go out as given.
        let stl = std::fs::read(dir.join("s.stl")).unwrap();
        let f = |b: &[u8], k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
        let v = mesh.triangles[0][0];
        assert_eq!([f(&stl[96..], 0), f(&stl[96..], 1), f(&stl[96..], 2)], [-v[0], -v[1], v[2]]);
        assert_eq!([f(&ply[header_end..], 0), f(&ply[header_end..], 1), f(&ply[header_end..], 2)], [-v[0], -v[1], v[2]]);
        assert!(stl.starts_with(STL_HEADER.as_bytes()) && !stl.starts_with(b"solid"));
        assert!(String::from_utf8_lossy(&ply[..header_end]).contains("\ncomment SPACE=LPS\n"));
        mesh.write_stl(&dir.join("l.stl"), ReferenceSpace::Lps).unwrap();
        let lps = std::fs::read(dir.join("l.stl")).unwrap();
        assert_eq!([f(&lps[96..], 0), f(&lps[96..], 1), f(&lps[96..], 2)], v);
        // The normal of a flipped triangle is the flipped normal (a rotation keeps the winding).
        let (a, b, c) = (mesh.triangles[0][0], mesh.triangles[0][1], mesh.triangles[0][2]);
        let (u, w) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
        let n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let written = [f(&stl[84..], 0), f(&stl[84..], 1), f(&stl[84..], 2)];
        for (got, want) in written.iter().zip([-n[0] / len, -n[1] / len, n[2] / len]) {
            assert!((got - want).abs() < 1e-5, "{written:?} against {n:?}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
