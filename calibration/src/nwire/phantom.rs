//! N-wire phantoms and their segmentation settings, as a PLUS device set defines them: the
//! `PhantomDefinition` element (each `Pattern Type="NWire"` is three wires, front and back end
//! points in the phantom's frame, mm) and the `Segmentation` element (how the wire crossings are
//! found in a B-mode frame). The fCal phantoms PLUS publishes are built in (`fcal2`, `fcal3`,
//! from PLUS's own device sets in `calibration/phantoms/`), with sonotrack's own printable one
//! (`sonotrack-n3`); any other is read from a PLUS device set. The definition's landmarks (for a
//! stylus registration, done outside sonotrack) are not read.

use std::path::Path;

use nalgebra::Point3;

use crate::CalibError;

/// One wire, a straight line between two holes of the phantom's walls.
#[derive(Clone, Debug, PartialEq)]
pub struct Wire {
    /// PLUS's name, e.g. `1:E2_e2` (the holes it joins).
    pub name: String,
    pub front: Point3<f64>,
    pub back: Point3<f64>,
}

/// Three wires in a plane, the middle one diagonal: an image plane crossing them shows three
/// dots whose spacing says where along the diagonal the plane cut it.
#[derive(Clone, Debug, PartialEq)]
pub struct NWire {
    pub wires: [Wire; 3],
}

/// A multi-N phantom.
#[derive(Clone, Debug, PartialEq)]
pub struct Phantom {
    pub name: String,
    pub version: String,
    /// In the order the device set lists them; a frame's points follow this order.
    pub patterns: Vec<NWire>,
}

/// PLUS's `Segmentation` element: the settings of the wire-crossing search.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentationSettings {
    /// Pixel spacing the mm settings are converted with (only approximately known before
    /// calibration).
    pub approximate_spacing_mm_per_pixel: f64,
    pub morphological_opening_circle_radius_mm: f64,
    pub morphological_opening_bar_size_mm: f64,
    /// The region searched, in pixels: origin (x, y) and size (width, height). As PLUS takes it,
    /// a region with a coordinate of 0 among its corners (no ClipRectangle, or one from the
    /// frame's corner) means the whole frame.
    pub clip_origin: [i64; 2],
    pub clip_size: [i64; 2],
    pub max_line_pair_distance_error_percent: f64,
    pub angle_tolerance_deg: f64,
    pub max_angle_difference_deg: f64,
    pub min_theta_deg: f64,
    pub max_theta_deg: f64,
    pub max_line_shift_mm: f64,
    pub threshold_image_percent: f64,
    pub collinear_points_max_distance_from_line_mm: f64,
    pub use_original_image_intensity_for_dot_intensity_score: bool,
    pub number_of_maximum_fiducial_point_candidates: usize,
}

/// A phantom with the settings its frames are segmented with.
#[derive(Clone, Debug, PartialEq)]
pub struct PhantomSetup {
    pub phantom: Phantom,
    pub segmentation: SegmentationSettings,
}

/// The phantoms built in, by the name `--phantom` takes.
pub const BUILTIN: [(&str, &str); 3] = [
    ("fcal2", include_str!("../../phantoms/fcal2.xml")),
    ("fcal3", include_str!("../../phantoms/fcal3.xml")),
    ("sonotrack-n3", include_str!("../../phantoms/sonotrack-n3.xml")),
];

