//! Where the expert files are: `MJIL_EXPERTS`, else `experts/`, else `../shared/experts`;
//! and the course's paths (`cs285/policies/experts/Ant.pkl`) resolved through them.
use std::path::{Path, PathBuf};

/// The first expert folder that exists; on failure, the places tried.
pub fn experts_dir() -> Result<PathBuf, String> {
    let mut tried = Vec::new();
    if let Some(dir) = std::env::var_os("MJIL_EXPERTS") {
        let dir = PathBuf::from(dir);
        if dir.is_dir() {
            return Ok(dir);
        }
        tried.push(format!("MJIL_EXPERTS={}", dir.display()));
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let candidates = [
        PathBuf::from("experts"),
        root.join("experts"),
        root.join("../shared/experts"),
    ];
    for dir in candidates {
        let has_pkl = std::fs::read_dir(&dir)
            .map(|rd| {
                rd.flatten()
                    .any(|e| e.path().extension().is_some_and(|x| x == "pkl"))
            })
            .unwrap_or(false);
        if has_pkl {
            return Ok(dir.canonicalize().unwrap_or(dir));
        }
        tried.push(dir.display().to_string());
    }
    Err(tried.join(", "))
}

/// `<experts>/<name>` if the folder and the file exist.
pub fn expert_file(name: &str) -> Result<PathBuf, String> {
    let dir = experts_dir()?;
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(format!("{} does not exist", path.display()))
    }
}

/// An expert file as given on a command line: the path itself when it exists (or names a
/// Minari dataset, `minari:<id>`), else (for a
/// relative path) its file name in the expert folders (so the homework's `cs285/policies/experts/Ant.pkl` or a bare
/// `Ant.pkl` work from anywhere). A miss says every place it looked.
pub fn resolve_expert_path(given: &Path) -> Result<PathBuf, String> {
    // A Minari dataset's id is read from Minari's own folder, not looked for here.
    if given.exists() || crate::run::minari::dataset_id(given).is_some() {
        return Ok(given.to_path_buf());
    }
    // Only relative paths (the course's `cs285/...`, a bare name) are looked for elsewhere:
    // an absolute path that does not exist is a mistake to report, not to work around.
    let name = given.file_name().and_then(|n| n.to_str());
    let Some(name) = name.filter(|_| given.is_relative()) else {
        return Err(format!("{}: no such file", given.display()));
    };
    let mut tried = vec![given.display().to_string()];
    if let Some(dir) = std::env::var_os("MJIL_EXPERTS") {
        tried.push(PathBuf::from(dir).join(name).display().to_string());
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for dir in [
        PathBuf::from("experts"),
        root.join("experts"),
        root.join("../shared/experts"),
    ] {
        tried.push(dir.join(name).display().to_string());
    }
    if let Ok(dir) = experts_dir() {
        let candidate = dir.join(name);
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    tried.dedup();
    Err(format!(
        "{}: no such file; looked for {name} in: {} (set MJIL_EXPERTS to the folder that holds it)",
        given.display(),
        tried.join(", ")
    ))
}
