//! The serial pose link end to end over a real pseudo-terminal pair: the edge streams image poses
//! while a holder on the other end (the shared `no_std` decoder, as its firmware would run it)
//! sends record-button events back; line noise and a cable pulled mid-frame cost only the frames
//! they hit, and the damage is counted.

use std::io::Write;
use std::time::Duration;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serialport::SerialPort;
use sonotrack_edge::transport::serial::SerialLink;
use sonotrack_shared::wire::{encode, EventKind, FrameDecoder, HolderEvent, ImagePose, Message};

fn pose(seq: u32) -> ImagePose {
    let valid = !seq.is_multiple_of(17);
    let t = Isometry3::from_parts(
        Translation3::new(300.0 + seq as f64 * 0.1, 250.0, -60.0),
        UnitQuaternion::from_euler_angles(0.0, 0.1, seq as f64 * 0.001),
    );
    ImagePose::new(seq, 5_000_000_000 + seq as i64 * 33_333_333, valid.then_some(&t))
}

#[test]
fn poses_out_and_events_in_through_noise_and_a_cut_cable() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(120));
    let (mut edge_end, mut holder_end) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    edge_end.set_timeout(Duration::from_millis(20)).unwrap();
    holder_end.set_timeout(Duration::from_millis(20)).unwrap();

    // The holder: decodes what arrives, presses the record button three times, and stays on
    // the line until the edge is done.
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let holder_done = done.clone();
    let holder = std::thread::spawn(move || {
        let mut decoder = FrameDecoder::new();
        let mut poses = Vec::new();
        let mut buf = [0u8; 512];
        let mut pressed = 0;
        let begun = std::time::Instant::now();
        while begun.elapsed() < Duration::from_secs(20) {
            match std::io::Read::read(&mut holder_end, &mut buf) {
                Ok(n) if n > 0 => {
                    for &b in &buf[..n] {
                        if let Some(Ok(Message::ImagePose(p))) = decoder.push(b) {
                            poses.push(p);
                        }
                    }
                }
                // Nothing more on the line: stop once the edge has finished sending.
                _ if holder_done.load(std::sync::atomic::Ordering::Relaxed) => break,
                _ => {}
            }
            if pressed < 3 && poses.len() > 40 * (pressed + 1) {
                pressed += 1;
                let e = Message::HolderEvent(HolderEvent { sequence: pressed as u32, kind: EventKind::RecordButton });
                holder_end.write_all(&encode(&e)).unwrap();
            }
        }
        (poses, decoder.stats)
    });

    let mut link = SerialLink::new(edge_end, "pty");
    let mut events = Vec::new();
    for seq in 1..=200u32 {
        if seq == 60 {
            // Line noise between two frames, zeros and all.
            link.port_mut().write_all(&[0x13, 0x00, 0xFF, 0x7E, 0x00, 0x00, 0x42, 0x99]).unwrap();
        }
        if seq == 120 {
            // The cable pulled out mid-frame and plugged back in: half of frame 120 is lost.
            let f = encode(&Message::ImagePose(pose(seq)));
            link.port_mut().write_all(&f[..f.len() / 2]).unwrap();
            continue;
        }
        link.send_pose(&pose(seq)).unwrap();
        if seq % 10 == 0 {
            events.extend(link.events().unwrap());
        }
        std::thread::sleep(Duration::from_micros(300));
    }
    let begun = std::time::Instant::now();
    while events.len() < 3 && begun.elapsed() < Duration::from_secs(10) {
        events.extend(link.events().unwrap());
    }
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    let (poses, stats) = holder.join().unwrap();

    let expected: Vec<ImagePose> = (1..=200).filter(|&s| s != 120).map(pose).collect();
    assert_eq!(poses.len(), 199, "every frame but the cut one");
    assert_eq!(poses, expected, "in order, bit for bit");
    assert!(poses.iter().filter(|p| !p.valid).all(|p| p.t_board_image().is_none()));
    assert_eq!(stats.messages, 199);
    // The noise made two damaged frames (a zero splits it), the cut one more.
    assert!(stats.damaged() >= 3, "{stats:?}");
    assert!(stats.bytes_discarded >= 6, "{stats:?}");
    assert_eq!(events, (1..=3).map(|s| HolderEvent { sequence: s, kind: EventKind::RecordButton }).collect::<Vec<_>>());
    assert_eq!(link.stats().damaged(), 0, "nothing damaged on the way back");
}

#[test]
fn a_port_that_does_not_exist_is_named() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(120));
    let err = sonotrack_edge::transport::serial::open_port(std::path::Path::new("/dev/no-such-tty"), 115_200, Duration::from_millis(10))
        .err()
        .expect("no such port");
    assert!(err.to_string().contains("/dev/no-such-tty"), "{err}");
}

#[test]
fn a_holder_that_stops_reading_times_writes_out_and_the_link_goes_on_when_it_reads_again() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(120));
    let (mut edge_end, mut holder_end) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    edge_end.set_timeout(Duration::from_millis(5)).unwrap();
    holder_end.set_timeout(Duration::from_millis(20)).unwrap();
    let mut link = SerialLink::new(edge_end, "pty");
    // Nobody reads: the terminal's buffer fills and a write times out, named as such.
    let mut sent = 0;
    let stalled = loop {
        match link.send_pose(&pose(sent)) {
            Ok(()) => sent += 1,
            Err(e) => break e,
        }
        assert!(sent < 1_000_000, "the terminal never filled");
    };
    assert!(stalled.is_write_timeout(), "{stalled}");
    assert!(stalled.to_string().contains("pty"), "{stalled}");
    // The holder reads again: the link sends, and the holder decodes what follows whole.
    let mut decoder = FrameDecoder::new();
    let mut buf = [0u8; 4096];
    let mut drain = |decoder: &mut FrameDecoder| {
        let mut got = Vec::new();
        while let Ok(n) = std::io::Read::read(&mut holder_end, &mut buf) {
            if n == 0 {
                break;
            }
            got.extend(buf[..n].iter().filter_map(|&b| decoder.push(b)).filter_map(Result::ok));
        }
        got
    };
    let before = drain(&mut decoder);
    assert!(before.len() as u32 + 1 >= sent, "{} of {sent} poses came before the stall", before.len());
    for k in 0..5 {
        link.send_pose(&pose(10_000 + k)).expect("the link works again");
    }
    let after = drain(&mut decoder);
    let last: Vec<u32> = after.iter().filter_map(|m| if let Message::ImagePose(p) = m { Some(p.sequence) } else { None }).collect();
    assert_eq!(&last[last.len() - 5..], &[10_000, 10_001, 10_002, 10_003, 10_004], "{last:?}");
}
