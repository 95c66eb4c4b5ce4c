//! The fuzzing command's short run, as CI makes it: every decoder through 5 000 inputs, each in
//! its watched worker, with no panic, abort or time-out; and the watch itself shown to count a
//! worker that dies.

use std::process::Command;

#[test]
fn every_decoder_takes_5000_mutated_inputs_without_a_failure() {
    let findings = std::env::temp_dir().join(format!("sonotrack-fuzz-findings-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_sonotrack-fuzz"))
        .args(["run", "--execs", "5000", "--seed", "20261217", "--timeout-ms", "20000"])
        .arg("--findings")
        .arg(&findings)
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{table}{}", String::from_utf8_lossy(&out.stderr));
    for t in sonotrack_fuzz::targets::ALL {
        let row =
            table.lines().find(|l| l.starts_with(&format!("| {} |", t.name))).unwrap_or_else(|| panic!("no row for {}: {table}", t.name));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], "5000", "{row}");
        assert_eq!(&cells[4..7], ["0", "0", "0"], "{row}");
    }
    assert!(!findings.exists(), "nothing kept when nothing broke");
}

#[test]
fn a_worker_that_runs_out_of_memory_is_counted_and_its_input_kept() {
    // A memory limit no decoder of a session can live within: every worker aborts on its first
    // allocation past it, and each abort is counted with its input, the run going on after it.
    let findings = std::env::temp_dir().join(format!("sonotrack-fuzz-oom-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_sonotrack-fuzz"))
        .args(["run", "--execs", "3", "--target", "session", "--memory-limit-mib", "0"])
        .arg("--findings")
        .arg(&findings)
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{table}");
    let row = table.lines().find(|l| l.starts_with("| session |")).expect(&table);
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    assert_eq!((cells[2], cells[5]), ("3", "3"), "three inputs, three aborts: {row}");
    assert!(table.contains("memory allocation"), "the abort's reason: {table}");
    let kept = std::fs::read_dir(&findings).unwrap().count();
    assert_eq!(kept, 3, "each input that killed a worker is kept");
    std::fs::remove_dir_all(&findings).ok();
}
