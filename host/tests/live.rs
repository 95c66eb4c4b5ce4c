//! `sonotrack-host live` against an OpenIGTLink server in the test, streaming a simulated
//! session's US frames with their true poses as the edge does (IMAGE placed by ImageToReference,
//! TRANSFORMs and STATUS between them) at 30 frames/s: every frame is compounded, the lag stays
//! under 100 ms, a snapshot is written on SIGUSR1 while the stream goes on, a damaged message is
//! skipped and counted, a message cut off ends the stream without losing the volume, and the
//! final volume is the one the library compounds from the same frames.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_host::compound::Frame;
use sonotrack_host::live::LiveVolume;
use sonotrack_host::plus::Interpolation;
use sonotrack_host::session::{session_frames, PoseSource};
use sonotrack_shared::igtl;
use sonotrack_shared::session::Session;

/// A simulated session's US frames with their true poses and pixel spacing, and `live` started
/// with `args` (and `--out DIR/live`) against a server in the test, connected to it.
struct Live {
    dir: std::path::PathBuf,
    out: std::path::PathBuf,
    sf: sonotrack_host::session::SessionFrames,
    spacing: [f64; 2],
    client: std::process::Child,
    socket: std::net::TcpStream,
}

fn start_live(name: &str, config: SimConfig, args: &[&str]) -> Live {
    let dir = std::env::temp_dir().join(format!("sonotrack-live-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("session.mcap");
    simulate(&config, &input, None).unwrap();
    let session = Session::open(&input).unwrap();
    let spacing = session.calibration().unwrap().ultrasound.pixel_spacing_mm;
    let sf = session_frames(&session, PoseSource::GroundTruth).unwrap();
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let out = dir.join("live");
    let client = Command::new(env!("CARGO_BIN_EXE_sonotrack-host"))
        .args(["live", "--connect", &format!("127.0.0.1:{port}"), "--spacing", "0.3"])
        .args(args)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let (socket, _) = listener.accept().unwrap();
    Live { dir, out, sf, spacing, client, socket }
}

#[test]
fn live_compounds_a_30_fps_stream_with_snapshots_on_request() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let Live { dir, out, sf, spacing, mut client, mut socket } = start_live("stream", SimConfig::new(Pattern::C, 7, 3.0), &[]);
    assert!(sf.pixels.len() > 80);
    let begun = Instant::now();
    let mut id = 0;
    for (k, (pixels, pose)) in sf.pixels.iter().zip(&sf.t_board_image).enumerate() {
        // The recorded pace: one frame every 33 ms.
        let due = Duration::from_micros(33_333 * k as u64);
        if let Some(wait) = due.checked_sub(begun.elapsed()) {
            std::thread::sleep(wait);
        }
        let t = k as i64 * 33_333_333;
        let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels, spacing_mm: spacing };
        id += 3;
        socket.write_all(&igtl::status("Tracking", t, id, 1, "OK", "tracking")).unwrap();
        socket.write_all(&igtl::transform("ImageToReference", t, id + 1, pose)).unwrap();
        socket.write_all(&igtl::image("Image_Reference", t, id + 2, &frame, pose)).unwrap();
        if k == sf.pixels.len() / 2 {
            // SAFETY: kill only signals the process this test started.
            unsafe { libc::kill(client.id() as i32, libc::SIGUSR1) };
        }
    }
    // A damaged message (its CRC fails) is skipped and counted; a message cut off by the end of
    // the stream ends it; the volume so far is still written.
    let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels: &sf.pixels[0], spacing_mm: spacing };
    let mut damaged = igtl::image("Image_Reference", 0, id + 3, &frame, &sf.t_board_image[0]);
    damaged[igtl::HEADER_SIZE + 100] ^= 0x55;
    socket.write_all(&damaged).unwrap();
    socket.write_all(&damaged[..igtl::HEADER_SIZE + 10]).unwrap();
    drop(socket);
    let waited = Instant::now();
    let status = client.wait().unwrap();
    assert!(status.success());
    assert!(waited.elapsed() < Duration::from_secs(3), "the final volume came {:?} after the stream ended", waited.elapsed());
    let mut printed = String::new();
    std::io::Read::read_to_string(client.stdout.as_mut().unwrap(), &mut printed).unwrap();
    println!("{printed}");
    assert!(printed.contains(&format!("{} frames compounded (1 skipped)", sf.pixels.len())), "{printed}");
    let p99: f64 = printed.split("p99 ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(p99 < 100.0, "lag p99 {p99} ms");
    assert!(out.join("snapshot-000.nrrd").exists(), "a snapshot on SIGUSR1");

    // The same frames through the library, as the IMAGE messages carry them (f32 matrices).
    let mut expected = LiveVolume::new(0.3, Interpolation::Linear);
    for (pixels, pose) in sf.pixels.iter().zip(&sf.t_board_image) {
        let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels, spacing_mm: spacing };
        let m = igtl::image("x", 0, 0, &frame, pose);
        let header: [u8; igtl::HEADER_SIZE] = m[..igtl::HEADER_SIZE].try_into().unwrap();
        let back = igtl::parse_image(&header, &m[igtl::HEADER_SIZE..]).unwrap();
        let t = nalgebra::Matrix4::from_fn(|r, c| back.t_reference_pixel[r][c]);
        expected.add(&Frame { pixels: &back.pixels, width: back.width, height: back.height, t_reference_pixel: t }).unwrap();
    }
    let (g, values) = expected.snapshot().unwrap();
    let file = std::fs::read(out.join("volume.nrrd")).unwrap();
    let header_end = file.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    let header = String::from_utf8_lossy(&file[..header_end]);
    assert!(header.contains(&format!("sizes: {} {} {}", g.dims[0], g.dims[1], g.dims[2])), "{header}");
    assert!(file[header_end..] == values[..], "the live volume is the library's");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn live_can_place_frames_by_their_image_to_reference_transform() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let Live { dir, out, sf, spacing, client, mut socket } =
        start_live("transform", SimConfig::new(Pattern::Linear, 9, 2.0), &["--placement", "transform"]);
    let mut expected = LiveVolume::new(0.3, Interpolation::Linear);
    for (k, (pixels, pose)) in sf.pixels.iter().zip(&sf.t_board_image).enumerate() {
        let t = k as i64 * 33_333_333;
        let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels, spacing_mm: spacing };
        // Every other frame's IMAGE has no TRANSFORM of its own instant: it cannot be placed.
        if k % 2 == 0 {
            socket.write_all(&igtl::transform("ImageToReference", t, 3 * k as u32, pose)).unwrap();
            let m = igtl::image("x", 0, 0, &frame, pose);
            let header: [u8; igtl::HEADER_SIZE] = m[..igtl::HEADER_SIZE].try_into().unwrap();
            let back = igtl::parse_image(&header, &m[igtl::HEADER_SIZE..]).unwrap();
            let placed = nalgebra::Matrix4::from_fn(|r, c| back.t_reference_pixel[r][c]);
            expected.add(&Frame { pixels: &back.pixels, width: back.width, height: back.height, t_reference_pixel: placed }).unwrap();
        }
        socket.write_all(&igtl::image("Image_Reference", t, 3 * k as u32 + 1, &frame, pose)).unwrap();
    }
    drop(socket);
    let o = client.wait_with_output().unwrap();
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    let n = sf.pixels.len();
    assert!(printed.contains(&format!("{} frames compounded ({} skipped)", n.div_ceil(2), n / 2)), "{printed}");
    // Placed by the TRANSFORM, the frames land where their IMAGE matrices put them (to the f32
    // rounding of the two messages).
    let (g, values) = expected.snapshot().unwrap();
    let file = std::fs::read(out.join("volume.nrrd")).unwrap();
    let header_end = file.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    assert!(String::from_utf8_lossy(&file[..header_end]).contains(&format!("sizes: {} {} {}", g.dims[0], g.dims[1], g.dims[2])));
    let got = &file[header_end..];
    let close = got.iter().zip(&values).filter(|(a, b)| (**a as i32 - **b as i32).abs() <= 1).count();
    assert!(close as f64 >= 0.999 * values.len() as f64, "{close} of {} voxels within a grey level", values.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn live_can_place_frames_by_the_serial_pose_link() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    use serialport::SerialPort;
    use sonotrack_shared::wire::{encode, ImagePose, Message};
    // The holder's end of the serial link is a real pseudo-terminal; `live` opens the other end
    // before it connects.
    let (mut line, other_end) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let port = other_end.name().expect("the pty's path");
    let Live { dir, out, sf, spacing, client, mut socket } =
        start_live("serial", SimConfig::new(Pattern::Linear, 11, 2.0), &["--placement", "serial", "--serial", &port]);
    let mut expected = LiveVolume::new(0.3, Interpolation::Linear);
    let (mut invalid, mut missing) = (0, 0);
    for (k, (pixels, pose)) in sf.pixels.iter().zip(&sf.t_board_image).enumerate() {
        let t = 1_000_000_000 + k as i64 * 33_333_333;
        let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels, spacing_mm: spacing };
        // Every seventh pose is marked invalid by the edge; frame 10's pose is lost.
        let valid = k % 7 != 3;
        let wire = ImagePose::new(k as u32, t, valid.then_some(pose));
        let image = igtl::image("Image_Reference", t, k as u32, &frame, pose);
        // The pose before its IMAGE, or after it.
        let pose_first = k % 2 == 0;
        if pose_first && k != 10 {
            line.write_all(&encode(&Message::ImagePose(wire))).unwrap();
        }
        socket.write_all(&image).unwrap();
        if !pose_first && k != 10 {
            std::thread::sleep(Duration::from_millis(2));
            line.write_all(&encode(&Message::ImagePose(wire))).unwrap();
        }
        if k == 20 {
            // Line noise between two frames.
            line.write_all(&[0x13, 0x00, 0xFF, 0x7E, 0x00, 0x00, 0x42, 0x99]).unwrap();
        }
        if k == 10 {
            missing += 1;
        } else if !valid {
            invalid += 1;
        } else {
            // Placed by the pose as the wire carries it (f32), scaled by the IMAGE's spacing.
            let header: [u8; igtl::HEADER_SIZE] = image[..igtl::HEADER_SIZE].try_into().unwrap();
            let back = igtl::parse_image(&header, &image[igtl::HEADER_SIZE..]).unwrap();
            let m = nalgebra::Matrix4::from_fn(|r, c| back.t_reference_pixel[r][c]);
            let (sx, sy) = (m.fixed_view::<3, 1>(0, 0).norm(), m.fixed_view::<3, 1>(0, 1).norm());
            let placed = wire.t_board_image().unwrap().to_homogeneous()
                * nalgebra::Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(sx, sy, 1.0));
            expected.add(&Frame { pixels: &back.pixels, width: back.width, height: back.height, t_reference_pixel: placed }).unwrap();
        }
        std::thread::sleep(Duration::from_millis(3));
    }
    line.flush().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    drop(socket);
    let o = client.wait_with_output().unwrap();
    let printed = String::from_utf8_lossy(&o.stdout);
    println!("{printed}");
    assert!(o.status.success());
    let n = sf.pixels.len();
    assert!(printed.contains(&format!("{} frames compounded ({} skipped)", n - invalid - missing, invalid + missing)), "{printed}");
    assert!(printed.contains(&format!("{invalid} frames with an invalid pose, 1 with none")), "{printed}");
    let damaged: usize = printed.split("messages, ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(damaged >= 1, "the line noise is counted: {printed}");
    let (g, values) = expected.snapshot().unwrap();
    let file = std::fs::read(out.join("volume.nrrd")).unwrap();
    let header_end = file.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    assert!(String::from_utf8_lossy(&file[..header_end]).contains(&format!("sizes: {} {} {}", g.dims[0], g.dims[1], g.dims[2])));
    assert!(file[header_end..] == values[..], "placed by the serial poses, the volume is the library's");
    drop(other_end);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn live_names_a_serial_placement_it_cannot_take() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let bin = env!("CARGO_BIN_EXE_sonotrack-host");
    let out = std::env::temp_dir().join(format!("sonotrack-live-bad-{}", std::process::id()));
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(["live", "--connect", "127.0.0.1:1", "--out"]).arg(&out).args(args).output().unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let e = run(&["--placement", "serial"]);
    assert!(e.contains("--serial"), "{e}");
    let e = run(&["--placement", "image", "--serial", "/dev/ttyACM0"]);
    assert!(e.contains("--placement serial"), "{e}");
    let e = run(&["--placement", "serial", "--serial", "/dev/sonotrack-no-such-port"]);
    assert!(e.contains("serial port /dev/sonotrack-no-such-port"), "{e}");
    std::fs::remove_dir_all(&out).ok();
}

