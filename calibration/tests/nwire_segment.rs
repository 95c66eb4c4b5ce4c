//! The N-wire segmentation against what PLUS segmented in its own recordings: a double-N
//! phantom on a stepper (PLUS's segmentation test baseline, frame by frame) and the fCal 1.2
//! three-N phantom freehand (the points PLUS's probe calibration test lists per frame). The
//! issue's goals: in at least 95 % of the frames PLUS segmented, the same pattern with every
//! point within 1 px of PLUS's (median within 0.3 px); a pattern where PLUS found none in at
//! most 2 % of the frames.

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::Point2;
use sonotrack_calibration::nwire::phantom::PhantomSetup;
use sonotrack_calibration::nwire::segment::{FrameSegmentation, NoPattern, Segmenter};
use sonotrack_host::plus::TrackedSequence;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus").join(name)
}

fn read_xml(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).unwrap()
}

fn numbers(text: &str) -> Vec<f64> {
    text.split_whitespace().map(|v| v.parse().unwrap()).collect()
}

/// What PLUS segmented in one frame: its points in the phantom's wire order (pattern by
/// pattern), or none.
struct PlusFrame {
    frame: usize,
    points: Option<Vec<Point2<f64>>>,
    /// The candidate dots (x, y, intensity), strongest first, where PLUS lists them.
    candidates: Option<Vec<[f64; 3]>>,
}

/// Our points in the phantom's wire order, flattened.
fn ours(s: &FrameSegmentation) -> Option<Vec<Point2<f64>>> {
    s.pattern.as_ref().ok().map(|p| p.wires.iter().flatten().copied().collect())
}

/// The distance of each of our points from PLUS's, or `None` if the two did not find the same
/// number of points.
fn distances(ours: &[Point2<f64>], plus: &[Point2<f64>]) -> Option<Vec<f64>> {
    (ours.len() == plus.len()).then(|| ours.iter().zip(plus).map(|(a, b)| (a - b).norm()).collect())
}

#[derive(Debug, Default)]
struct Agreement {
    frames: usize,
    plus_found: usize,
    /// Frames PLUS segmented where we found the pattern with every point within 1 px.
    within_1px: usize,
    /// Frames PLUS segmented where we found none, or other points.
    missed: Vec<usize>,
    /// Frames PLUS did not segment where we found a pattern.
    false_patterns: Vec<usize>,
    /// Point distances over the frames both segmented.
    point_distances: Vec<f64>,
    /// Frames where PLUS lists its candidates, and those where ours are the same ones: as
    /// many, each of PLUS's matched by one of ours within `CANDIDATE_TOLERANCE` in position and
    /// intensity (both lists are strongest first, so that is the same order but for ties).
    candidate_frames: usize,
    same_candidates: usize,
    /// The largest position (px) and intensity differences of those candidates.
    candidate_max_px: f64,
    candidate_max_intensity: f64,
    ms_per_frame: Vec<f64>,
}

/// PLUS prints six significant digits.
const CANDIDATE_TOLERANCE: f64 = 0.002;

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

impl Agreement {
    fn add(&mut self, plus: &PlusFrame, s: &FrameSegmentation, ms: f64) {
        self.frames += 1;
        self.ms_per_frame.push(ms);
        if let Some(theirs) = &plus.candidates {
            self.candidate_frames += 1;
            let mut same = theirs.len() == s.candidates.len();
            for t in theirs {
                let nearest = s
                    .candidates
                    .iter()
                    .map(|c| (t[0] - c.x).abs().max((t[1] - c.y).abs()))
                    .zip(&s.candidates)
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                match nearest {
                    Some((px, c)) => {
                        let intensity = (t[2] - c.intensity).abs();
                        self.candidate_max_px = self.candidate_max_px.max(px);
                        self.candidate_max_intensity = self.candidate_max_intensity.max(intensity);
                        same &= px <= CANDIDATE_TOLERANCE && intensity <= CANDIDATE_TOLERANCE;
                    }
                    None => same = false,
                }
            }
            self.same_candidates += same as usize;
        }
        match (&plus.points, ours(s)) {
            (Some(p), Some(o)) => {
                self.plus_found += 1;
                match distances(&o, p) {
                    Some(d) => {
                        if d.iter().all(|&d| d <= 1.0) {
                            self.within_1px += 1;
                        } else {
                            self.missed.push(plus.frame);
                        }
                        self.point_distances.extend(d);
                    }
                    None => self.missed.push(plus.frame),
                }
            }
            (Some(_), None) => {
                self.plus_found += 1;
                self.missed.push(plus.frame);
            }
            (None, Some(_)) => self.false_patterns.push(plus.frame),
            (None, None) => {}
        }
    }

