//! libFuzzer target: the input bytes are a patchboard's text, checked with
//! the in-process oracle of `fuzz/driver.rs` (no panic, every error from a
//! file placed, nothing non-finite in a valid reading, runs within budget).
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

#[path = "../driver.rs"]
mod driver;

use driver::{Case, Fuzzer};
use libfuzzer_sys::fuzz_target;

fn fuzzer() -> &'static Fuzzer {
    static FUZZER: OnceLock<Fuzzer> = OnceLock::new();
    FUZZER.get_or_init(|| {
        let boards = Path::new(env!("CARGO_MANIFEST_DIR")).join("../patchboards");
        Fuzzer::new(&boards).expect("the shipped patchboards")
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let case = Case {
        index: 0,
        kind: "libfuzzer",
        origin: "libFuzzer input".into(),
        board_name: "case.ron".into(),
        board: text.to_string(),
        part: None,
        sheet: None,
        overrides: Vec::new(),
        sets: Vec::new(),
        render: false,
        argv: None,
    };
    let verdict = fuzzer().check(&case);
    assert!(verdict.findings.is_empty(), "{:?}", verdict.findings);
});
