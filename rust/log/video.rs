//! Video files through the ffmpeg that `imageio-ffmpeg` ships: H.264 MP4s streamed from RGB
//! frames, the side-by-side GIF that TensorBoard shows, and decoding back (for checks).
use std::io::{Read, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use crate::error::{Error, Result};

/// TensorBoard's rollout GIFs are thumbnails, so a homework's `data/` stays small: half the
/// videos' size, at most 20 frames a second (whole episodes, at their real speed).
pub const GIF_MAX_FPS: u32 = 20;
pub const GIF_SCALE: usize = 2;

fn video_err(path: &Path, action: &'static str, message: impl std::fmt::Display) -> Error {
    Error::Video {
        path: path.to_path_buf(),
        action,
        message: message.to_string(),
    }
}

/// An MP4 being written: RGB frames go down a pipe to an ffmpeg child, which writes a
/// temporary file that `finish` renames onto the path; dropped unfinished (an error, a stop),
/// the child is killed and reaped and the temporary file removed.
pub struct Mp4Writer {
    path: PathBuf,
    tmp: PathBuf,
    child: Child,
    stdin: Option<ChildStdin>,
    frame_bytes: usize,
    frames: usize,
}

impl Mp4Writer {
    /// Starts encoding `width × height` RGB frames at `fps` into `path` (H.264, yuv420p for
    /// even sizes so every player plays it; yuv444p otherwise).
    pub fn create(
        ffmpeg: &Path,
        path: &Path,
        width: usize,
        height: usize,
        fps: u32,
    ) -> Result<Mp4Writer> {
        let pix_fmt = if width.is_multiple_of(2) && height.is_multiple_of(2) {
            "yuv420p"
        } else {
            "yuv444p"
        };
        let tmp = crate::outputs::temp_beside(path);
        // Its own process group (as every ffmpeg here): Ctrl-C stops the run, which then
        // closes the pipe so ffmpeg finishes a valid file, rather than killing it mid-write.
        // Made here, new and never through a link, so ffmpeg's -y only ever overwrites it.
        crate::outputs::create_new(&tmp)?;
        let mut cmd = Command::new(ffmpeg);
        cmd.process_group(0)
            .args(["-hide_banner", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{width}x{height}"), "-r", &fps.to_string()])
            .args(["-i", "-", "-an", "-c:v", "libx264", "-preset", "fast"])
            .args(["-pix_fmt", pix_fmt, "-movflags", "+faststart"])
            .arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        crate::folder::pass_to_child(&mut cmd, &[&tmp]);
        let mut child = cmd.spawn().map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            video_err(path, "start", format!("{}: {e}", ffmpeg.display()))
        })?;
        let stdin = child.stdin.take();
        Ok(Mp4Writer {
            path: path.to_path_buf(),
            tmp,
            child,
            stdin,
            frame_bytes: width * height * 3,
            frames: 0,
        })
    }

    /// Appends whole frames (`k × height × width × 3` bytes).
    pub fn write_frames(&mut self, rgb: &[u8]) -> Result<()> {
        if self.frame_bytes == 0 || !rgb.len().is_multiple_of(self.frame_bytes) {
            return Err(video_err(
                &self.path,
                "write",
                format!(
                    "{} bytes are not whole frames of {} bytes",
                    rgb.len(),
                    self.frame_bytes
                ),
            ));
        }
        let stdin = self.stdin.as_mut().expect("open until finish");
        if let Err(e) = stdin.write_all(rgb) {
            let detail = self.stderr_text();
            return Err(video_err(&self.path, "encode", format!("{e} {detail}")));
        }
        self.frames += rgb.len() / self.frame_bytes;
        Ok(())
    }

    fn stderr_text(&mut self) -> String {
        let mut s = String::new();
        if let Some(err) = self.child.stderr.as_mut() {
            let _ = err.read_to_string(&mut s);
        }
        s.trim().to_string()
    }

    /// Closes the pipe, waits for ffmpeg and puts the file in place; returns the number of
    /// frames written.
    pub fn finish(mut self) -> Result<usize> {
        drop(self.stdin.take());
        let status = self
            .child
            .wait()
            .map_err(|e| video_err(&self.path, "encode", e))?;
        if !status.success() {
            let detail = self.stderr_text();
            return Err(video_err(
                &self.path,
                "encode",
                format!("{status}: {detail}"),
            ));
        }
        crate::outputs::commit(&self.tmp, &self.path)?;
        Ok(self.frames)
    }
}

impl Drop for Mp4Writer {
    fn drop(&mut self) {
        // After a successful finish the child has been waited on and this is a no-op.
        drop(self.stdin.take());
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.tmp);
    }
}

fn run_ffmpeg(
    ffmpeg: &Path,
    about: &Path,
    action: &'static str,
    cmd: &mut Command,
) -> Result<Vec<u8>> {
    let out = cmd
        .process_group(0)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| video_err(about, action, format!("{}: {e}", ffmpeg.display())))?;
    if !out.status.success() {
        return Err(video_err(
            about,
            action,
            format!(
                "{}: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    Ok(out.stdout)
}

/// The videos side by side in one looping GIF, as tensorboardX's `add_video` lays out two
/// rollouts; a shorter video holds its last frame, as CS285 pads them.
pub fn gif_side_by_side(ffmpeg: &Path, videos: &[PathBuf], fps: u32) -> Result<Vec<u8>> {
    let first = videos.first().ok_or_else(|| Error::Config {
        name: "videos".into(),
        message: "a GIF needs at least one video".into(),
    })?;
    let mut cmd = Command::new(ffmpeg);
    cmd.args(["-hide_banner", "-loglevel", "error"]);
    for v in videos {
        cmd.arg("-i").arg(v);
    }
    let inputs: String = (0..videos.len()).map(|i| format!("[{i}:v]")).collect();
    let stack = if videos.len() > 1 {
        format!("{inputs}hstack=inputs={},", videos.len())
    } else {
        inputs.clone()
    };
    let rate = if fps > GIF_MAX_FPS {
        format!("fps={GIF_MAX_FPS},")
    } else {
        String::new()
    };
    let scale = format!("scale=iw/{GIF_SCALE}:-2,");
    let graph = format!("{stack}{rate}{scale}split[a][b];[a]palettegen[p];[b][p]paletteuse");
    cmd.args(["-filter_complex", &graph, "-loop", "0", "-f", "gif", "-"]);
    let inputs: Vec<&Path> = videos.iter().map(PathBuf::as_path).collect();
    crate::folder::pass_to_child(&mut cmd, &inputs);
    run_ffmpeg(ffmpeg, first, "GIF", &mut cmd)
}

/// Decodes a video into RGB frames (`frames × height × width × 3` bytes).
pub fn decode_rgb(ffmpeg: &Path, path: &Path, width: usize, height: usize) -> Result<Vec<Vec<u8>>> {
    let mut cmd = Command::new(ffmpeg);
    cmd.args(["-hide_banner", "-loglevel", "error", "-i"])
        .arg(path)
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"]);
    crate::folder::pass_to_child(&mut cmd, &[path]);
    let raw = run_ffmpeg(ffmpeg, path, "decode", &mut cmd)?;
    let frame = width * height * 3;
    if frame == 0 || !raw.len().is_multiple_of(frame) {
        return Err(video_err(
            path,
            "decode",
            format!("{} bytes are not whole {width}x{height} frames", raw.len()),
        ));
    }
    Ok(raw.chunks(frame).map(<[u8]>::to_vec).collect())
}
