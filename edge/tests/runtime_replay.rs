//! The tracker nodes on the bus against `process` on the same recording: `replay` feeds the
//! frames into shared memory, one `tracker` process per camera reads them in place, and each
//! view pose it publishes equals the one `process` wrote for that frame.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::PoseWithCovarianceStamped;
use sonotrack_shared::session::{topics, Session};

#[test]
fn tracker_nodes_fed_by_replay_give_the_poses_process_gives() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = std::env::temp_dir().join(format!("sonotrack-runtime-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (input, tracked) = (dir.join("z.mcap"), dir.join("z_tracked.mcap"));
    simulate(&SimConfig::new(Pattern::Zigzag, 21, 2.0), &input, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let out = Command::new(bin).arg("process").arg(&input).arg("--out").arg(&tracked).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let mut trackers: Vec<_> = ["left", "right"]
        .iter()
        .map(|cam| {
            let mut child = Command::new(bin)
                .args(["tracker", "--camera", cam, "--json", "--calibration"])
                .arg(&input)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let mut err = BufReader::new(child.stderr.take().unwrap());
            let mut line = String::new();
            while !line.starts_with("listening") {
                line.clear();
                assert!(err.read_line(&mut line).unwrap() > 0, "tracker {cam} ended before listening");
            }
            (child, err)
        })
        .collect();
    let replay = Command::new(bin).arg("replay").arg(&input).args(["--wait-subscribers", "2", "--speed", "1.0"]).output().unwrap();
    assert!(replay.status.success(), "{}", String::from_utf8_lossy(&replay.stderr));

    let s = Session::open(&tracked).unwrap();
    for (k, (child, mut err)) in trackers.drain(..).enumerate() {
        let out = child.wait_with_output().unwrap();
        let mut tail = String::new();
        std::io::Read::read_to_string(&mut err, &mut tail).unwrap();
        assert!(out.status.success(), "{tail}");
        assert!(tail.contains("0 missed"), "{tail}");
        let from_bus: Vec<serde_json::Value> =
            String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let from_process: HashMap<i64, nalgebra::Isometry3<f64>> = s
            .decode::<PoseWithCovarianceStamped>([topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT][k])
            .unwrap()
            .into_iter()
            .map(|(_, p)| (p.header.stamp, p.pose))
            .collect();
        let valid: Vec<&serde_json::Value> = from_bus.iter().filter(|p| p["valid"] == true).collect();
        assert_eq!(valid.len(), from_process.len(), "as many view poses on the bus as in the file");
        assert!(valid.len() > 50);
        for p in valid {
            let t = p["t"].as_i64().unwrap();
            let q = from_process.get(&t).unwrap_or_else(|| panic!("no view pose at {t} in the processed file"));
            let v = |key: &str, i: usize| p[key][i].as_f64().unwrap();
            for i in 0..3 {
                // The file stores metres: a rounding of 1e-12 mm at most.
                assert!((v("translation_mm", i) - q.translation.vector[i]).abs() < 1e-9, "{p} vs {q:?}");
            }
            let r = q.rotation.quaternion();
            let dot = v("rotation_xyzw", 0) * r.i + v("rotation_xyzw", 1) * r.j + v("rotation_xyzw", 2) * r.k + v("rotation_xyzw", 3) * r.w;
            assert!(dot.abs() > 1.0 - 1e-12, "{p} vs {q:?}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
