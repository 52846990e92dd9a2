//! `mjil report --submission DIR`: what the zip of a homework's `data/` folder would weigh
//! without videos, against the course's limit, and which kinds of file take the space.
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// The course's limit on the zipped `data/` folder, videos excluded.
pub const SUBMISSION_LIMIT: u64 = 15 * 1000 * 1000;

/// Every file under `dir` with its size.
fn files(dir: &Path, out: &mut Vec<(PathBuf, u64)>) -> Result<()> {
    for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let e = e?;
        let meta = e.metadata()?;
        if meta.is_dir() {
            files(&e.path(), out)?;
        } else if meta.is_file() {
            out.push((e.path(), meta.len()));
        }
    }
    Ok(())
}

/// The deflated size of a file, as a zip would store it.
fn deflated(path: &Path) -> Result<u64> {
    use std::io::Write;
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let mut enc = flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(&bytes)?;
    Ok(enc.finish()?.len() as u64)
}

/// What the zip of `dir` would weigh without videos, and what to drop when over the limit.
/// Sizes the submission's zip; the exit code is 1 when it is over the limit.
pub fn run(dir: &Path) -> Result<i32> {
    let mut all = Vec::new();
    files(dir, &mut all)?;
    let is_video = |p: &Path| p.extension().is_some_and(|e| e == "mp4");
    let mut kinds: Vec<(&'static str, u64, usize)> = Vec::new();
    let mut total = 0u64;
    let mut videos = 0u64;
    for (path, len) in &all {
        if is_video(path) {
            videos += len;
            continue;
        }
        let z = deflated(path)? + 100; // + the zip's per-file headers
        total += z;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let in_checkpoint = path
            .parent()
            .and_then(|d| d.file_name())
            .is_some_and(|d| d == crate::run::markers::DIR);
        let kind = if in_checkpoint {
            "checkpoint/ (what --resume needs; a finished run keeps only its marker)"
        } else if name == "dagger_data.pkl" {
            "dagger_data.pkl (rerun with --save_dagger_data only where needed)"
        } else if name.starts_with("events.out.tfevents") {
            "TensorBoard event files (rollout GIFs: --no_tb_video)"
        } else if name.ends_with(".safetensors") {
            "policy_itr_*.safetensors (--save_params)"
        } else {
            "metrics, params and figures"
        };
        match kinds.iter_mut().find(|k| k.0 == kind) {
            Some(k) => {
                k.1 += z;
                k.2 += 1;
            }
            None => kinds.push((kind, z, 1)),
        }
    }
    kinds.sort_by_key(|k| std::cmp::Reverse(k.1));
    let mb = |b: u64| b as f64 / 1e6;
    println!(
        "{}: the zip without videos would be about {:.2} MB (limit {:.0} MB); {:.1} MB of MP4s left out",
        dir.display(),
        mb(total),
        mb(SUBMISSION_LIMIT),
        mb(videos)
    );
    for (kind, z, n) in &kinds {
        println!("  {:>8.2} MB  {n:>4} files  {kind}", mb(*z));
    }
    if total > SUBMISSION_LIMIT {
        println!(
            "over the limit by {:.2} MB: drop the largest kinds above first",
            mb(total - SUBMISSION_LIMIT)
        );
        return Ok(1);
    }
    println!("within the limit");
    Ok(0)
}