    fn merge(&mut self, other: Agreement) {
        self.frames += other.frames;
        self.plus_found += other.plus_found;
        self.within_1px += other.within_1px;
        self.missed.extend(other.missed);
        self.false_patterns.extend(other.false_patterns);
        self.point_distances.extend(other.point_distances);
        self.candidate_frames += other.candidate_frames;
        self.same_candidates += other.same_candidates;
        self.candidate_max_px = self.candidate_max_px.max(other.candidate_max_px);
        self.candidate_max_intensity = self.candidate_max_intensity.max(other.candidate_max_intensity);
        self.ms_per_frame.extend(other.ms_per_frame);
    }

    fn max_distance(&self) -> f64 {
        self.point_distances.iter().cloned().fold(0.0, f64::max)
    }

    fn within_fraction(&self) -> f64 {
        self.within_1px as f64 / self.plus_found as f64
    }

    fn false_fraction(&self) -> f64 {
        self.false_patterns.len() as f64 / self.frames as f64
    }

    /// The goals, then what was measured (every frame PLUS segmented found, each point
    /// within 0.001 px of PLUS's six printed digits, no false pattern) with a little room.
    fn assert_goals(&self, report: &str) {
        assert!(self.within_fraction() >= 0.95, "{report}");
        assert!(median(&self.point_distances) <= 0.3, "{report}");
        assert!(self.false_fraction() <= 0.02, "{report}");
        assert!(self.within_1px + 2 >= self.plus_found, "{report}");
        assert!(self.max_distance() <= 0.01, "{report}");
        assert!(self.false_patterns.is_empty(), "{report}");
    }

    fn report(&self, name: &str) -> String {
        let mut r = format!(
            "{name}: {} frames, PLUS found {}, we found with all points within 1 px {} ({:.1} %), missed {:?}; point distance median {:.4} px, max {:.4} px; false patterns {} {:?}; {:.2} ms per frame (median)",
            self.frames,
            self.plus_found,
            self.within_1px,
            100.0 * self.within_fraction(),
            self.missed,
            median(&self.point_distances),
            self.max_distance(),
            self.false_patterns.len(),
            self.false_patterns,
            median(&self.ms_per_frame),
        );
        if self.candidate_frames > 0 {
            r += &format!(
                "; candidates the same as PLUS's in {} of {} frames (largest differences {:.4} px, intensity {:.4})",
                self.same_candidates, self.candidate_frames, self.candidate_max_px, self.candidate_max_intensity
            );
        }
        r
    }
}

fn segment_all(seq: &TrackedSequence, segmenter: &Segmenter, plus: &[PlusFrame], agreement: &mut Agreement) {
    for p in plus {
        let t = Instant::now();
        let s = segmenter.segment(seq.frame_pixels(p.frame), seq.width, seq.height);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        agreement.add(p, &s, ms);
    }
}

/// PLUS's segmentation test baseline: per frame `SegmentationSuccess` and `SegmentationPoints`.
fn vlcus_baseline() -> Vec<PlusFrame> {
    let text = read_xml("SegmentationTest_VLCUS_RandomStepperMotionData2_Segmentation_baseline.xml");
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("TestCase"))
        .map(|case| {
            let input = case.children().find(|n| n.has_tag_name("Input")).unwrap();
            let output = case.children().find(|n| n.has_tag_name("Output")).unwrap();
            let frame = input.attribute("ImageSeqFrameIndex").unwrap().parse().unwrap();
            let points = (output.attribute("SegmentationSuccess") == Some("1")).then(|| {
                let v = numbers(output.attribute("SegmentationPoints").unwrap());
                v.chunks(2).map(|c| Point2::new(c[0], c[1])).collect()
            });
            let candidates = case
                .descendants()
                .filter(|n| n.has_tag_name("Point"))
                .map(|p| {
                    let xy = numbers(p.attribute("Positon").unwrap());
                    [xy[0], xy[1], p.attribute("Intensity").unwrap().trim().parse().unwrap()]
                })
                .collect();
            PlusFrame { frame, points, candidates: Some(candidates) }
        })
        .collect()
}

