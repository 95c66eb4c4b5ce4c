//! Compounding speed: input pixels per second and frames per second for nearest-neighbour and
//! trilinear MEAN compounding (no hole filling) on PLUS's spine phantom sequence (820x616, 0.5 mm)
//! and on a 30 s simulated session (256x256, 0.25 mm, true poses), with 1 and 2 threads, each
//! beside a plain single-threaded loop measured in the same run (one matrix product per pixel,
//! float accumulation, what a first C version would do). Medians of several runs. The live
//! volume (`sonotrack-host live`) is timed on the same frames: the same pixel loops into bricks.
//! Trilinear is timed in our arithmetic and in PLUS's (`Optimization="FULL"`: fixed point and its
//! running mean), and each PLUS regression device set in testdata is reconstructed whole, timed
//! and compared voxel by voxel with PLUS's own volume (the parity of each configuration).
//!
//! Memory: the heap's peak while compounding (counted by this program's allocator), against the
//! 8-bit volume it makes. The frames are the caller's and are not counted.
//!
//! `cargo bench -p sonotrack-host --bench compounding -- [--session S.mcap] [--runs 5] [--only plus|session]`

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::Parser;
use nalgebra::{Matrix4, Vector4};
use sonotrack_host::compound::{compound_volume, grid_around, Clip, Frame, Grid, Positions};
use sonotrack_host::live::LiveVolume;
use sonotrack_host::plus::{resolve, Compounding, Interpolation, PlusConfig, TrackedSequence};
use sonotrack_shared::stats::median;

#[derive(Parser)]
struct Args {
    /// A 30 s session (default: bench_out/v1/s_301.mcap, simulated when missing).
    #[arg(long)]
    session: Option<PathBuf>,
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Only PLUS's sequence (`plus`) or only the session (`session`); both by default.
    #[arg(long)]
    only: Option<Only>,
    #[arg(long, hide = true)]
    bench: bool,
}