impl PhantomSetup {
    /// A built-in phantom by name, or else a PLUS device set read from `name` as a path.
    pub fn named_or_file(name: &str) -> Result<PhantomSetup, CalibError> {
        match BUILTIN.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)) {
            Some((n, xml)) => PhantomSetup::parse(xml, &format!("built-in phantom {n}")),
            None => PhantomSetup::read(Path::new(name)),
        }
    }

    /// The phantom and segmentation settings of a PLUS device set.
    pub fn read(path: &Path) -> Result<PhantomSetup, CalibError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            let known: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            CalibError::Input {
                file: file.clone(),
                what: format!("{e} (a phantom is a PLUS device set with a PhantomDefinition, or one of {})", known.join(", ")),
            }
        })?;
        PhantomSetup::parse(&text, &file)
    }

    /// Parses a device set's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<PhantomSetup, CalibError> {
        let bad = |what: String| CalibError::Input { file: file.to_string(), what };
        let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("not XML: {e}")))?;
        let element = |name: &str| doc.descendants().find(|n| n.has_tag_name(name));
        let definition = element("PhantomDefinition").ok_or_else(|| bad("no PhantomDefinition element".into()))?;
        let description = definition.children().find(|n| n.has_tag_name("Description"));
        let name = description.and_then(|d| d.attribute("Name")).unwrap_or("").to_string();
        let version = description.and_then(|d| d.attribute("Version")).unwrap_or("").to_string();
        let geometry = definition
            .children()
            .find(|n| n.has_tag_name("Geometry"))
            .ok_or_else(|| bad("PhantomDefinition: no Geometry element".into()))?;
        let mut patterns = Vec::new();
        for (k, pattern) in geometry.children().filter(|n| n.has_tag_name("Pattern")).enumerate() {
            let kind = pattern.attribute("Type").unwrap_or("");
            if kind != "NWire" {
                return Err(bad(format!("Pattern {}: Type {kind:?}, expected NWire (the only pattern sonotrack segments)", k + 1)));
            }
            let wires: Vec<Wire> = pattern
                .children()
                .filter(|n| n.has_tag_name("Wire"))
                .enumerate()
                .map(|(j, w)| {
                    let at = |attr: &str| {
                        let field = format!("Pattern {} Wire {} {attr}", k + 1, j + 1);
                        let value = w.attribute(attr).ok_or_else(|| bad(format!("{field}: missing")))?;
                        point(value).ok_or_else(|| bad(format!("{field} = {value:?}: expected three numbers (mm)")))
                    };
                    Ok(Wire { name: w.attribute("Name").unwrap_or("").to_string(), front: at("EndPointFront")?, back: at("EndPointBack")? })
                })
                .collect::<Result<_, CalibError>>()?;
            let wires: [Wire; 3] =
                wires.try_into().map_err(|w: Vec<Wire>| bad(format!("Pattern {}: {} wires, an N-wire has 3", k + 1, w.len())))?;
            patterns.push(NWire { wires });
        }
        if patterns.is_empty() {
            return Err(bad("PhantomDefinition: no Pattern of Type NWire".into()));
        }
        let seg = element("Segmentation").ok_or_else(|| bad("no Segmentation element (the settings of the wire search)".into()))?;
        let number = |attr: &str| -> Result<f64, CalibError> {
            let value = seg.attribute(attr).ok_or_else(|| bad(format!("Segmentation {attr}: missing")))?;
            value.trim().parse().map_err(|_| bad(format!("Segmentation {attr} = {value:?}: expected a number")))
        };
        let pair = |attr: &str, default: Option<[i64; 2]>| -> Result<[i64; 2], CalibError> {
            let Some(value) = seg.attribute(attr) else {
                return default.ok_or_else(|| bad(format!("Segmentation {attr}: missing")));
            };
            let v: Vec<i64> = value.split_whitespace().map(|x| x.parse()).collect::<Result<_, _>>().unwrap_or_default();
            v.try_into().map_err(|_| bad(format!("Segmentation {attr} = {value:?}: expected two whole numbers (pixels)")))
        };
        let flag = |attr: &str| -> Result<bool, CalibError> {
            match seg.attribute(attr).map(|v| v.trim().to_ascii_uppercase()) {
                None => Ok(false),
                Some(v) if v == "TRUE" => Ok(true),
                Some(v) if v == "FALSE" => Ok(false),
                Some(v) => Err(bad(format!("Segmentation {attr} = {v:?}: expected TRUE or FALSE"))),
            }
        };
        let candidates = number("NumberOfMaximumFiducialPointCandidates")?;
        if candidates < 1.0 || candidates.fract() != 0.0 {
            return Err(bad(format!(
                "Segmentation NumberOfMaximumFiducialPointCandidates = {candidates}: expected a whole number, at least 1"
            )));
        }
        let spacing = number("ApproximateSpacingMmPerPixel")?;
        if spacing <= 0.0 || !spacing.is_finite() {
            return Err(bad(format!("Segmentation ApproximateSpacingMmPerPixel = {spacing}: expected a positive spacing (mm per pixel)")));
        }
        // Settings a phantom's file could get wrong in ways the search would not survive (NaN
        // comparisons, kernels of millions of pixels): refused here, by name.
        let finite = |attr: &str, lo: f64, hi: f64| -> Result<f64, CalibError> {
            let v = number(attr)?;
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(v)
            } else {
                Err(bad(format!("Segmentation {attr} = {v}: expected a number from {lo} to {hi}")))
            }
        };
        let pixels = |attr: &str, most: f64| -> Result<f64, CalibError> {
            let mm = finite(attr, 0.0, f64::MAX)?;
            let px = mm / spacing;
            if px > most {
                return Err(bad(format!(
                    "Segmentation {attr} = {mm} mm is {px:.0} pixels at ApproximateSpacingMmPerPixel {spacing}: expected at most {most} pixels"
                )));
            }
            Ok(mm)
        };
        for (k, nwire) in patterns.iter().enumerate() {
            if let Some(w) = nwire.wires.iter().find(|w| (w.back - w.front).norm() < 1e-6) {
                return Err(bad(format!("Pattern {}: wire {} has the same front and back end points", k + 1, w.name)));
            }
            super::calibrate::diagonal_crossings(nwire).map_err(|e| bad(format!("Pattern {}: not an N-wire: {e}", k + 1)))?;
        }
        let segmentation = SegmentationSettings {
            approximate_spacing_mm_per_pixel: spacing,
            morphological_opening_circle_radius_mm: pixels("MorphologicalOpeningCircleRadiusMm", 64.0)?,
            morphological_opening_bar_size_mm: pixels("MorphologicalOpeningBarSizeMm", 256.0)?,
            clip_origin: pair("ClipRectangleOrigin", Some([0, 0]))?,
            clip_size: pair("ClipRectangleSize", Some([0, 0]))?,
            max_line_pair_distance_error_percent: finite("MaxLinePairDistanceErrorPercent", 0.0, 100.0)?,
            angle_tolerance_deg: finite("AngleToleranceDegrees", 0.0, 180.0)?,
            max_angle_difference_deg: finite("MaxAngleDifferenceDegrees", 0.0, 180.0)?,
            min_theta_deg: finite("MinThetaDegrees", -180.0, 180.0)?,
            max_theta_deg: finite("MaxThetaDegrees", -180.0, 180.0)?,
            max_line_shift_mm: pixels("MaxLineShiftMm", 4096.0)?,
            threshold_image_percent: finite("ThresholdImagePercent", 0.0, 100.0)?,
            collinear_points_max_distance_from_line_mm: pixels("CollinearPointsMaxDistanceFromLineMm", 256.0)?,
            use_original_image_intensity_for_dot_intensity_score: flag("UseOriginalImageIntensityForDotIntensityScore")?,
            number_of_maximum_fiducial_point_candidates: candidates as usize,
        };
        Ok(PhantomSetup { phantom: Phantom { name, version, patterns }, segmentation })
    }
}

