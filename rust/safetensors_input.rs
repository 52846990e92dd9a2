//! A safetensors input read header first: the header (bounded) is parsed and checked, the
//! tensors' byte ranges against their dtypes and shapes, the file's size against header and
//! tensors, and the tensors' total against what the reader expects of a file of its
//! metadata's settings, all before a byte of the tensors is read. A header that claims huge
//! tensors, or more than the algorithm's networks hold, costs nothing.
use std::collections::HashMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::input_file::MAX_INPUT_BYTES;

/// safetensors' own bound on a header; mjil's are a few kilobytes.
const MAX_HEADER_BYTES: u64 = 100_000_000;

/// What a reader expects of the file's tensors, given the header's metadata: their total
/// bytes at most (`None`: the reader checks the tensors itself, after the read).
pub type Expect<'a> = dyn FnOnce(&HashMap<String, String>) -> Result<Option<u64>> + 'a;

fn bad(path: &Path, field: &str, message: String) -> Error {
    Error::bad_file(path, field, message)
}

fn dtype_bytes(dtype: &str) -> Option<u64> {
    Some(match dtype {
        "BOOL" | "U8" | "I8" => 1,
        "F16" | "BF16" | "I16" | "U16" => 2,
        "F32" | "I32" | "U32" => 4,
        "F64" | "I64" | "U64" => 8,
        _ => return None,
    })
}

/// The settings `keys` of a header's metadata as numbers, `None` when one is missing or not
/// one (the reader then names it, after the read).
pub fn numbers<const N: usize>(
    meta: &HashMap<String, String>,
    keys: [&str; N],
) -> Option<[u64; N]> {
    let mut out = [0; N];
    for (o, k) in out.iter_mut().zip(keys) {
        *o = meta.get(k)?.parse().ok()?;
    }
    Some(out)
}

/// The bytes of `(rows, cols)` F32 matrices and vectors, summed, `None` past u64.
pub fn f32_bytes_of(shapes: &[(u64, u64)]) -> Option<u64> {
    shapes.iter().try_fold(0u64, |acc, &(r, c)| {
        acc.checked_add(r.checked_mul(c)?.checked_mul(4)?)
    })
}

/// The bytes of the safetensors file at `path` (a regular file), checked as `read` checks.
pub fn read_path(path: &Path, expect: Box<Expect<'_>>) -> Result<Vec<u8>> {
    read(crate::input_file::open_regular(path)?, path, expect)
}

/// The bytes of the safetensors file `f` (named `path` in messages), checked as this
/// module says before its tensors are read.
pub fn read(mut f: File, path: &Path, expect: Box<Expect<'_>>) -> Result<Vec<u8>> {
    let size = crate::input_file::regular_metadata(&f, path)?.len();
    let mut len = [0u8; 8];
    f.read_exact(&mut len)
        .map_err(|_| bad(path, "header", "shorter than a safetensors header".into()))?;
    let n = u64::from_le_bytes(len);
    if n > MAX_HEADER_BYTES || 8 + n > size {
        return Err(bad(
            path,
            "header",
            format!("declares a {n}-byte header in a file of {size} bytes"),
        ));
    }
    let mut raw = Vec::with_capacity(8 + n as usize);
    raw.extend_from_slice(&len);
    (&mut f)
        .take(n)
        .read_to_end(&mut raw)
        .map_err(|e| Error::io(path, e))?;
    let header: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(&raw[8..])
        .map_err(|e| bad(path, "header", format!("not a safetensors header: {e}")))?;
    let (meta, total) = check_header(path, &header)?;
    if 8 + n + total != size {
        return Err(bad(
            path,
            "header",
            format!(
                "its tensors are {total} bytes after a {n}-byte header, but the file holds \
                 {size} bytes"
            ),
        ));
    }
    if let Some(want) = expect(&meta)?
        && total > want
    {
        return Err(bad(
            path,
            "header",
            format!(
                "its tensors are {total} bytes, more than the {want} a file of its settings \
                 holds"
            ),
        ));
    }
    if size > MAX_INPUT_BYTES {
        return Err(bad(
            path,
            "(file)",
            format!("holds {size} bytes, more than {MAX_INPUT_BYTES}, the limit of an input file"),
        ));
    }
    raw.reserve_exact(total as usize);
    f.take(total)
        .read_to_end(&mut raw)
        .map_err(|e| Error::io(path, e))?;
    if raw.len() as u64 != size {
        return Err(bad(path, "(file)", "changed while it was read".into()));
    }
    Ok(raw)
}