/// The frames of PLUS's fCal 3-N-wire probe calibration results that belong to `seq` (found by
/// timestamp), their points put in the phantom's wire order by wire name.
fn fcal_results(seq: &TrackedSequence, setup: &PhantomSetup) -> Vec<PlusFrame> {
    let text = read_xml("FreehandCalibration3NWires.results.xml");
    let doc = roxmltree::Document::parse(&text).unwrap();
    let names: Vec<&str> = setup.phantom.patterns.iter().flat_map(|p| p.wires.iter().map(|w| w.name.as_str())).collect();
    let mut frames = Vec::new();
    for frame in doc.descendants().filter(|n| n.has_tag_name("Frame")) {
        let timestamp: f64 = frame
            .descendants()
            .find(|n| n.has_tag_name("CustomFrameField") && n.attribute("Name") == Some("Timestamp"))
            .and_then(|n| n.attribute("Value"))
            .unwrap()
            .parse()
            .unwrap();
        let Some(index) = seq.frames.iter().position(|f| (f.timestamp_s - timestamp).abs() < 1e-5) else { continue };
        let mut points = vec![Point2::new(f64::NAN, f64::NAN); names.len()];
        let segmented = frame.children().find(|n| n.has_tag_name("SegmentedPoints"));
        let ok = frame.attribute("SegmentationStatus") == Some("OK") && segmented.is_some();
        for p in segmented.iter().flat_map(|s| s.children().filter(|n| n.has_tag_name("Point"))) {
            let k = names.iter().position(|n| Some(*n) == p.attribute("WireName")).unwrap();
            let v = numbers(p.attribute("Position").unwrap());
            points[k] = Point2::new(v[0], v[1]);
        }
        frames.push(PlusFrame { frame: index, points: ok.then_some(points), candidates: None });
    }
    frames
}

#[test]
fn double_n_stepper_frames_segment_as_plus_segments_them() {
    let setup = PhantomSetup::read(&fixture("PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml")).unwrap();
    assert_eq!(setup.phantom.patterns.len(), 2);
    let seq = TrackedSequence::read(&fixture("SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha")).unwrap();
    let plus = vlcus_baseline();
    assert_eq!(plus.len(), seq.frames.len());
    let segmenter = Segmenter::new(&setup);
    let mut a = Agreement::default();
    segment_all(&seq, &segmenter, &plus, &mut a);
    let report = a.report("double-N stepper (PLUS segmentation baseline)");
    println!("{report}");
    for p in plus.iter().filter(|p| p.points.is_none()) {
        let s = segmenter.segment(seq.frame_pixels(p.frame), seq.width, seq.height);
        println!("  frame {} (PLUS found none): {}", p.frame, s.pattern.err().map(|e| e.to_string()).unwrap_or("found one".into()));
    }
    assert_eq!(a.plus_found, 196, "{report}");
    a.assert_goals(&report);
    // Every candidate list as PLUS's too (each dot's centroid and intensity).
    assert!(a.same_candidates + 2 >= a.candidate_frames, "{report}");
}

#[test]
fn three_n_freehand_frames_segment_as_plus_segments_them() {
    let setup = PhantomSetup::read(&fixture("PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml")).unwrap();
    assert_eq!(setup.phantom.patterns.len(), 3);
    let segmenter = Segmenter::new(&setup);
    let mut all = Agreement::default();
    let mut reports = Vec::new();
    for name in ["fCal_Test_Calibration_3NWires.igs.mha", "fCal_Test_Validation_3NWires.igs.mha"] {
        let seq = TrackedSequence::read(&fixture(name)).unwrap();
        let plus = fcal_results(&seq, &setup);
        // PLUS lists every frame of both recordings.
        assert_eq!(plus.len(), seq.frames.len(), "{name}");
        let mut a = Agreement::default();
        segment_all(&seq, &segmenter, &plus, &mut a);
        reports.push(a.report(name));
        all.merge(a);
    }
    reports.push(all.report("fCal 1.2 three-N freehand (PLUS probe calibration results)"));
    let report = reports.join("\n");
    println!("{report}");
    assert_eq!(all.plus_found, 282, "{report}");
    all.assert_goals(&report);
}