fn point(text: &str) -> Option<Point3<f64>> {
    let v: Vec<f64> = text.split_whitespace().map(|x| x.parse().ok()).collect::<Option<_>>()?;
    (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| Point3::new(v[0], v[1], v[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_phantom_parses() {
        for (name, _) in BUILTIN {
            let setup = PhantomSetup::named_or_file(name).unwrap();
            assert_eq!(setup.phantom.patterns.len(), 3, "{name}");
        }
        let fcal2 = PhantomSetup::named_or_file("FCAL2").unwrap();
        assert_eq!(fcal2.phantom.version, "2.0");
        assert_eq!(fcal2.phantom.patterns[1].wires[1].name, "5:H3_l3");
        assert_eq!(fcal2.phantom.patterns[1].wires[1].back, Point3::new(55.0, 40.0, 10.0));
        assert_eq!(fcal2.segmentation.number_of_maximum_fiducial_point_candidates, 20);
        assert_eq!(fcal2.segmentation.clip_size, [766, 562]);
    }

    #[test]
    fn a_bad_definition_names_its_field() {
        let text = include_str!("../../phantoms/fcal2.xml").replace("EndPointBack=\"60.0 40.0 20.0\"", "EndPointBack=\"60.0 forty 20.0\"");
        let e = PhantomSetup::parse(&text, "p.xml").unwrap_err().to_string();
        assert!(e.contains("p.xml") && e.contains("Pattern 1 Wire 3 EndPointBack"), "{e}");
        let text = include_str!("../../phantoms/fcal2.xml")
            .replace("<Wire Name=\"9:M1_m1\" EndPointFront=\"60.0 0.0 20.0\" EndPointBack=\"60.0 40.0 20.0\" />", "");
        let e = PhantomSetup::parse(&text, "p.xml").unwrap_err().to_string();
        assert!(e.contains("Pattern 1: 2 wires"), "{e}");
        let fcal2 = include_str!("../../phantoms/fcal2.xml");
        for (from, to, expected) in [
            ("MorphologicalOpeningBarSizeMm=\"2.0\"", "MorphologicalOpeningBarSizeMm=\"2000\"", "at most 256 pixels"),
            ("ThresholdImagePercent=\"10\"", "ThresholdImagePercent=\"NaN\"", "ThresholdImagePercent"),
            ("AngleToleranceDegrees=\"10\"", "AngleToleranceDegrees=\"-3\"", "AngleToleranceDegrees"),
            ("EndPointFront=\"55.0 0.0 20.0\"", "EndPointFront=\"55.0 0.0 21.0\"", "Pattern 1: not an N-wire"),
            ("EndPointFront=\"60.0 0.0 20.0\"", "EndPointFront=\"60.0 40.0 20.0\"", "same front and back"),
        ] {
            assert!(fcal2.contains(from), "{from}");
            let e = PhantomSetup::parse(&fcal2.replacen(from, to, 1), "p.xml").unwrap_err().to_string();
            assert!(e.contains("p.xml") && e.contains(expected), "{to}: {e}");
        }
        // Garbage, a file cut short, and an XML file of another kind.
        for (text, expected) in [
            ("\u{1}\u{2}PNG not XML at all", "not XML"),
            (&fcal2[..fcal2.len() / 2], "not XML"),
            ("<PlusConfiguration><Segmentation/></PlusConfiguration>", "no PhantomDefinition"),
            (&fcal2.replace("<Segmentation", "<Ignored"), "no Segmentation"),
        ] {
            let e = PhantomSetup::parse(text, "p.xml").unwrap_err().to_string();
            assert!(e.contains("p.xml") && e.contains(expected), "{e}");
        }
        let e = PhantomSetup::named_or_file("/nonexistent/phantom.xml").unwrap_err().to_string();
        assert!(e.contains("/nonexistent/phantom.xml") && e.contains("fcal2"), "{e}");
    }
}
