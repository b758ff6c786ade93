//! `semantics.txt`: any text gives the entries or an error naming the file and line.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = artigraph::asset::parse_semantics(Path::new("semantics.txt"), &text);
});
