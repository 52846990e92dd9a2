//! Rollout videos as CS285 logs them: `MAX_NVIDEO` episodes whose states are kept, drawn by
//! Gymnasium's renderer, written as `eval_rollouts_itr<N>_<k>.mp4` and as one side-by-side
//! GIF under the TensorBoard tag `eval_rollouts`.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::ProgressBar;
use mjil_bindings::render::{Renderer, ffmpeg_exe};

use super::rollout::{Actor, StateLog, derive_seed, sample_trajectory_states};
use crate::env::{Env, EnvOptions, EnvSpec};
use crate::error::{Error, Result};
use crate::log::{EventWriter, Mp4Writer, gif_side_by_side};

/// CS285's `MAX_NVIDEO`: rollouts recorded per video iteration.
pub const MAX_NVIDEO: usize = 2;
/// The TensorBoard tag of CS285's eval videos.
pub const VIDEO_TAG: &str = "eval_rollouts";
/// Frames handed to the renderer per call: few enough for a smooth progress bar and little
/// memory, many enough that the call overhead is nothing.
const CHUNK: usize = 50;

/// How frames are drawn. `shadowsize` 0 keeps the model's own (4096 in Gymnasium's assets).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct VideoSettings {
    pub width: usize,
    pub height: usize,
    pub shadowsize: usize,
}

impl Default for VideoSettings {
    /// CS285's 250×250. A 1024² shadow map instead of 4096² halves the CPU cost of a frame
    /// and changes 0.1% of pixels by more than 8/255, far below what H.264 itself changes.
    fn default() -> VideoSettings {
        VideoSettings {
            width: 250,
            height: 250,
            shadowsize: 1024,
        }
    }
}

/// An episode to draw: frame t shows what Gymnasium's env holds when CS285 renders before
/// action t, i.e. right after the step from state t−1 (or the reset for t = 0).
#[derive(Debug, Clone, Default)]
pub struct StateEpisode {
    pub states: StateLog,
    pub frames: usize,
    pub total_reward: f64,
}

/// Runs one episode with `actor`, keeping its states and actions.
pub fn record_episode(
    env: &mut dyn Env,
    actor: &Actor<'_>,
    max_path_length: usize,
    seed: u64,
) -> Result<StateEpisode> {
    let mut states = StateLog::default();
    let path = sample_trajectory_states(env, actor, max_path_length, seed, Some(&mut states))?;
    Ok(StateEpisode {
        frames: path.len(),
        total_reward: path.total_reward(),
        states,
    })
}

/// Gymnasium's renderer for one env plus the ffmpeg that encodes its frames.
pub struct VideoRecorder {
    renderer: Renderer,
    ffmpeg: PathBuf,
    nq: usize,
    nv: usize,
    nu: usize,
    /// Gymnasium's `metadata["render_fps"]`: `round(1 / dt)`.
    pub fps: u32,
    pub settings: VideoSettings,
}

impl VideoRecorder {
    /// Fails with what to install when no GL backend renders here.
    pub fn new(spec: &EnvSpec, options: &EnvOptions, settings: VideoSettings) -> Result<Self> {
        if settings.width == 0 || settings.height == 0 {
            return Err(Error::Config {
                name: "video size".into(),
                message: format!(
                    "width and height must be positive (got {}x{})",
                    settings.width, settings.height
                ),
            });
        }
        // Only the model file changes what is drawn; reward weights do not.
        let kwargs: Vec<(String, String)> = options
            .args
            .iter()
            .filter(|(k, _)| k == "xml_file")
            .cloned()
            .collect();
        let renderer = Renderer::new(
            &spec.id,
            &kwargs,
            settings.width,
            settings.height,
            settings.shadowsize,
            spec.frame_skip,
        )?;
        Ok(VideoRecorder {
            renderer,
            ffmpeg: ffmpeg_exe()?,
            nq: spec.nq,
            nv: spec.nv,
            nu: spec.act_dim,
            fps: (1.0 / spec.dt).round().max(1.0) as u32,
            settings,
        })
    }

    pub fn ffmpeg(&self) -> &Path {
        &self.ffmpeg
    }

    /// Draws the episode into an MP4 at `path`; `progress` advances by frames.
    pub fn write_mp4(
        &self,
        episode: &StateEpisode,
        path: &Path,
        progress: &ProgressBar,
        stop: Option<&AtomicBool>,
    ) -> Result<usize> {
        let (w, h) = (self.settings.width, self.settings.height);
        let mut mp4 = Mp4Writer::create(&self.ffmpeg, path, w, h, self.fps)?;
        let (log, nq, nv, nu) = (&episode.states, self.nq, self.nv, self.nu);
        for start in (0..episode.frames).step_by(CHUNK) {
            if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                return Err(Error::Interrupted);
            }
            let end = (start + CHUNK).min(episode.frames);
            // Frame 0 is the reset state; frame t > 0 is Gymnasium's step from state t − 1.
            let mut frames = Vec::new();
            if start == 0 {
                frames = self
                    .renderer
                    .render(&log.qpos[..nq], &log.qvel[..nv], None)?;
            }
            let (a, b) = (start.max(1) - 1, end - 1);
            if b > a {
                frames.extend(self.renderer.render(
                    &log.qpos[a * nq..b * nq],
                    &log.qvel[a * nv..b * nv],
                    Some(&log.ctrl[a * nu..b * nu]),
                )?);
            }
            mp4.write_frames(&frames)?;
            progress.inc((end - start) as u64);
        }
        mp4.finish()
    }
}

/// One video iteration of the training loop: `MAX_NVIDEO` eval episodes of the learner,
/// MP4s in `dir` and the side-by-side GIF in TensorBoard at `step`. The episodes have their
/// own seeds, so recording them changes no other number of the run. Returns each MP4 and
/// its frame count.
#[allow(clippy::too_many_arguments)]
pub fn log_eval_videos(
    recorder: &VideoRecorder,
    env: &mut dyn Env,
    actor: &Actor<'_>,
    max_path_length: usize,
    seed: u64,
    stream: u64,
    dir: &Path,
    step: usize,
    events: &mut EventWriter,
    progress: impl Fn(u64) -> ProgressBar,
) -> Result<Vec<(PathBuf, usize)>> {
    let episodes = (0..MAX_NVIDEO)
        .map(|k| {
            record_episode(
                env,
                actor,
                max_path_length,
                derive_seed(seed, stream, k as u64),
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let total: usize = episodes.iter().map(|e| e.frames).sum();
    let pb = progress(total as u64);
    let mut files = Vec::new();
    for (k, ep) in episodes.iter().enumerate() {
        let path = dir.join(format!("{VIDEO_TAG}_itr{step}_{k}.mp4"));
        let frames = recorder.write_mp4(ep, &path, &pb, actor.stop)?;
        files.push((path, frames));
    }
    pb.finish_and_clear();
    let paths: Vec<PathBuf> = files.iter().map(|f| f.0.clone()).collect();
    let gif = gif_side_by_side(recorder.ffmpeg(), &paths, recorder.fps)?;
    let s = recorder.settings;
    events.image(
        VIDEO_TAG,
        (s.width * files.len(), s.height),
        &gif,
        step as i64,
    )?;
    events.flush()?;
    Ok(files)
}
