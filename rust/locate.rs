//! Where the expert files are: `MJIL_EXPERTS`, else `experts/`, else `../shared/experts`.
use std::path::PathBuf;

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
