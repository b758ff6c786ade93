//! Atomic file writes: a kill mid-write leaves the old file or none, never half of one.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes `bytes` to a sibling temporary file, syncs it, then renames it over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let mut file = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
    file.write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
    file.sync_all().map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Saves a Burn module's record to `path` through a hidden temporary file and a rename.
pub fn save_module_atomic<M: burn::module::Module>(module: M, path: &Path) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    module.save_file(&tmp).map_err(|e| Error::Invalid {
        path: tmp.clone(),
        problem: format!("cannot write the module: {e}"),
    })?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Loads a record written by [`save_module_atomic`] into `module`; a record from another config is an error that
/// names the file and what it should have held.
pub fn load_module_checked<M: burn::module::Module>(
    module: M,
    path: &Path,
    what: &str,
) -> Result<M> {
    module.try_load_file(path).map_err(|e| Error::Invalid {
        path: path.to_path_buf(),
        problem: format!("cannot load the {what} with this config: {e}"),
    })
}
