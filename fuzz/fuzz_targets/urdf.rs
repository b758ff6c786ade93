//! The URDF loader with its limit patch: any bytes as `mobility.urdf` give an object or an error naming the file.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("artigraph-fuzz-urdf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    let _ = artigraph::asset::supply_limit_attributes(&String::from_utf8_lossy(data));
    std::fs::write(dir.join("mobility.urdf"), data).unwrap();
    if let Ok(object) = artigraph::asset::load_object(dir) {
        let _ = object.topological_order();
    }
});