/// `live --spacing S --out DIR/live` against a server in the test that sends what the test
/// writes to the socket: (DIR, the server's address, live, the socket).
fn live_against_a_peer(name: &str, spacing: &str) -> (std::path::PathBuf, String, std::process::Child, std::net::TcpStream) {
    let dir = std::env::temp_dir().join(format!("sonotrack-live-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let peer = listener.local_addr().unwrap().to_string();
    let client = Command::new(env!("CARGO_BIN_EXE_sonotrack-host"))
        .args(["live", "--connect", &peer, "--spacing", spacing, "--out"])
        .arg(dir.join("live"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (socket, _) = listener.accept().unwrap();
    (dir, peer, client, socket)
}

#[test]
fn a_peer_claiming_a_body_past_the_limit_ends_the_stream_named_and_keeps_the_volume() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let (dir, peer, mut client, mut socket) = live_against_a_peer("claims", "0.5");
    let pixels = vec![120u8; 32 * 24];
    let frame = igtl::ImageFrame { width: 32, height: 24, pixels: &pixels, spacing_mm: [0.2, 0.2] };
    for k in 0..3 {
        let pose = nalgebra::Isometry3::translation(0.0, 0.0, k as f64);
        socket.write_all(&igtl::image("Image_Reference", k * 33_333_333, k as u32, &frame, &pose)).unwrap();
    }
    // A header claiming a 1 TiB body, the socket left open: the client reads no further.
    let mut header = igtl::image("Image_Reference", 0, 9, &frame, &nalgebra::Isometry3::identity())[..igtl::HEADER_SIZE].to_vec();
    header[42..50].copy_from_slice(&(1u64 << 40).to_be_bytes());
    socket.write_all(&header).unwrap();
    let waited = Instant::now();
    let status = loop {
        if let Some(s) = client.try_wait().unwrap() {
            break s;
        }
        assert!(waited.elapsed() < Duration::from_secs(20), "live still waits for the body its peer claimed");
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = client.wait_with_output().unwrap();
    let (printed, said) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(status.success(), "{said}");
    assert!(said.contains(&peer) && said.contains("1099511627776"), "the peer and its claim are named: {said}");
    assert!(printed.contains("3 frames compounded"), "{printed}");
    assert!(dir.join("live/volume.nrrd").exists(), "the volume so far is written");
    drop(socket);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn live_on_plus_s_output_origin_and_extent_keeps_that_grid() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    // The grid: the lower half (in z) of the scan's bounds, so that frames cross its face.
    let config = SimConfig::new(Pattern::Linear, 9, 2.0);
    let probe = std::env::temp_dir().join(format!("sonotrack-live-grid-probe-{}.mcap", std::process::id()));
    simulate(&config, &probe, None).unwrap();
    let sf = session_frames(&Session::open(&probe).unwrap(), PoseSource::GroundTruth).unwrap();
    std::fs::remove_file(&probe).ok();
    let clip = sonotrack_host::compound::Clip::from_rectangle([0, 0], [0, 0], sf.width, sf.height);
    let bounds = sonotrack_host::compound::grid_around(&sf.frames(), &clip, [0.3; 3]).unwrap();
    let origin = bounds.origin.map(|o| format!("{o}"));
    let extent = [0, bounds.dims[0] - 1, 0, bounds.dims[1] - 1, 0, bounds.dims[2] / 2].map(|e| e.to_string());
    let mut args: Vec<&str> = vec!["--output-origin"];
    args.extend(origin.iter().map(|s| s.as_str()));
    args.push("--output-extent");
    args.extend(extent.iter().map(|s| s.as_str()));
    let Live { dir, out, sf, spacing, client, mut socket } = start_live("grid", config, &args);
    let grid = sonotrack_host::live::plus_output_grid(
        bounds.origin,
        [0, bounds.dims[0] as i64 - 1, 0, bounds.dims[1] as i64 - 1, 0, bounds.dims[2] as i64 / 2],
        [0.3; 3],
    )
    .unwrap();
    let mut expected = LiveVolume::on_grid(grid, Interpolation::Linear);
    for (k, (pixels, pose)) in sf.pixels.iter().zip(&sf.t_board_image).enumerate() {
        let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels, spacing_mm: spacing };
        let m = igtl::image("Image_Reference", k as i64 * 33_333_333, k as u32, &frame, pose);
        socket.write_all(&m).unwrap();
        let header: [u8; igtl::HEADER_SIZE] = m[..igtl::HEADER_SIZE].try_into().unwrap();
        let back = igtl::parse_image(&header, &m[igtl::HEADER_SIZE..]).unwrap();
        let t = nalgebra::Matrix4::from_fn(|r, c| back.t_reference_pixel[r][c]);
        expected.add(&Frame { pixels: &back.pixels, width: back.width, height: back.height, t_reference_pixel: t }).unwrap();
    }
    drop(socket);
    let o = client.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (g, values) = expected.snapshot().unwrap();
    assert_eq!(g, grid);
    let file = std::fs::read(out.join("volume.nrrd")).unwrap();
    let header_end = file.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    let header = String::from_utf8_lossy(&file[..header_end]);
    assert!(header.contains(&format!("sizes: {} {} {}", g.dims[0], g.dims[1], g.dims[2])), "{header}");
    assert!(file[header_end..] == values[..], "the live volume on the given grid is the library's");
    // Half the scan's depth: some of the frames' pixels fell outside and were left out.
    let reached = values.iter().filter(|&&v| v > 0).count();
    assert!(reached > 1000 && g.dims[2] < bounds.dims[2], "{reached}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_loop_that_falls_behind_drops_what_does_not_fit_counted_and_keeps_the_volume() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let (dir, _, client, mut socket) = live_against_a_peer("behind", "0.1");
    // 30 large frames (each some milliseconds of compounding), then 3000 small messages at
    // once: they come while the loop still compounds, and its queue holds 512.
    let pixels = vec![120u8; 1000 * 1000];
    let frame = igtl::ImageFrame { width: 1000, height: 1000, pixels: &pixels, spacing_mm: [0.1, 0.1] };
    for k in 0..30 {
        let pose = nalgebra::Isometry3::translation(0.0, 0.0, 0.05 * k as f64);
        socket.write_all(&igtl::image("Image_Reference", k * 33_333_333, k as u32, &frame, &pose)).unwrap();
    }
    for k in 0..3000u32 {
        socket.write_all(&igtl::status("Tracking", 0, 100 + k, 1, "OK", "tracking")).unwrap();
    }
    drop(socket);
    let out = client.wait_with_output().unwrap();
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let line = printed.lines().find(|l| l.contains("frames compounded")).unwrap();
    assert!(line.contains("30 frames compounded (0 skipped)"), "every frame before the flood: {line}");
    let dropped: u64 = line.split(" messages dropped").next().unwrap().rsplit(' ').next().unwrap().parse().unwrap();
    assert!(dropped > 1000 && dropped < 3000, "the flood past the queue dropped and counted: {line}");
    assert!(dir.join("live/volume.nrrd").exists());
    std::fs::remove_dir_all(&dir).ok();
}
