//! Reads scalars back from TensorBoard event files (TFRecord framing, `Event` protos with
//! `simple_value` or float-tensor summaries), for `mjil plot` on runs without a metrics.csv.
use std::path::Path;

use crate::error::{Error, Result};

/// (tag, step, value) triples in file order.
pub type Scalars = Vec<(String, i64, f64)>;

fn varint(buf: &[u8], pos: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *buf.get(*pos)?;
        *pos += 1;
        v |= ((b & 0x7f) as u64) << shift;
        if b & 0x80 == 0 {
            return Some(v);
        }
    }
    None
}

/// One protobuf field: (field number, wire type, payload bytes, varint value).
type Field<'a> = (u64, u8, &'a [u8], u64);

/// The fields of one protobuf message.
fn fields(buf: &[u8]) -> Option<Vec<Field<'_>>> {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < buf.len() {
        let key = varint(buf, &mut pos)?;
        let (field, wire) = (key >> 3, (key & 7) as u8);
        match wire {
            0 => out.push((field, 0, &buf[0..0], varint(buf, &mut pos)?)),
            1 => {
                let b = buf.get(pos..pos + 8)?;
                pos += 8;
                out.push((field, 1, b, 0));
            }
            2 => {
                let len = varint(buf, &mut pos)? as usize;
                let b = buf.get(pos..pos + len)?;
                pos += len;
                out.push((field, 2, b, 0));
            }
            5 => {
                let b = buf.get(pos..pos + 4)?;
                pos += 4;
                out.push((field, 5, b, 0));
            }
            _ => return None,
        }
    }
    Some(out)
}

fn f32_at(b: &[u8]) -> f64 {
    f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
}

/// Every scalar of one event file.
pub fn read_scalars(path: &Path) -> Result<Scalars> {
    let raw = crate::input_file::read_input(path)?;
    let corrupt = |what: &str| Error::BadFile {
        path: path.to_path_buf(),
        field: "record".into(),
        message: format!("not a TensorBoard event file ({what})"),
    };
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < raw.len() {
        let len_bytes = raw
            .get(pos..pos + 8)
            .ok_or_else(|| corrupt("truncated length"))?;
        let len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes")) as usize;
        let data = raw
            .get(pos + 12..pos + 12 + len)
            .ok_or_else(|| corrupt("truncated record"))?;
        pos += 12 + len + 4;
        let event = fields(data).ok_or_else(|| corrupt("bad event"))?;
        let step = event
            .iter()
            .find(|f| f.0 == 2 && f.1 == 0)
            .map_or(0, |f| f.3 as i64);
        for (_, _, summary, _) in event.iter().filter(|f| f.0 == 5 && f.1 == 2) {
            for (_, _, value, _) in fields(summary)
                .ok_or_else(|| corrupt("bad summary"))?
                .iter()
                .filter(|f| f.0 == 1 && f.1 == 2)
            {
                let v = fields(value).ok_or_else(|| corrupt("bad value"))?;
                let tag = v
                    .iter()
                    .find(|f| f.0 == 1 && f.1 == 2)
                    .map(|f| String::from_utf8_lossy(f.2).into_owned());
                let simple = v.iter().find(|f| f.0 == 2 && f.1 == 5).map(|f| f32_at(f.2));
                // TF2 writers put scalars in a TensorProto (field 8): float_val (5), packed or not.
                let tensor = v
                    .iter()
                    .find(|f| f.0 == 8 && f.1 == 2)
                    .and_then(|f| fields(f.2)?.iter().find(|g| g.0 == 5).map(|g| f32_at(g.2)));
                if let (Some(tag), Some(value)) = (tag, simple.or(tensor)) {
                    out.push((tag, step, value));
                }
            }
        }
    }
    Ok(out)
}