#[test]
fn a_frame_without_the_phantom_gives_no_pattern() {
    let setup = PhantomSetup::read(&fixture("PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml")).unwrap();
    let segmenter = Segmenter::new(&setup);
    let (w, h) = (820, 616);
    let black = segmenter.segment(&vec![0u8; w * h], w, h);
    assert!(black.candidates.is_empty() && black.pattern.is_err(), "{black:?}");
    // Speckle-like noise: independent bright pixels, none dot-shaped for the disc.
    let mut state = 12345u64;
    let noise: Vec<u8> = (0..w * h)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect();
    let s = segmenter.segment(&noise, w, h);
    assert!(s.pattern.is_err(), "{:?}", s.pattern);
    // Bright dots, as a wire's, at scattered places: candidates, but no pattern of them.
    let mut dots = vec![20u8; w * h];
    for k in 0..18usize {
        let (cx, cy) = (60 + (k * 379) % 700, 60 + (k * 241) % 500);
        for y in cy - 5..=cy + 5 {
            for x in cx - 5..=cx + 5 {
                if (x as i64 - cx as i64).pow(2) + (y as i64 - cy as i64).pow(2) <= 16 {
                    dots[y * w + x] = 220;
                }
            }
        }
    }
    let s = segmenter.segment(&dots, w, h);
    assert!(s.candidates.len() >= 15 && s.pattern.is_err(), "{} candidates, {:?}", s.candidates.len(), s.pattern);
    let short = segmenter.segment(&noise[..100], w, h);
    assert!(matches!(short.pattern, Err(NoPattern::BadFrame { pixels: 100, .. })), "{:?}", short.pattern);
    let tiny = segmenter.segment(&[0u8; 20 * 20], 20, 20);
    assert_eq!(tiny.pattern, Err(NoPattern::EmptyRegion));
}

#[test]
fn a_real_frame_with_one_n_wire_hidden_gives_no_pattern() {
    let setup = PhantomSetup::read(&fixture("PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml")).unwrap();
    let seq = TrackedSequence::read(&fixture("SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha")).unwrap();
    let segmenter = Segmenter::new(&setup);
    let whole = segmenter.segment(seq.frame_pixels(0), seq.width, seq.height);
    let found = whole.pattern.as_ref().unwrap();
    // PLUS's frame 0: the upper N at y = 234, the lower at y = 329; hide the lower one.
    assert!(found.wires[0].iter().all(|p| p.y < 240.0) && found.wires[1].iter().all(|p| p.y > 320.0), "{found:?}");
    let mut frame = seq.frame_pixels(0).to_vec();
    frame[280 * seq.width..].fill(0);
    let half = segmenter.segment(&frame, seq.width, seq.height);
    assert!(matches!(half.pattern, Err(NoPattern::TooFewLines { .. } | NoPattern::NoConsistentLines { .. })), "{:?}", half.pattern);
}

#[test]
fn the_agreement_check_fails_on_shifted_points() {
    let setup = PhantomSetup::read(&fixture("PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml")).unwrap();
    let seq = TrackedSequence::read(&fixture("SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha")).unwrap();
    let plus = vlcus_baseline();
    let segmenter = Segmenter::new(&setup);
    let mut good = Agreement::default();
    let mut shifted = Agreement::default();
    for p in plus.iter().filter(|p| p.points.is_some()).take(20) {
        let s = segmenter.segment(seq.frame_pixels(p.frame), seq.width, seq.height);
        good.add(p, &s, 0.0);
        // What a centroid off by a pixel and a bit (say, pixel corners for centres) would give.
        let mut moved = s.clone();
        if let Ok(found) = moved.pattern.as_mut() {
            found.wires.iter_mut().flatten().for_each(|q| *q += nalgebra::Vector2::new(1.1, 0.5));
        }
        moved.candidates.iter_mut().for_each(|c| c.x += 1.1);
        shifted.add(p, &moved, 0.0);
        // And the wires of one N swapped: the right points, the wrong labels.
        let swapped = ours(&s).map(|mut v| {
            v.swap(0, 2);
            v
        });
        let d = distances(&swapped.unwrap(), p.points.as_ref().unwrap()).unwrap();
        assert!(d.iter().any(|&d| d > 1.0), "frame {}: swapping wires went unnoticed", p.frame);
    }
    assert_eq!(good.within_1px, 20, "{}", good.report("as found"));
    assert_eq!(good.same_candidates, 20, "{}", good.report("as found"));
    assert_eq!(shifted.within_1px, 0, "{}", shifted.report("shifted"));
    assert_eq!(shifted.same_candidates, 0, "{}", shifted.report("shifted"));
    assert!(median(&shifted.point_distances) > 0.3);
}
