//! N-wire image-to-probe calibration on PLUS's real fCal recording: from the points PLUS segmented
//! in each frame (`FreehandCalibration3NWires.results.xml`, PLUS's regression baseline for
//! `fCal_Test_Calibration_3NWires.igs.mha`) and the frames' tracked poses, our solver gives PLUS's
//! ImageToProbe, PLUS's middle-wire points and PLUS's validation error.

use std::path::PathBuf;

use nalgebra::{Matrix4, Point3};
use sonotrack_calibration::nwire::calibrate::{calibrate_nwire, error_statistics, middle_points, reprojection_errors_3d, NWireFrame};
use sonotrack_calibration::nwire::phantom::PhantomSetup;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus").join(name)
}

fn matrix(text: &str) -> Matrix4<f64> {
    let v: Vec<f64> = text.split_whitespace().map(|x| x.parse().unwrap()).collect();
    assert_eq!(v.len(), 16, "{text}");
    Matrix4::from_row_slice(&v)
}

/// A frame of PLUS's results: its segmented points, its phantom-to-probe transform and PLUS's
/// middle-wire points in the probe's frame.
struct PlusFrame {
    frame: NWireFrame,
    middle_probe: Vec<Point3<f64>>,
}

fn plus_frames(results: &roxmltree::Document, set: &str, t_reference_phantom: &Matrix4<f64>) -> Vec<PlusFrame> {
    let data = results.descendants().find(|n| n.has_tag_name(set)).unwrap();
    data.children()
        .filter(|n| n.has_tag_name("Frame") && n.attribute("SegmentationStatus") == Some("OK"))
        .map(|f| {
            let child = |name: &str| f.children().find(|n| n.has_tag_name(name)).unwrap();
            let points_px = child("SegmentedPoints")
                .children()
                .filter(|n| n.has_tag_name("Point"))
                .map(|p| {
                    let v: Vec<f64> = p.attribute("Position").unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
                    [v[0], v[1]]
                })
                .collect();
            let field = |name: &str| {
                child("TrackedFrame")
                    .children()
                    .find(|n| n.attribute("Name") == Some(name))
                    .map(|n| matrix(n.attribute("Value").unwrap()))
                    .unwrap()
            };
            let probe_to_reference = field("ReferenceToTrackerTransform").try_inverse().unwrap() * field("ProbeToTrackerTransform");
            let t_probe_phantom = probe_to_reference.try_inverse().unwrap() * t_reference_phantom;
            let middle_probe = f
                .children()
                .find(|n| n.has_tag_name("MiddleWires"))
                .map(|m| {
                    m.children()
                        .filter(|n| n.has_tag_name("MiddleWire"))
                        .map(|w| {
                            let v: Vec<f64> =
                                w.attribute("PositionInProbeFrame").unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
                            Point3::new(v[0], v[1], v[2])
                        })
                        .collect()
                })
                .unwrap_or_default();
            PlusFrame { frame: NWireFrame { points_px, t_probe_phantom }, middle_probe }
        })
        .collect()
}

/// PLUS's fCal test: the phantom and its registration (`T_reference_phantom`) from PLUS's device
/// set, and the text of PLUS's results.
fn fcal_test() -> (PhantomSetup, Matrix4<f64>, String) {
    let config = data("PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml");
    let setup = PhantomSetup::read(&config).unwrap();
    let defs = sonotrack_calibration::plus_device_set::CoordinateDefinitions::read(&config).unwrap();
    let (t_reference_phantom, _) = defs.transform("Phantom", "Reference").unwrap();
    (setup, t_reference_phantom, std::fs::read_to_string(data("FreehandCalibration3NWires.results.xml")).unwrap())
}

/// PLUS's ImageToProbe in its results.
fn plus_image_to_probe(results: &roxmltree::Document) -> Matrix4<f64> {
    results
        .descendants()
        .find(|n| n.has_tag_name("Transform") && n.attribute("From") == Some("Image"))
        .map(|n| matrix(n.attribute("Matrix").unwrap()))
        .unwrap()
}