/// The metadata and the tensors' total bytes: each tensor's range of its dtype's and
/// shape's size, the ranges back to back from 0.
fn check_header(
    path: &Path,
    header: &serde_json::Map<String, serde_json::Value>,
) -> Result<(HashMap<String, String>, u64)> {
    let mut meta = HashMap::new();
    let mut ranges = Vec::new();
    for (name, v) in header {
        if name == "__metadata__" {
            for (k, v) in v.as_object().into_iter().flatten() {
                let text = v
                    .as_str()
                    .ok_or_else(|| bad(path, &format!("metadata.{k}"), "is not a string".into()))?;
                meta.insert(k.clone(), text.to_string());
            }
            continue;
        }
        let field = |what: &str| bad(path, name, format!("{what} in the header"));
        let dtype = v.get("dtype").and_then(|d| d.as_str());
        let width = dtype
            .and_then(dtype_bytes)
            .ok_or_else(|| field(&format!("dtype {dtype:?} is not a tensor dtype")))?;
        let shape: Option<Vec<u64>> = v
            .get("shape")
            .and_then(|s| s.as_array())
            .and_then(|s| s.iter().map(|d| d.as_u64()).collect());
        let bytes = shape
            .ok_or_else(|| field("no shape of whole numbers"))?
            .iter()
            .try_fold(width, |acc, &d| acc.checked_mul(d))
            .ok_or_else(|| field("a shape too large to hold"))?;
        let offsets: Option<Vec<u64>> = v
            .get("data_offsets")
            .and_then(|s| s.as_array())
            .and_then(|s| s.iter().map(|d| d.as_u64()).collect());
        let (start, end) = match offsets.as_deref() {
            Some(&[s, e]) if e >= s => (s, e),
            _ => return Err(field("no data_offsets [start, end]")),
        };
        if end - start != bytes {
            return Err(field(&format!(
                "data_offsets of {} bytes for a tensor of {bytes}",
                end - start
            )));
        }
        ranges.push((start, end, name));
    }
    ranges.sort_unstable();
    let mut at = 0;
    for &(start, end, name) in &ranges {
        if start != at {
            return Err(bad(
                path,
                name,
                format!("starts at byte {start} of the tensors, expected {at}"),
            ));
        }
        at = end;
    }
    Ok((meta, at))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(bytes: &[u8]) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.safetensors");
        std::fs::write(&path, bytes).unwrap();
        (dir, path)
    }

    fn with_header(header: &str, data: &[u8]) -> Vec<u8> {
        let mut b = (header.len() as u64).to_le_bytes().to_vec();
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(data);
        b
    }

    fn said(bytes: &[u8], want: Option<u64>) -> String {
        let (_d, path) = file(bytes);
        let f = File::open(&path).unwrap();
        match read(f, &path, Box::new(move |_| Ok(want))) {
            Ok(raw) => format!("ok {}", raw.len()),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_header_that_lies_is_refused_before_its_tensors_are_read() {
        let good =
            r#"{"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"__metadata__":{"k":"v"}}"#;
        assert!(said(&with_header(good, &[0; 8]), Some(8)).starts_with("ok"));
        // More than the reader's settings hold.
        assert!(said(&with_header(good, &[0; 8]), Some(4)).contains("more than the 4"));
        // A shape of 2^62 elements in a file of a few bytes.
        let huge = r#"{"a":{"dtype":"F32","shape":[4611686018427387904],"data_offsets":[0,8]}}"#;
        assert!(said(&with_header(huge, &[0; 8]), None).contains("too large"));
        let wrong = r#"{"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}}"#;
        assert!(said(&with_header(wrong, &[0; 8]), None).contains("for a tensor of 12"));
        let gap = r#"{"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}}"#;
        assert!(said(&with_header(gap, &[0; 8]), None).contains("expected 0"));
        // Tensors that claim more than the file holds, or a header longer than the file.
        assert!(said(&with_header(good, &[0; 4]), None).contains("the file holds"));
        let mut long = 1_000_000u64.to_le_bytes().to_vec();
        long.extend_from_slice(b"{}");
        assert!(said(&long, None).contains("header in a file of 10 bytes"));
    }
}
