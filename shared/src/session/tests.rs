use super::msgs::*;
use super::*;
use crate::se3::from_report_vector;
use std::io::Cursor;
use std::path::PathBuf;

/// A file of the repository's test data (testdata/, beside this crate).
fn testdata(rel: &str) -> PathBuf {
    std::env::current_dir().unwrap().join("../testdata").join(rel)
}

/// A session of `seconds` seconds with a pose at 100 Hz and a small image at 10 Hz.
fn sample_session(seconds: i64) -> Vec<u8> {
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), "mem.mcap").unwrap();
    w.attach(CALIBRATION_ATTACHMENT, "application/toml", b"[board]\n", 0).unwrap();
    let start = 1_000_000_000_000;
    for i in 0..seconds * 100 {
        let t = start + i * 10_000_000;
        let pose = from_report_vector(&[i as f64, 2.0, 3.0, 0.0, 0.0, i as f64 * 0.1]);
        w.write(topics::GT_PROBE_POSE, &PoseStamped { header: Header::new(t, "board"), pose }, t, t, None).unwrap();
        if i % 10 == 0 {
            let img = Image::mono8(Header::new(t, "us_image"), 16, 8, vec![(i % 251) as u8; 128]);
            w.write(topics::US_IMAGE, &img, t + 5_000_000, t, Some(i as u32 / 10)).unwrap();
        }
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn written_sessions_read_back() {
    let bytes = sample_session(3);
    let report = Session::read_recovering(&bytes, "mem.mcap");
    assert!(report.damage.is_none(), "{:?}", report.damage);
    let s = report.session;
    assert_eq!(s.profile, "ros2");
    assert_eq!(s.topic_counts()[topics::GT_PROBE_POSE], 300);
    assert_eq!(s.topic_counts()[topics::US_IMAGE], 30);
    let poses = s.decode::<PoseStamped>(topics::GT_PROBE_POSE).unwrap();
    assert_eq!(poses[7].1.header.stamp, 1_000_070_000_000);
    assert!((poses[7].1.pose.translation.x - 7.0).abs() < 1e-9);
    let imgs = s.decode::<Image>(topics::US_IMAGE).unwrap();
    assert_eq!(imgs[3].0.sequence, 3);
    assert_eq!(imgs[3].1.data, vec![30u8; 128]);
    let ch = s.channel_by_topic(topics::US_IMAGE).unwrap();
    assert_eq!(ch.schema_name, "sensor_msgs/msg/Image");
    assert_eq!(ch.schema_encoding, "ros2msg");
    assert!(ch.metadata["offered_qos_profiles"].contains("reliability: 1"));
    assert_eq!(s.attachment(CALIBRATION_ATTACHMENT).unwrap().data, b"[board]\n");
    // The wrong type for a topic is an error naming it.
    let e = s.decode::<Image>(topics::GT_PROBE_POSE).unwrap_err().to_string();
    assert!(e.contains(topics::GT_PROBE_POSE) && e.contains("PoseStamped"), "{e}");
    assert!(s.decode::<Image>("/nope").unwrap_err().to_string().contains("/nope"));
}

#[test]
fn the_python_reference_readers_accept_our_files() {
    let dir = std::env::temp_dir().join(format!("sonotrack-session-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("all_types.mcap");
    let mut w = SessionWriter::create(&path).unwrap();
    let h = |t| Header::new(t, "board");
    let pose = from_report_vector(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    for i in 0..3i64 {
        let t = 10_000_000_000 + i * 33_000_000;
        w.write("/a/pose", &PoseStamped { header: h(t), pose }, t, t, None).unwrap();
        w.write("/a/cov", &PoseWithCovarianceStamped { header: h(t), pose, covariance: [0.5; 36] }, t, t, None).unwrap();
        w.write("/a/img", &Image::mono8(h(t), 2, 2, vec![0, 1, 2, 3]), t, t, None).unwrap();
        w.write("/a/jpg", &CompressedImage { header: h(t), format: "jpeg".into(), data: vec![0xff, 0xd8] }, t, t, None).unwrap();
        let info = CameraInfo {
            header: h(t),
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [0.0; 9],
            r: [0.0; 9],
            p: [0.0; 12],
            binning_x: 0,
            binning_y: 0,
            roi: (0, 0, 0, 0, false),
        };
        w.write("/a/info", &info, t, t, None).unwrap();
        let tf = TfMessage { transforms: vec![TransformStamped { header: h(t), child_frame_id: "cam_left".into(), transform: pose }] };
        w.write(topics::TF_STATIC, &tf, t, t, None).unwrap();
        let tc = TagCorners { header: h(t), ids: vec![4], corners: vec![1.5; 8], visible: vec![1, 1, 0, 1] };
        w.write("/a/corners", &tc, t, t, None).unwrap();
        w.write("/a/text", &TextDocument { header: h(t), format: "toml".into(), text: "a = 1".into() }, t, t, None).unwrap();
    }
    w.finish().unwrap();
    let out = std::process::Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("../hil_tests/tools/check_session.py"))
        .arg(&path)
        .args(["--require", "/a/pose", "/a/cov", "/a/img", "/a/jpg", "/a/info", "/tf_static", "/a/corners", "/a/text"])
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("24 messages on 8 topics, 0 failures"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_attached_calibration_is_read_and_checked() {
    let cal = crate::calibration::tests::example();
    let write = |data: &[u8]| {
        let mut w = SessionWriter::new(Cursor::new(Vec::new()), "mem.mcap").unwrap();
        w.attach(CALIBRATION_ATTACHMENT, "application/toml", data, 0).unwrap();
        Session::read_recovering(&w.finish().unwrap().into_inner(), "probe.mcap").session
    };
    assert_eq!(write(cal.to_toml_string().unwrap().as_bytes()).calibration().unwrap(), cal);
    let bad = cal.to_toml_string().unwrap().replacen("fx = 361.3", "fx = -2.0", 1);
    let e = write(bad.as_bytes()).calibration().unwrap_err().to_string();
    assert!(e.contains("probe.mcap:calibration.toml") && e.contains("cameras.left.fx"), "{e}");
    let e = write(&[0xff, 0xfe, 0x00]).calibration().unwrap_err().to_string();
    assert!(e.contains("not UTF-8"), "{e}");
    let e = Session::read_recovering(&sample_session(1), "bare.mcap").session;
    let e = Session { attachments: vec![], ..e }.calibration().unwrap_err().to_string();
    assert!(e.contains("bare.mcap") && e.contains("no calibration.toml"), "{e}");
}

#[test]
fn reads_a_real_rosbag2_recording() {
    let s = Session::open(&testdata("rosbag2/talker.mcap")).unwrap();
    assert_eq!(s.profile, "ros2");
    let counts = s.topic_counts();
    let with_data: Vec<_> = counts.iter().filter(|(_, n)| **n > 0).collect();
    assert_eq!(with_data.len(), 2, "{counts:?}");
    assert_eq!(s.messages.len(), 20);
    for c in s.channels.values() {
        assert_eq!(c.message_encoding, "cdr");
        assert_eq!(c.schema_encoding, "ros2msg");
    }
}

#[test]
fn a_truncated_file_keeps_its_complete_chunks_and_names_the_offset() {
    // 5 s of data: chunks close every second, so several complete chunks precede any cut.
    let bytes = sample_session(5);
    let whole = Session::read_recovering(&bytes, "whole.mcap").session.messages.len();
    let mut last = 0;
    for frac in [0.2, 0.5, 0.8, 0.97] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let report = Session::read_recovering(&bytes[..cut], "cut.mcap");
        let damage = report.damage.expect("a cut file is damaged");
        let msg = damage.to_string();
        assert!(msg.contains("cut.mcap") && msg.contains("offset"), "{msg}");
        assert!(damage.offset().unwrap() <= cut as u64);
        let n = report.session.messages.len();
        assert!(n >= last && n <= whole && (frac > 0.9 || n < whole), "{frac}: {n} of {whole}");
        // Messages recovered are whole and decode.
        report.session.decode::<PoseStamped>(topics::GT_PROBE_POSE).unwrap();
        last = n;
    }
    assert!(last > whole / 2, "most of the file survives a cut at 97%: {last} of {whole}");
    // Cut just after the data section's chunks: every message survives; the summary is lost.
    let report = Session::read_recovering(&bytes[..bytes.len() - 20], "tail.mcap");
    assert!(report.damage.is_some());
    assert_eq!(report.session.messages.len(), whole);
}

#[test]
fn corruption_is_an_error_at_the_damaged_chunk() {
    let bytes = sample_session(3);
    let mut bad = bytes.clone();
    let at = bytes.len() / 2;
    for b in &mut bad[at..at + 16] {
        *b ^= 0x5a;
    }
    let report = Session::read_recovering(&bad, "flip.mcap");
    let damage = report.damage.expect("flipped bytes are detected");
    assert!(damage.offset().unwrap() <= at as u64, "{damage}");
    assert!(!report.session.messages.is_empty());
    assert!(report.session.messages.len() < Session::read_recovering(&bytes, "x").session.messages.len());

    assert!(matches!(Session::read_recovering(b"hello world, not mcap", "t.txt").damage, Some(SessionError::NotMcap { .. })));
    assert!(matches!(Session::read_recovering(&bytes[..5], "t").damage, Some(SessionError::Truncated { offset: 5, .. })));
    assert!(matches!(Session::open(Path::new("/nonexistent/x.mcap")), Err(SessionError::Io { .. })));
}

#[test]
fn a_recording_cut_at_100_offsets_gives_every_message_of_the_chunks_before_the_cut() {
    let bytes = sample_session(6);
    // Where each chunk ends in the file, and the messages of it and the chunks before it.
    let (mut ends, mut so_far) = (Vec::new(), 0);
    let mut pos = MAGIC.len();
    while pos + 9 <= bytes.len() {
        let (opcode, len) = (bytes[pos], u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize);
        let end = pos + 9 + len;
        if let records::Record::Chunk { uncompressed_size, uncompressed_crc, compression, records } =
            records::parse(opcode, &bytes[pos + 9..end]).unwrap()
        {
            let content = chunk_content(uncompressed_size, uncompressed_crc, &compression, records).unwrap();
            let mut at = 0;
            while at < content.len() {
                so_far += (content[at] == 0x05) as usize;
                at += 9 + u64::from_le_bytes(content[at + 1..at + 9].try_into().unwrap()) as usize;
            }
            ends.push((end, so_far));
        }
        if opcode == 0x02 {
            break;
        }
        pos = end;
    }
    assert!(ends.len() >= 6, "{} chunks", ends.len());
    let mut lcg = 99u64;
    for _ in 0..100 {
        lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let cut = MAGIC.len() + (lcg >> 11) as usize % (bytes.len() - MAGIC.len());
        let expected = ends.iter().filter(|(end, _)| *end <= cut).map(|&(_, n)| n).max().unwrap_or(0);
        let report = Session::read_recovering(&bytes[..cut], "cut.mcap");
        assert!(report.damage.is_some(), "a file cut at {cut} of {} is damaged", bytes.len());
        assert_eq!(report.session.messages.len(), expected, "cut at {cut}");
    }
}

/// A session file in a fresh temporary folder.
fn session_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonotrack-reader-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.mcap"));
    std::fs::write(&path, bytes).unwrap();
    path
}

fn streamed(reader: &SessionReader, topics: &[&str]) -> Vec<(usize, u32, Nanos, Vec<u8>)> {
    reader.messages(topics).unwrap().map(|r| r.map(|(k, m)| (k, m.sequence, m.log_time, m.data)).unwrap()).collect()
}

#[test]
fn the_streaming_reader_gives_what_the_whole_file_holds_through_the_summary() {
    let bytes = sample_session(4);
    let path = session_file("summary", &bytes);
    let whole = Session::read_recovering(&bytes, "mem").session;
    let r = SessionReader::open(&path).unwrap();
    assert!(r.has_summary());
    assert_eq!(r.profile(), "ros2");
    assert_eq!((r.count(topics::GT_PROBE_POSE), r.count(topics::US_IMAGE), r.count("/nope")), (400, 40, 0));
    assert_eq!(r.message_count(), whole.messages.len() as u64);
    assert_eq!(r.attachment(CALIBRATION_ATTACHMENT).unwrap().unwrap().data, b"[board]\n");
    assert!(r.attachment("nope.toml").unwrap().is_none());
    // Both topics at once, in file order, each with the index of its topic.
    let both = streamed(&r, &[topics::US_IMAGE, topics::GT_PROBE_POSE]);
    let expected: Vec<_> = whole
        .messages
        .iter()
        .map(|m| (if whole.channels[&m.channel].topic == topics::US_IMAGE { 0 } else { 1 }, m.sequence, m.log_time, m.data.clone()))
        .collect();
    assert_eq!(both, expected);
    let images: Vec<_> = r.decode::<Image>(topics::US_IMAGE).unwrap().map(|x| x.unwrap().1).collect();
    assert_eq!(images.len(), 40);
    assert_eq!(images[3].data, vec![30u8; 128]);
    let e = r.decode::<Image>(topics::GT_PROBE_POSE).err().unwrap().to_string();
    assert!(e.contains(topics::GT_PROBE_POSE) && e.contains("PoseStamped"), "{e}");
    assert!(r.messages(&["/nope"]).unwrap().next().is_none());
}

#[test]
fn a_file_cut_short_streams_by_a_plain_pass_up_to_its_damage() {
    let bytes = sample_session(4);
    let cut = &bytes[..bytes.len() * 2 / 3];
    let path = session_file("cut", cut);
    let whole = Session::read_recovering(cut, "mem");
    let r = SessionReader::open(&path).unwrap();
    assert!(!r.has_summary());
    assert!(r.damage().unwrap().contains("truncated"), "{:?}", r.damage());
    assert_eq!(r.count(topics::US_IMAGE) + r.count(topics::GT_PROBE_POSE), whole.session.messages.len() as u64);
    assert_eq!(r.attachment(CALIBRATION_ATTACHMENT).unwrap().unwrap().data, b"[board]\n");
    let mut stream = r.messages(&[topics::GT_PROBE_POSE]).unwrap();
    let mut poses = 0;
    let err = loop {
        match stream.next().unwrap() {
            Ok((0, _)) => poses += 1,
            Ok(other) => panic!("topic index {}", other.0),
            Err(e) => break e,
        }
    };
    assert_eq!(err.offset(), whole.damage.as_ref().unwrap().offset());
    assert_eq!(poses, whole.session.raw(topics::GT_PROBE_POSE).count());
    assert!(stream.next().is_none());
    // Read as far as it is intact: the same messages, and no error.
    assert_eq!(r.messages(&[topics::GT_PROBE_POSE]).unwrap().intact().map(|m| m.unwrap()).count(), poses);
    // Nothing readable at all is the error itself.
    let path = session_file("magic-only", &bytes[..12]);
    assert!(matches!(SessionReader::open(&path), Err(SessionError::Truncated { .. })), "{:?}", SessionReader::open(&path));
    let path = session_file("not-mcap", b"PK\x03\x04 a zip file, not a session");
    assert!(matches!(SessionReader::open(&path), Err(SessionError::NotMcap { .. })));
}

#[test]
fn chunks_that_hold_none_of_the_topics_are_stepped_over_undecompressed() {
    // Poses in the first second only, images for ten: the chunk index says which chunks to skip.
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), "mem.mcap").unwrap();
    let start = 1_000_000_000_000;
    for i in 0..1000i64 {
        let t = start + i * 10_000_000;
        if i < 100 {
            let pose = from_report_vector(&[i as f64, 0.0, 0.0, 0.0, 0.0, 0.0]);
            w.write(topics::GT_PROBE_POSE, &PoseStamped { header: Header::new(t, "board"), pose }, t, t, None).unwrap();
        }
        w.write(topics::US_IMAGE, &Image::mono8(Header::new(t, "us_image"), 16, 8, vec![1; 128]), t, t, None).unwrap();
    }
    // A channel first used late is declared in a chunk the pose stream steps over.
    let t = start + 1000 * 10_000_000;
    w.write(topics::PROBE_POSE, &PoseStamped { header: Header::new(t, "board"), pose: from_report_vector(&[0.0; 6]) }, t, t, None).unwrap();
    let path = session_file("skip", &w.finish().unwrap().into_inner());
    let r = SessionReader::open(&path).unwrap();
    let mut poses = r.messages(&[topics::GT_PROBE_POSE]).unwrap();
    assert_eq!(poses.by_ref().count(), 100);
    let mut images = r.messages(&[topics::US_IMAGE]).unwrap();
    assert_eq!(images.by_ref().count(), 1000);
    assert!(images.chunks_read() >= 9, "{} chunks", images.chunks_read());
    assert!(poses.chunks_read() <= 2, "poses read {} of {} chunks", poses.chunks_read(), images.chunks_read());
    // Asked for together, the late channel's message comes after the skipped chunks that declare
    // nothing it needs.
    let late: Vec<_> = r.messages(&[topics::GT_PROBE_POSE, topics::PROBE_POSE]).unwrap().map(|m| m.unwrap().0).collect();
    assert_eq!((late.len(), late.last().copied()), (101, Some(1)));
}
