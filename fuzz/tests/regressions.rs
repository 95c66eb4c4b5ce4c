//! Every input the fuzzer ever found breaking a decoder (`fuzz/regressions/<decoder>/`), run
//! through its decoder again: each must now be refused or read without a panic, and an error
//! must name its file (the targets' own checks).

use std::panic::AssertUnwindSafe;

#[test]
fn every_input_that_broke_a_decoder_now_goes_through_it() {
    let root = sonotrack_fuzz::find_repo(&std::env::current_dir().unwrap()).expect("the repository");
    let scratch =
        sonotrack_fuzz::Scratch::new(std::env::temp_dir().join(format!("sonotrack-fuzz-regressions-{}", std::process::id()))).unwrap();
    let mut ran = 0;
    for entry in std::fs::read_dir(root.join("fuzz/regressions")).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let target = sonotrack_fuzz::target(&name).unwrap_or_else(|| panic!("fuzz/regressions/{name}: no such decoder"));
        for input in std::fs::read_dir(&dir).unwrap() {
            let path = input.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            let r = std::panic::catch_unwind(AssertUnwindSafe(|| (target.run)(&bytes, &scratch)));
            assert!(r.is_ok(), "{} breaks {name} again", path.display());
            ran += 1;
        }
    }
    assert!(ran >= 10, "only {ran} regression inputs");
    std::fs::remove_dir_all(&scratch.dir).ok();
}