#[test]
fn plus_points_give_plus_image_to_probe() {
    let (setup, t_reference_phantom, results_text) = fcal_test();
    let results = roxmltree::Document::parse(&results_text).unwrap();
    let plus_matrix = plus_image_to_probe(&results);
    let stats = results.descendants().find(|n| n.has_tag_name("ReprojectionError3DStatistics")).unwrap();
    let plus_stat = |a: &str| stats.attribute(a).unwrap().parse::<f64>().unwrap();

    let calibration = plus_frames(&results, "CalibrationData", &t_reference_phantom);
    let validation = plus_frames(&results, "ValidationData", &t_reference_phantom);
    println!("PLUS's frames: {} calibration, {} validation", calibration.len(), validation.len());
    assert!(calibration.len() > 100 && validation.len() > 50);

    // The middle crossings PLUS found in the probe's frame (printed to 6 significant digits).
    // PLUS lists them for the calibration frames only.
    let mut worst_middle: f64 = 0.0;
    for f in &calibration {
        let ours = middle_points(&setup.phantom, &f.frame).unwrap();
        assert_eq!(ours.len(), f.middle_probe.len());
        for (o, p) in ours.iter().zip(&f.middle_probe) {
            worst_middle = worst_middle.max((o.probe_mm - p).norm());
        }
    }
    println!("middle-wire points against PLUS's: at most {worst_middle:.2e} mm apart");
    assert!(worst_middle < 2e-3, "{worst_middle}");

    let frames: Vec<NWireFrame> = calibration.iter().map(|f| f.frame.clone()).collect();
    let cal = calibrate_nwire(&setup.phantom, &frames).unwrap();
    println!("ours:\n{:.6}PLUS's:\n{:.6}", cal.image_to_probe, plus_matrix);
    // Compared where it matters: where each maps the image's corners and centre.
    let mut worst_px: f64 = 0.0;
    for (x, y) in [(0.0, 0.0), (819.0, 0.0), (0.0, 615.0), (819.0, 615.0), (410.0, 308.0)] {
        let p = nalgebra::Vector4::new(x, y, 0.0, 1.0);
        worst_px = worst_px.max((cal.image_to_probe * p - plus_matrix * p).norm());
    }
    println!(
        "image points mapped by ours and by PLUS's ImageToProbe: at most {worst_px:.4} mm apart; spacing {:.5} x {:.5} mm, axes at {:.2} deg, outliers {:?} of {}",
        cal.pixel_spacing_mm[0], cal.pixel_spacing_mm[1], cal.axes_angle_deg, cal.outliers, cal.points
    );
    assert!(worst_px < 0.001, "{worst_px} mm");

    let validation_points: Vec<_> = validation.iter().flat_map(|f| middle_points(&setup.phantom, &f.frame).unwrap()).collect();
    let ours_validation = error_statistics(&reprojection_errors_3d(&cal.image_to_probe, &validation_points));
    println!(
        "3-D reprojection error, validation: ours {:.4} +- {:.4} mm, PLUS's {:.4} +- {:.4}; calibration: ours {:.4} +- {:.4}, PLUS's {:.4} +- {:.4}",
        ours_validation.mean,
        ours_validation.stdev,
        plus_stat("ValidationMeanMm"),
        plus_stat("ValidationStdDevMm"),
        cal.error_3d.mean,
        cal.error_3d.stdev,
        plus_stat("CalibrationMeanMm"),
        plus_stat("CalibrationStdDevMm"),
    );
    assert!((ours_validation.mean - plus_stat("ValidationMeanMm")).abs() < 0.0005);
    assert!((ours_validation.stdev - plus_stat("ValidationStdDevMm")).abs() < 0.0005);

    // The check can fail: a pixel spacing 1 % off moves the far corner by more than the bound.
    let mut off = cal.image_to_probe;
    off.fixed_view_mut::<3, 1>(0, 0).scale_mut(1.01);
    let corner = nalgebra::Vector4::new(819.0, 615.0, 0.0, 1.0);
    assert!((off * corner - plus_matrix * corner).norm() > 0.01);
}

/// The whole of fCal on PLUS's real recording with our own segmentation: every frame's wires
/// found, and PLUS's ImageToProbe again.
#[test]
fn our_segmentation_gives_plus_image_to_probe_end_to_end() {
    use sonotrack_calibration::nwire::segment::Segmenter;
    use sonotrack_host::plus::{resolve, TrackedSequence};
    let (setup, t_reference_phantom, results_text) = fcal_test();
    let plus_matrix = plus_image_to_probe(&roxmltree::Document::parse(&results_text).unwrap());
    let seq = TrackedSequence::read(&data("fCal_Test_Calibration_3NWires.igs.mha")).unwrap();
    let segmenter = Segmenter::new(&setup);
    let frames: Vec<NWireFrame> = (0..seq.frames.len())
        .filter_map(|k| {
            let found = segmenter.segment(seq.frame_pixels(k), seq.width, seq.height).pattern.ok()?;
            let probe_to_reference = resolve("Probe", "Reference", &[], &seq.frames[k].transforms)?;
            Some(NWireFrame {
                points_px: found.wires.iter().flatten().map(|p| [p.x, p.y]).collect(),
                t_probe_phantom: probe_to_reference.try_inverse().unwrap() * t_reference_phantom,
            })
        })
        .collect();
    assert_eq!(frames.len(), seq.frames.len(), "the pattern in every frame, as PLUS found it");
    let cal = calibrate_nwire(&setup.phantom, &frames).unwrap();
    let corner = nalgebra::Vector4::new(819.0, 615.0, 0.0, 1.0);
    let apart = (cal.image_to_probe * corner - plus_matrix * corner).norm();
    println!(
        "{} frames segmented; the far corner {apart:.5} mm from where PLUS's ImageToProbe puts it; error {:.4} mm",
        frames.len(),
        cal.error_3d.mean
    );
    assert!(apart < 0.001, "{apart}");
}
