//! A checkpoint file bound to its run and to its own bytes: the checksum of the run's
//! `params.json` (written once, when the run's folder is made, and never by a resume) and of
//! the file's tensors, kept in the file's metadata and checked when a run resumes. An edited
//! `params.json`, a state or replay chunk copied from another run, or a flipped byte is then
//! refused, naming what does not match, instead of training a hybrid. The file also keeps the
//! length and checksum of the run's metrics.csv as it was then (every row it counts is
//! written before it): a row edited in place or copied from another run is refused too.
use std::collections::HashMap;
use std::path::Path;

use crate::folder::Folder;

use safetensors::tensor::SafeTensors;

use crate::error::{Error, Result};

/// The metadata key of the run's `params.json` checksum.
pub const PARAMS_KEY: &str = "params_crc32c";
/// The metadata key of the tensors' checksum.
pub const TENSORS_KEY: &str = "tensors_crc32c";
/// The metadata key of metrics.csv's length and checksum (`<bytes>:<crc>`).
pub const METRICS_KEY: &str = "metrics_csv_crc32c";
/// The metadata key of the settings `params.json` recorded (its `args`, as JSON): what a
/// refusal names when params.json was edited.
pub const ARGS_KEY: &str = "params_args";

/// metrics.csv's bytes, none when it is not there yet.
fn metrics(run: &Folder) -> Result<Vec<u8>> {
    let raw = run.read(crate::log::METRICS_CSV, crate::input_file::MAX_INPUT_BYTES)?;
    Ok(raw.unwrap_or_default())
}

/// The run's `params.json`, as its bytes.
fn params(run: &Folder) -> Result<Vec<u8>> {
    run.read("params.json", 1 << 20)?
        .ok_or_else(|| Error::bad_file(run.join("params.json"), "(file)", "no such file"))
}

/// The `args` object of a params.json's bytes (empty when it has none).
fn args_of(raw: &[u8]) -> serde_json::Map<String, serde_json::Value> {
    serde_json::from_slice::<serde_json::Value>(raw)
        .ok()
        .and_then(|v| v.get("args")?.as_object().cloned())
        .unwrap_or_default()
}

/// The settings whose values differ between the recorded `args` and params.json's now
/// (`seed 1 → 7`), for the message of a refused resume.
fn changed_settings(recorded: &str, now: &[u8]) -> String {
    let before: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(recorded).unwrap_or_default();
    let after = args_of(now);
    let mut keys: Vec<&String> = before.keys().chain(after.keys()).collect();
    keys.sort();
    keys.dedup();
    let missing = serde_json::Value::String("(none)".into());
    let changed: Vec<String> = keys
        .into_iter()
        .filter(|k| before.get(*k) != after.get(*k))
        .map(|k| {
            let (b, a) = (
                before.get(k).unwrap_or(&missing),
                after.get(k).unwrap_or(&missing),
            );
            format!("{k} {b} → {a}")
        })
        .collect();
    if changed.is_empty() {
        String::new()
    } else {
        format!(" (settings changed: {})", changed.join(", "))
    }
}

/// crc32c of tensors (name, bytes), in name order (the order a file's layout does not fix).
pub fn tensors_crc<'a>(tensors: impl Iterator<Item = (&'a str, &'a [u8])>) -> String {
    let mut sorted: Vec<(&str, &[u8])> = tensors.collect();
    sorted.sort_by_key(|(name, _)| *name);
    let crc = sorted.iter().fold(0u32, |crc, (name, data)| {
        crc32c::crc32c_append(crc32c::crc32c_append(crc, name.as_bytes()), data)
    });
    format!("{crc:08x}")
}

/// The checksums of a checkpoint file about to be written into `run`.
pub fn stamp(
    run: &Folder,
    tensors: &[(String, Vec<usize>, Vec<u8>)],
) -> Result<[(&'static str, String); 4]> {
    let crc = tensors_crc(tensors.iter().map(|(n, _, d)| (n.as_str(), d.as_slice())));
    let rows = metrics(run)?;
    let rows = format!("{}:{:08x}", rows.len(), crc32c::crc32c(&rows));
    let raw = params(run)?;
    let args = serde_json::Value::Object(args_of(&raw)).to_string();
    Ok([
        (PARAMS_KEY, format!("{:08x}", crc32c::crc32c(&raw))),
        (TENSORS_KEY, crc),
        (METRICS_KEY, rows),
        (ARGS_KEY, args),
    ])
}

/// Checks a checkpoint file read from `path` in `run` against its checksums. A file
/// without them (an earlier mjil's) is taken as it is.
pub fn check(path: &Path, run: &Folder, raw: &[u8], meta: &HashMap<String, String>) -> Result<()> {
    let bad = |field: &str, message: String| Error::BadFile {
        path: path.to_path_buf(),
        field: format!("metadata.{field}"),
        message,
    };
    if let Some(want) = meta.get(TENSORS_KEY) {
        let st = SafeTensors::deserialize(raw)
            .map_err(|e| bad(TENSORS_KEY, format!("not a safetensors file: {e}")))?;
        let all = st.tensors();
        let got = tensors_crc(all.iter().map(|(n, t)| (n.as_str(), t.data())));
        if &got != want {
            return Err(bad(
                TENSORS_KEY,
                format!(
                    "the tensors' checksum is {got}, the file says {want}: the file is damaged; \
                     remove the run's checkpoint/ to start the run over"
                ),
            ));
        }
    }
    if let Some(want) = meta.get(PARAMS_KEY) {
        let now = params(run)?;
        let got = format!("{:08x}", crc32c::crc32c(&now));
        if &got != want {
            let changed = meta
                .get(ARGS_KEY)
                .map_or(String::new(), |recorded| changed_settings(recorded, &now));
            return Err(bad(
                PARAMS_KEY,
                format!(
                    "written for a params.json of checksum {want}, but {}'s is {got}{changed}: \
                     params.json was edited after the run started, or this file comes from \
                     another run; a resume continues only the run that wrote its checkpoint",
                    run.join("params.json").display()
                ),
            ));
        }
    }
    if let Some(want) = meta.get(METRICS_KEY) {
        // Rows are only appended, and a resume keeps every row a checkpoint counts: the
        // file's start is what it was when this checkpoint was written.
        let rows = metrics(run)?;
        let (len, crc) = want.split_once(':').unwrap_or((want, ""));
        let len: usize = len.parse().unwrap_or(usize::MAX);
        let got = rows
            .get(..len)
            .map(|r| format!("{:08x}", crc32c::crc32c(r)));
        if got.as_deref() != Some(crc) {
            return Err(Error::BadFile {
                path: run.join(crate::log::METRICS_CSV),
                field: "rows".into(),
                message: format!(
                    "its first {len} bytes, the rows {} counts, were changed after the run \
                     wrote them (or come from another run); a resume continues only the rows \
                     its checkpoint was written after",
                    path.display()
                ),
            });
        }
    }
    Ok(())
}
