//! The scan reader (PLY ASCII and binary, `x y z label` text); a scan that reads must also become a part cloud.
#![no_main]

use std::path::Path;

use artigraph::scan::{Scan, Up};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(scan) = Scan::parse(Path::new("scan.ply"), data, None) {
        let cloud = scan.part_cloud(Up::Z);
        assert_eq!(cloud.points.len(), scan.points.len());
    }
});
