//! A TensorBoard event-file writer for scalars and images: TFRecord framing (masked CRC-32C) around
//! hand-encoded `Event` protos, which is all `tensorboard --logdir` needs to plot them.
use std::sync::Arc;

use crate::error::Result;
use crate::folder::Folder;
use crate::outputs::AppendLog;

/// Records are gathered in memory and appended together at `flush`, whole, so the file never
/// ends inside a record (TensorBoard would stop reading there).
pub struct EventWriter {
    dir: Arc<Folder>,
    /// Made at the first flush with records to write, so a run that logs nothing (a finished
    /// run resumed, one that fails before its first row) leaves no empty event file.
    out: Option<AppendLog>,
    pending: Vec<u8>,
}

fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn field_bytes(field: u32, bytes: &[u8], out: &mut Vec<u8>) {
    varint(((field << 3) | 2) as u64, out);
    varint(bytes.len() as u64, out);
    out.extend_from_slice(bytes);
}

/// `Event { wall_time = 1, step = 2, file_version = 3 | summary = 5 }`.
fn event(wall_time: f64, step: i64, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut e = Vec::new();
    varint((1 << 3) | 1, &mut e);
    e.extend_from_slice(&wall_time.to_le_bytes());
    varint(2 << 3, &mut e);
    varint(step as u64, &mut e);
    body(&mut e);
    e
}

/// A TFRecord: the length, its masked CRC-32C, the data, its masked CRC-32C.
fn framed(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut buf = Vec::with_capacity(data.len() + 16);
    buf.extend_from_slice(&len);
    buf.extend_from_slice(&masked_crc(&len).to_le_bytes());
    buf.extend_from_slice(data);
    buf.extend_from_slice(&masked_crc(data).to_le_bytes());
    buf
}

fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl EventWriter {
    /// A writer of `events.out.tfevents.<time>.<host>` in the run's folder `dir`, made when
    /// it first has records to write.
    pub fn create(dir: Arc<Folder>) -> Result<EventWriter> {
        Ok(EventWriter {
            dir,
            out: None,
            pending: Vec::new(),
        })
    }

    /// The file, made now, holding its version event (never empty).
    fn open(&self) -> Result<AppendLog> {
        let host = std::fs::read_to_string("/etc/hostname")
            .map(|h| h.trim().to_string())
            .unwrap_or_else(|_| "localhost".into());
        let stamp = now() as u64;
        // A resumed run may start a second file within the same second as the first.
        let mut name = format!("events.out.tfevents.{stamp}.{host}");
        for k in 1.. {
            if !self.dir.has(&name) {
                break;
            }
            name = format!("events.out.tfevents.{stamp}.{host}.{k}");
        }
        let first = event(now(), 0, |e| field_bytes(3, b"brain.Event:2", e));
        self.dir.append_new(&name, &framed(&first))
    }

    fn record(&mut self, data: &[u8]) -> Result<()> {
        self.pending.extend_from_slice(&framed(data));
        Ok(())
    }

    /// `Summary { value = 1: Value { tag = 1, simple_value = 2 } }` at `step`.
    pub fn scalar(&mut self, tag: &str, value: f64, step: i64) -> Result<()> {
        let mut v = Vec::new();
        field_bytes(1, tag.as_bytes(), &mut v);
        varint((2 << 3) | 5, &mut v);
        v.extend_from_slice(&(value as f32).to_le_bytes());
        let mut summary = Vec::new();
        field_bytes(1, &v, &mut summary);
        let e = event(now(), step, |e| field_bytes(5, &summary, e));
        self.record(&e)
    }

    /// `Summary { value = 1: Value { tag = 1, image = 4: Image { height = 1, width = 2,
    /// colorspace = 3, encoded_image_string = 4 } } }`: an encoded PNG or (animated) GIF, as
    /// tensorboardX's `add_video` writes a video.
    pub fn image(
        &mut self,
        tag: &str,
        (width, height): (usize, usize),
        encoded: &[u8],
        step: i64,
    ) -> Result<()> {
        let mut img = Vec::new();
        for (field, v) in [(1u32, height as u64), (2, width as u64), (3, 3)] {
            varint((field << 3) as u64, &mut img);
            varint(v, &mut img);
        }
        field_bytes(4, encoded, &mut img);
        let mut v = Vec::new();
        field_bytes(1, tag.as_bytes(), &mut v);
        field_bytes(4, &img, &mut v);
        let mut summary = Vec::new();
        field_bytes(1, &v, &mut summary);
        let e = event(now(), step, |e| field_bytes(5, &summary, e));
        self.record(&e)
    }

    /// Appends the records gathered since the last flush, as one whole write.
    pub fn flush(&mut self) -> Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        if self.out.is_none() {
            self.out = Some(self.open()?);
        }
        let out = self.out.as_mut().expect("opened above");
        let result = out.append(&self.pending);
        self.pending.clear();
        result
    }
}
