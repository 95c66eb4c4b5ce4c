//! The session repeater on a real simulated session: three repetitions hold three times the
//! messages (`/tf_static` once), every clock moves on at each seam (stamps strictly increase per
//! topic), sequences continue without a gap or a reset, payloads are the input's, and our
//! whole-file reader and the summary-driven stream both read the result.

use std::collections::BTreeMap;
use std::path::PathBuf;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::repeat::{header_stamp, plan, repeat, Repetitions};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{Image, RosMessage};
use sonotrack_shared::session::{topics, Session, SessionReader};

/// Per topic, in file order: (log_time, publish_time, header.stamp, sequence).
type Clocks = BTreeMap<String, Vec<(i64, i64, Option<i64>, u32)>>;

fn clocks(s: &Session) -> Clocks {
    let mut out = Clocks::new();
    for m in &s.messages {
        let c = &s.channels[&m.channel];
        let stamp = header_stamp(&c.schema_name, &m.data).unwrap_or_else(|e| panic!("{}: {e}", c.topic));
        out.entry(c.topic.clone()).or_default().push((m.log_time, m.publish_time, stamp, m.sequence));
    }
    out
}

#[test]
fn three_repetitions_continue_every_clock_and_sequence() {
    let dir = std::env::temp_dir().join(format!("sonotrack-repeat-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input: PathBuf = dir.join("zigzag_913.mcap");
    let mut cfg = SimConfig::new(Pattern::Zigzag, 913, 2.0);
    cfg.drop_rate = 0.03;
    simulate(&cfg, &input, None).unwrap();
    let output = dir.join("zigzag_913_x3.mcap");
    let summary = repeat(&input, &output, Repetitions::Times(3), None).unwrap();
    assert_eq!(summary.times, 3);

    let a = Session::open(&input).unwrap();
    let b = Session::open(&output).expect("the repeated session reads whole");
    assert_eq!(b.messages.len() as u64, summary.messages_written);
    assert_eq!(b.attachments.len(), a.attachments.len());
    for (x, y) in a.attachments.iter().zip(&b.attachments) {
        assert_eq!((&x.name, &x.data), (&y.name, &y.data));
    }
    b.calibration().unwrap();
    // The summary-driven reader agrees with the whole-file one.
    let r = SessionReader::open(&output).unwrap();
    assert!(r.has_summary());
    assert_eq!(r.message_count(), b.messages.len() as u64);

    let (ca, cb) = (clocks(&a), clocks(&b));
    assert_eq!(ca.keys().collect::<Vec<_>>(), cb.keys().collect::<Vec<_>>());
    let shift = summary.plan.shift_ns;
    // 2 s at 30 fps: the span is about 2 s, the frame period about 33 ms.
    assert!((30_000_000..37_000_000).contains(&summary.plan.frame_period_ns), "{:?}", summary.plan);
    assert!(shift > 1_900_000_000 && shift < 2_200_000_000, "{:?}", summary.plan);
    for (topic, ina) in &ca {
        let outb = &cb[topic];
        if topic == topics::TF_STATIC {
            assert_eq!(outb, ina, "{topic} once, unchanged");
            continue;
        }
        assert_eq!(outb.len(), 3 * ina.len(), "{topic}: message count x3");
        let step = summary.plan.sequence_step[topic];
        for (i, o) in outb.iter().enumerate() {
            let (k, src) = ((i / ina.len()) as i64, &ina[i % ina.len()]);
            let dt = k * shift;
            assert_eq!((o.0, o.1, o.2), (src.0 + dt, src.1 + dt, src.2.map(|s| s + dt)), "{topic} message {i}: clocks moved by {dt}");
            assert_eq!(o.3, src.3 + step * k as u32, "{topic} message {i}: sequence continued");
        }
        // At the seams: every clock strictly later, the sequence one on, never back.
        for seam in [ina.len(), 2 * ina.len()] {
            let (p, n) = (&outb[seam - 1], &outb[seam]);
            assert!(n.0 > p.0 && n.1 > p.1, "{topic} seam {seam}: log/publish time {p:?} -> {n:?}");
            assert!(n.2 > p.2, "{topic} seam {seam}: header.stamp {p:?} -> {n:?}");
            assert_eq!(n.3, p.3 + 1, "{topic} seam {seam}: sequence {} -> {}", p.3, n.3);
        }
        // Per topic the stamps strictly increase wherever the input's do (every sensor stream).
        let strictly = |v: &Vec<(i64, i64, Option<i64>, u32)>| v.windows(2).all(|w| w[1].2 > w[0].2);
        if strictly(ina) {
            assert!(strictly(outb), "{topic}: header.stamp strictly increases");
        }
        // Likewise sequences (some truth topics count per frame, not per message).
        let rising = |v: &Vec<(i64, i64, Option<i64>, u32)>| v.windows(2).all(|w| w[1].3 > w[0].3);
        if rising(ina) {
            assert!(rising(outb), "{topic}: no sequence reset");
        }
    }
    for t in
        [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED, topics::US_IMAGE, topics::GT_IMAGE_POSE, topics::GT_PROBE_TRAJECTORY]
    {
        let v = &ca[t];
        assert!(v.windows(2).all(|w| w[1].2 > w[0].2 && w[1].3 > w[0].3), "{t}: the input's stamps and sequences strictly increase");
    }
    // Payloads other than the stamp are the input's: the third repetition's US pixels.
    let us_a = a.decode::<Image>(topics::US_IMAGE).unwrap();
    let us_b = b.decode::<Image>(topics::US_IMAGE).unwrap();
    let n = us_a.len();
    for i in [0, n / 2, n - 1] {
        let (x, y) = (&us_a[i].1, &us_b[2 * n + i].1);
        assert_eq!((&x.data, x.width, &x.header.frame_id), (&y.data, y.width, &y.header.frame_id));
        assert_eq!(y.header.stamp, x.header.stamp + 2 * shift);
    }
    assert_eq!(Image::TYPE, a.channel_by_topic(topics::US_IMAGE).unwrap().schema_name);
    // The repeated file plans as a session of three times the span.
    let again = plan(&r, None).unwrap();
    assert_eq!(again.span_ns, 2 * shift + summary.plan.span_ns);
    std::fs::remove_dir_all(&dir).ok();
}
