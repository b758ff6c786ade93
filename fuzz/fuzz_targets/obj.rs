//! OBJ meshes through the mesh loader; a mesh that loads must also measure (every face names real vertices).
#![no_main]

use std::path::Path;

use artigraph::asset::TriMesh;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = TriMesh::parse_obj(Path::new("link.obj"), data) {
        let _ = mesh.area();
        let _ = mesh.triangle_areas();
    }
});
