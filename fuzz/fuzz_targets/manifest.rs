//! Any bytes given to the manifest loader give a manifest or diagnostics, never a panic, and
//! every diagnostic renders.

#![no_main]

use libfuzzer_sys::fuzz_target;
use photomatch::manifest::{Source, from_source};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let source = Source { file: "fuzz.yaml".into(), text: text.to_string() };
    if let Err(d) = from_source(source, "/nonexistent-fuzz-dir".into()) {
        assert!(!d.0.is_empty());
        let _ = d.to_string();
    }
});