/// The system allocator, counting the bytes it holds and their peak.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn held(change: isize) {
    let now = (HELD.fetch_add(change as usize, Ordering::Relaxed) as isize + change) as usize;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call goes to the system allocator unchanged; only the counters are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        held(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        held(layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        held(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        held(new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The heap's peak above what it held at the start, while `work` runs.
fn peak_bytes<T>(work: impl FnOnce() -> T) -> (T, usize) {
    let start = HELD.load(Ordering::Relaxed);
    PEAK.store(start, Ordering::Relaxed);
    let out = work();
    (out, PEAK.load(Ordering::Relaxed) - start)
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum Only {
    Plus,
    Session,
}

/// The anchor: per pixel a full matrix product, per voxel float sums, no stepping, one thread.
fn plain_loop(grid: &Grid, frames: &[Frame], interpolation: Interpolation) -> (Vec<f32>, Vec<f32>) {
    let mut sums = vec![0f32; grid.voxels()];
    let mut weights = vec![0f32; grid.voxels()];
    let [nx, ny, nz] = grid.dims;
    for f in frames {
        let mut to_index = Matrix4::identity();
        for a in 0..3 {
            to_index[(a, a)] = 1.0 / grid.spacing[a];
            to_index[(a, 3)] = -grid.origin[a] / grid.spacing[a];
        }
        let m = to_index * f.t_reference_pixel;
        for y in 0..f.height {
            for x in 0..f.width {
                let p = m * Vector4::new(x as f64, y as f64, 0.0, 1.0);
                let v = f.pixels[y * f.width + x] as f32;
                match interpolation {
                    Interpolation::NearestNeighbor => {
                        let (i, j, k) = ((p[0] + 0.5).floor(), (p[1] + 0.5).floor(), (p[2] + 0.5).floor());
                        if i >= 0.0 && j >= 0.0 && k >= 0.0 && (i as usize) < nx && (j as usize) < ny && (k as usize) < nz {
                            let at = (k as usize * ny + j as usize) * nx + i as usize;
                            sums[at] += v;
                            weights[at] += 1.0;
                        }
                    }
                    Interpolation::Linear => {
                        let b = [p[0].floor(), p[1].floor(), p[2].floor()];
                        let fr = [(p[0] - b[0]) as f32, (p[1] - b[1]) as f32, (p[2] - b[2]) as f32];
                        for c in 0..8 {
                            let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
                            let (i, j, k) = (b[0] + o[0] as f64, b[1] + o[1] as f64, b[2] + o[2] as f64);
                            if i >= 0.0 && j >= 0.0 && k >= 0.0 && (i as usize) < nx && (j as usize) < ny && (k as usize) < nz {
                                let w: f32 = (0..3).map(|a| if o[a] == 1 { fr[a] } else { 1.0 - fr[a] }).product();
                                let at = (k as usize * ny + j as usize) * nx + i as usize;
                                sums[at] += v * w;
                                weights[at] += w;
                            }
                        }
                    }
                }
            }
        }
    }
    (sums, weights)
}

fn bench(name: &str, grid: &Grid, frames: &[Frame], clip: &Clip, runs: usize) {
    let pixels = frames.iter().map(|_| (clip.x1 - clip.x0 + 1) * (clip.y1 - clip.y0 + 1)).sum::<usize>() as f64;
    println!(
        "\n{name}: {} frames of {}x{}, grid {}x{}x{} at {} mm",
        frames.len(),
        frames[0].width,
        frames[0].height,
        grid.dims[0],
        grid.dims[1],
        grid.dims[2],
        grid.spacing[0]
    );
    println!("| interpolation | threads | ours M px/s | frames/s | plain loop M px/s (1 thread) | ratio |");
    println!("|---|---|---|---|---|---|");
    for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
        let plain = median(
            &(0..runs)
                .map(|_| {
                    let t = Instant::now();
                    std::hint::black_box(plain_loop(grid, frames, interpolation));
                    t.elapsed().as_secs_f64()
                })
                .collect::<Vec<f64>>(),
        );
        // Trilinear also in PLUS's own arithmetic (fixed point, its running mean), as
        // `reconstruct --plus-config` pastes with Optimization="FULL".
        let arithmetic: &[Positions] =
            if interpolation == Interpolation::Linear { &[Positions::Double, Positions::Fixed14] } else { &[Positions::Double] };
        for &positions in arithmetic {
            for threads in [1, 2] {
                let ours = median(
                    &(0..runs)
                        .map(|_| {
                            let t = Instant::now();
                            std::hint::black_box(compound_volume(grid, frames, clip, interpolation, Compounding::Mean, positions, threads));
                            t.elapsed().as_secs_f64()
                        })
                        .collect::<Vec<f64>>(),
                );
                let name = if positions == Positions::Fixed14 { "Linear, PLUS's arithmetic" } else { &format!("{interpolation:?}") };
                println!(
                    "| {name} | {threads} | {:.1} | {:.0} | {:.1} | {:.2} |",
                    pixels / ours / 1e6,
                    frames.len() as f64 / ours,
                    pixels / plain / 1e6,
                    plain / ours
                );
            }
        }
        // The live volume: the same pixel loops into bricks, a frame at a time as it comes,
        // every pixel of the frame (no clip); the plain loop's rate is for the clipped pixels.
        let live = median(
            &(0..runs)
                .map(|_| {
                    let t = Instant::now();
                    let mut volume = LiveVolume::new(grid.spacing[0], interpolation);
                    for f in frames {
                        volume.add(f).unwrap();
                    }
                    std::hint::black_box(&volume);
                    t.elapsed().as_secs_f64()
                })
                .collect::<Vec<f64>>(),
        );
        let live_pixels = frames.iter().map(|f| f.width * f.height).sum::<usize>() as f64;
        println!(
            "| {interpolation:?} | live, 1 | {:.1} | {:.0} | {:.1} | {:.2} |",
            live_pixels / live / 1e6,
            frames.len() as f64 / live,
            pixels / plain / 1e6,
            (live_pixels / live) / (pixels / plain)
        );
    }
    let mib = |b: usize| b as f64 / (1 << 20) as f64;
    let frame = frames[0].width * frames[0].height;
    println!("\nmemory: the 8-bit volume is {:.2} MiB, a frame {:.2} MiB", mib(grid.voxels()), mib(frame));
    println!("| interpolation | threads | heap peak while compounding MiB | x the volume |");
    println!("|---|---|---|---|");
    for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
        for threads in [1, 2] {
            let (volume, peak) =
                peak_bytes(|| compound_volume(grid, frames, clip, interpolation, Compounding::Mean, Positions::Double, threads));
            drop(volume);
            println!("| {interpolation:?} | {threads} | {:.2} | {:.2} |", mib(peak), peak as f64 / grid.voxels() as f64);
        }
    }
}

fn main() {
    std::env::set_current_dir("..").unwrap();
    let args = Args::parse();
    if args.only != Some(Only::Session) {
        bench_plus(args.runs);
        bench_plus_parity(args.runs);
    }
    if args.only != Some(Only::Plus) {
        bench_session(args.session, args.runs);
    }
}

fn bench_plus(runs: usize) {
    let plus = PathBuf::from("testdata/plus");
    let config = PlusConfig::read(&plus.join("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")).unwrap();
    let seq = TrackedSequence::read(&plus.join("SpinePhantomFreehand.igs.mha")).unwrap();
    let r = &config.reconstruction;
    let frames: Vec<Frame> = seq
        .frames
        .iter()
        .enumerate()
        .filter_map(|(k, f)| {
            resolve(&r.image_frame, &r.reference_frame, &config.transforms, &f.transforms).map(|m| Frame {
                pixels: seq.frame_pixels(k),
                width: seq.width,
                height: seq.height,
                t_reference_pixel: m,
            })
        })
        .collect();
    let clip = Clip::from_rectangle(r.clip_origin, r.clip_size, seq.width, seq.height);
    let grid = grid_around(&frames, &clip, r.spacing_mm).unwrap();
    bench("PLUS SpinePhantomFreehand", &grid, &frames, &clip, runs);
    // The whole reconstruction as PLUS's device set asks it (with its STICK hole filling).
    for threads in [1, 2] {
        let (out, peak) = peak_bytes(|| sonotrack_host::reconstruct::compound(&frames, r, threads).unwrap());
        println!(
            "| {:?} + {} hole filling (the device set) | {threads} | {:.2} | {:.2} |",
            r.interpolation,
            r.fill_holes.len(),
            peak as f64 / (1 << 20) as f64,
            peak as f64 / out.grid.voxels() as f64
        );
    }
}

/// Each of PLUS's regression device sets the spine sequence serves, reconstructed as
/// `reconstruct --plus-config` does (hole filling included), timed, and compared voxel by voxel
/// with PLUS's own output.
fn bench_plus_parity(runs: usize) {
    let sequence = TrackedSequence::read(&PathBuf::from("testdata/plus/SpinePhantomFreehand.igs.mha")).unwrap();
    let pixels = (sequence.width * sequence.height * sequence.frames.len()) as f64;
    println!("\nPLUS parity: each device set against PLUS's own volume (median of {runs}; input pixels before the clip)");
    println!("| device set | interpolation, compounding | 1 thread M px/s | 2 threads M px/s | voxels equal | within 2 |");
    println!("|---|---|---|---|---|---|");
    for (config, reference) in [
        ("plus/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml", "plus/vtkVolumeReconstructorTestNNMEANvolumeRef.mha"),
        ("plus/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml", "plus/vtkVolumeReconstructorTestLNMAXIvolumeRef.mha"),
        ("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_LN_MEAN.xml", "igsio/VolumeReconstructorTestLNMEANvolumeRef.mha"),
        ("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_NN_LATE.xml", "igsio/VolumeReconstructorTestNNLATEvolumeRef.mha"),
    ] {
        let device_set = PlusConfig::read(&PathBuf::from("testdata").join(config)).unwrap();
        let expected = sonotrack_host::metaimage::MetaImage::read(&PathBuf::from("testdata").join(reference)).unwrap();
        let rate = |threads: usize| {
            let t = median(
                &(0..runs)
                    .map(|_| {
                        let t = Instant::now();
                        std::hint::black_box(sonotrack_host::reconstruct::reconstruct(&sequence, &device_set, threads).unwrap());
                        t.elapsed().as_secs_f64()
                    })
                    .collect::<Vec<f64>>(),
            );
            pixels / t / 1e6
        };
        let (one, two) = (rate(1), rate(2));
        let ours = sonotrack_host::reconstruct::reconstruct(&sequence, &device_set, 2).unwrap();
        assert_eq!(ours.grid.dims, expected.dims, "{config}");
        let n = ours.values.len() as f64;
        let equal = ours.values.iter().zip(&expected.data).filter(|(a, b)| a == b).count() as f64;
        let within = ours.values.iter().zip(&expected.data).filter(|(a, b)| a.abs_diff(**b) <= 2).count() as f64;
        let r = &device_set.reconstruction;
        println!(
            "| {} | {:?}, {:?} | {one:.1} | {two:.1} | {:.3} % | {:.3} % |",
            config.rsplit('/').next().unwrap(),
            r.interpolation,
            r.compounding,
            100.0 * equal / n,
            100.0 * within / n
        );
    }
}

fn bench_session(session: Option<PathBuf>, runs: usize) {
    let session_path = session.unwrap_or_else(|| PathBuf::from("bench_out/v1/s_301.mcap"));
    let session_path = if session_path.exists() {
        session_path
    } else {
        let p = std::env::temp_dir().join("sonotrack-bench-compounding.mcap");
        eprintln!("simulating a 30 s session into {}", p.display());
        let cfg = sonotrack_hil_tests::schedule::SimConfig::new(sonotrack_hil_tests::motion::Pattern::S, 3, 30.0);
        sonotrack_hil_tests::session::simulate(&cfg, &p, None).unwrap();
        p
    };
    let session = sonotrack_shared::session::Session::open(&session_path).unwrap();
    let sf = sonotrack_host::session::session_frames(&session, sonotrack_host::session::PoseSource::GroundTruth).unwrap();
    let frames = sf.frames();
    let clip = Clip::from_rectangle([0, 0], [0, 0], sf.width, sf.height);
    let grid = grid_around(&frames, &clip, [0.25; 3]).unwrap();
    bench(&format!("simulated session {}", session_path.display()), &grid, &frames, &clip, runs);
}
