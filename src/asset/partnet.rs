//! The PartNet-Mobility folder format, read and written: `mobility.urdf`, `semantics.txt`, `meta.json` and
//! `textured_objs/*.obj`. Real objects and synthetic ones share it, so one loader reads both.

use std::path::{Path, PathBuf};

use super::mesh::TriMesh;
use super::object::ArticulatedObject;
use super::semantics::parse_semantics;
use super::urdf::parse_urdf;
use crate::error::{Error, Result, read_to_string};

pub const URDF_FILE: &str = "mobility.urdf";
pub const SEMANTICS_FILE: &str = "semantics.txt";
pub const META_FILE: &str = "meta.json";

/// The category when `meta.json` is absent or names none.
pub const UNKNOWN_CATEGORY: &str = "Unknown";

/// Reads the object in `dir`: its URDF, part names and category. Meshes are not read here; see [`load_geometry`].
pub fn load_object(dir: &Path) -> Result<ArticulatedObject> {
    let urdf_path = dir.join(URDF_FILE);
    let xml = read_to_string(&urdf_path)?;
    let (mut links, joints) = parse_urdf(&urdf_path, dir, &xml)?;

    let sem_path = dir.join(SEMANTICS_FILE);
    if sem_path.exists() {
        let entries = parse_semantics(&sem_path, &read_to_string(&sem_path)?)?;
        for (name, entry) in entries.iter() {
            if !links.iter().any(|l| &l.name == name) {
                return Err(Error::Semantics {
                    path: sem_path.clone(),
                    line: entry.line,
                    problem: format!("names link `{name}`, which the URDF does not define"),
                });
            }
        }
        for link in &mut links {
            link.part_name = entries.get(&link.name).map(|e| e.part_name.clone());
        }
    }

    let meta_path = dir.join(META_FILE);
    let category = if meta_path.exists() {
        let meta: serde_json::Value =
            serde_json::from_str(&read_to_string(&meta_path)?).map_err(|e| Error::Json {
                path: meta_path.clone(),
                message: e.to_string(),
            })?;
        meta.get("model_cat")
            .and_then(|v| v.as_str())
            .unwrap_or(UNKNOWN_CATEGORY)
            .to_string()
    } else {
        UNKNOWN_CATEGORY.to_string()
    };
    let id = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    ArticulatedObject::new(id, category, urdf_path, links, joints)
}

/// Each link's visual meshes merged into one mesh in the link's frame; empty for links without geometry.
pub fn load_geometry(object: &ArticulatedObject) -> Result<Vec<TriMesh>> {
    object
        .links()
        .iter()
        .map(|link| {
            let mut merged = TriMesh::default();
            for mesh in &link.meshes {
                if !mesh.path.exists() {
                    return Err(Error::Link {
                        path: object.source().to_path_buf(),
                        link: link.name.clone(),
                        problem: format!("mesh {} does not exist", mesh.path.display()),
                    });
                }
                merged.append(&TriMesh::load_obj(&mesh.path)?, &mesh.origin, &mesh.scale);
            }
            Ok(merged)
        })
        .collect()
}

/// The object folders directly under `root`, sorted; hidden ones (unfinished writes) are skipped.
pub fn object_dirs(root: &Path) -> Result<Vec<PathBuf>> {
    let mut dirs = Vec::new();
    for entry in std::fs::read_dir(root).map_err(|e| Error::io(root, e))? {
        let entry = entry.map_err(|e| Error::io(root, e))?;
        let path = entry.path();
        let hidden = entry.file_name().to_string_lossy().starts_with('.');
        if path.is_dir() && !hidden {
            dirs.push(path);
        }
    }
    dirs.sort();
    Ok(dirs)
}
