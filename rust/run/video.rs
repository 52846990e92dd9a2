//! Rollout videos as CS285 logs them: `MAX_NVIDEO` episodes whose states are kept, drawn by
//! Gymnasium's renderer, written as `eval_rollouts_itr<N>_<k>.mp4` and as one side-by-side
//! GIF under the TensorBoard tag `eval_rollouts`.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::ProgressBar;
use mjil_bindings::render::{Renderer, ffmpeg_exe};

use super::rollout::{RolloutActor, StateLog, derive_seed, sample_trajectory_states};
use crate::env::{Env, EnvOptions, EnvSpec};
use crate::error::{Error, Result};
use crate::folder::Folder;
use crate::log::video::GIF_SCALE;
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
    /// Draw through the model's `track` camera (it follows the body, as gym 0.25 drew CS285's
    /// videos) instead of Gymnasium 1.x's default free camera, which stays where the first
    /// frame was.
    pub track: bool,
    /// Also log the side-by-side thumbnail GIF into TensorBoard (`--no_tb_video` turns it off).
    pub tb_gif: bool,
}

impl Default for VideoSettings {
    /// CS285's 250×250. A 1024² shadow map instead of 4096² halves the CPU cost of a frame
    /// and changes 0.1% of pixels by more than 8/255, far below what H.264 itself changes.
    fn default() -> VideoSettings {
        VideoSettings {
            width: 250,
            height: 250,
            shadowsize: 1024,
            track: false,
            tb_gif: true,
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
    actor: &RolloutActor<'_>,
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

/// Gymnasium's renderer for one env, in `workers` child processes that draw episodes side by
/// side, plus the ffmpeg that encodes their frames.
pub struct VideoRecorder {
    renderers: Vec<Renderer>,
    /// Whether every worker has drawn the run's first frame (see `log_eval_videos`).
    cameras_set: bool,
    encoder: Encoder,
}

impl VideoRecorder {
    /// Starts `workers` renderers; fails with what to install when no GL backend renders.
    pub fn new(
        spec: &EnvSpec,
        options: &EnvOptions,
        settings: VideoSettings,
        workers: usize,
    ) -> Result<Self> {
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
        let mut kwargs: Vec<(String, String)> = options
            .args
            .iter()
            .filter(|(k, _)| k == "xml_file")
            .cloned()
            .collect();
        if settings.track {
            kwargs.push(("camera_name".into(), "track".into()));
        }
        let workers = workers.max(1);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let cpu_threads = if workers > 1 {
            (cores / workers).max(1)
        } else {
            0
        };
        let start = || {
            Renderer::new(
                &spec.id,
                &kwargs,
                (settings.width, settings.height),
                settings.shadowsize,
                spec.frame_skip,
                cpu_threads,
            )
        };
        // Each start imports gymnasium and makes a GL context (about a second): in parallel.
        let renderers = std::thread::scope(|s| {
            let handles: Vec<_> = (0..workers).map(|_| s.spawn(start)).collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("renderer start panicked"))
                .collect::<std::result::Result<Vec<_>, _>>()
        })?;
        Ok(VideoRecorder {
            renderers,
            cameras_set: false,
            encoder: Encoder {
                ffmpeg: ffmpeg_exe()?,
                fps: (1.0 / spec.dt).round().max(1.0) as u32,
                settings,
                dims: (spec.nq, spec.nv, spec.act_dim),
            },
        })
    }

    /// Gymnasium's `metadata["render_fps"]`: `round(1 / dt)`.
    pub fn fps(&self) -> u32 {
        self.encoder.fps
    }

    /// Draws the episode into an MP4 at `path` with the first worker; `progress` advances by
    /// frames.
    pub fn write_mp4(
        &mut self,
        episode: &StateEpisode,
        path: &Path,
        progress: &ProgressBar,
        stop: Option<&AtomicBool>,
    ) -> Result<usize> {
        self.encoder
            .write_mp4(&mut self.renderers[0], episode, path, progress, stop)
    }

    /// Each worker draws one episode into its MP4, all at once.
    pub fn write_mp4s(
        &mut self,
        episodes: &[StateEpisode],
        paths: &[PathBuf],
        progress: &ProgressBar,
        stop: Option<&AtomicBool>,
    ) -> Result<Vec<usize>> {
        let encoder = &self.encoder;
        let mut done = Vec::new();
        for wave in episodes
            .iter()
            .zip(paths)
            .collect::<Vec<_>>()
            .chunks(self.renderers.len())
        {
            let counts = std::thread::scope(|s| {
                let handles: Vec<_> = self
                    .renderers
                    .iter_mut()
                    .zip(wave)
                    .map(|(r, (ep, path))| {
                        s.spawn(move || encoder.write_mp4(r, ep, path, progress, stop))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().expect("render thread panicked"))
                    .collect::<Result<Vec<_>>>()
            })?;
            done.extend(counts);
        }
        Ok(done)
    }

    /// The first time (once a run): has every worker draw `first`'s first frame and drop it,
    /// and returns what one frame then costs on this machine (the first worker's second
    /// drawing of it), for the run's estimate. A Gymnasium free camera (Ant's, HalfCheetah's)
    /// is aimed at the first frame it ever draws; CS285 draws all its videos with one env, so
    /// every worker must be aimed where that env would be.
    pub fn aim(&mut self, first: &StateEpisode) -> Result<Option<Duration>> {
        if self.cameras_set {
            return Ok(None);
        }
        let (nq, nv, _) = self.encoder.dims;
        let (qpos, qvel) = (&first.states.qpos[..nq], &first.states.qvel[..nv]);
        for r in &mut self.renderers {
            r.render(qpos, qvel, None)?;
        }
        self.cameras_set = true;
        // The first drawing makes the GL context and the shadow map: time the second.
        let start = Instant::now();
        self.renderers[0].render(qpos, qvel, None)?;
        Ok(Some(start.elapsed()))
    }

    /// What `frames` more frames (an upper bound) will take, from one `frame`'s measured time
    /// (`aim`) and the workers drawing side by side: a figure of this machine, not a constant.
    pub fn estimate(&self, frame: Duration, frames: usize) -> String {
        let (w, h) = (self.encoder.settings.width, self.encoder.settings.height);
        let workers = self.renderers.len();
        let ms = 1e3 * frame.as_secs_f64();
        format!(
            "videos: a {w}x{h} frame takes {ms:.1} ms here, {workers} drawn side by side: up to \
             {frames} frames, about {:.0} s; --video_log_freq -1 turns them off",
            ms * frames as f64 / workers as f64 / 1e3
        )
    }
}

/// What turns a renderer's frames into an MP4: ffmpeg, the frame rate and size, and the
/// widths (nq, nv, nu) of a state row.
struct Encoder {
    ffmpeg: PathBuf,
    fps: u32,
    settings: VideoSettings,
    dims: (usize, usize, usize),
}

impl Encoder {
    fn write_mp4(
        &self,
        renderer: &mut Renderer,
        episode: &StateEpisode,
        path: &Path,
        progress: &ProgressBar,
        stop: Option<&AtomicBool>,
    ) -> Result<usize> {
        let (w, h) = (self.settings.width, self.settings.height);
        let mut mp4 = Mp4Writer::create(&self.ffmpeg, path, w, h, self.fps)?;
        let (log, (nq, nv, nu)) = (&episode.states, self.dims);
        for start in (0..episode.frames).step_by(CHUNK) {
            if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                return Err(Error::Interrupted);
            }
            let end = (start + CHUNK).min(episode.frames);
            // Frame 0 is the reset state; frame t > 0 is Gymnasium's step from state t − 1.
            let mut frames = Vec::new();
            if start == 0 {
                frames = renderer.render(&log.qpos[..nq], &log.qvel[..nv], None)?;
            }
            let (a, b) = (start.max(1) - 1, end - 1);
            if b > a {
                frames.extend(renderer.render(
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

/// One video iteration's episodes: `MAX_NVIDEO` eval episodes of the learner, each with its
/// own seed, so recording them changes no other number of the run.
pub fn record_eval_episodes(
    env: &mut dyn Env,
    actor: &RolloutActor<'_>,
    max_path_length: usize,
    seed: u64,
    stream: u64,
) -> Result<Vec<StateEpisode>> {
    (0..MAX_NVIDEO)
        .map(|k| {
            let seed = derive_seed(seed, stream, k as u64);
            record_episode(env, actor, max_path_length, seed)
        })
        .collect()
}

/// The video flags run_hw1 and `mjil sac` share: `--video_log_freq` must be positive or -1.
pub fn check_video_log_freq(video_log_freq: i64) -> Result<()> {
    if video_log_freq == 0 || video_log_freq < -1 {
        return Err(Error::Config {
            name: "video_log_freq".into(),
            message: format!("must be positive, or -1 for no videos (got {video_log_freq})"),
        });
    }
    Ok(())
}

/// How `--video_shadowsize`, `--video_free_camera` and `--no_tb_video` draw the videos.
pub fn video_settings(shadowsize: usize, free_camera: bool, no_tb_video: bool) -> VideoSettings {
    VideoSettings {
        shadowsize,
        // The robot in view by default; Gymnasium's free camera one flag away.
        track: !free_camera,
        tb_gif: !no_tb_video,
        ..VideoSettings::default()
    }
}

/// One video iteration of a run: `MAX_NVIDEO` eval episodes of `actor` (seeded from `seed` and
/// `stream`, so no other number of the run changes), drawn into MP4s in `logdir` named by
/// iteration `itr` and a GIF in TensorBoard at `step`. `frames_left` (this iteration's and the
/// later ones') sizes the estimate printed after the first frame is timed. Returns each MP4
/// and its frame count.
#[allow(clippy::too_many_arguments)]
pub fn video_iteration(
    recorder: &mut VideoRecorder,
    env: &mut dyn Env,
    actor: &RolloutActor<'_>,
    max_steps: usize,
    (seed, stream): (u64, u64),
    (run, itr, step): (&Folder, usize, usize),
    events: &mut EventWriter,
    (verbose, frames_left): (bool, usize),
) -> Result<Vec<(PathBuf, usize)>> {
    if verbose {
        crate::log::console::line("\nCollecting video rollouts eval");
    }
    let episodes = record_eval_episodes(env, actor, max_steps, seed, stream)?;
    if let Some(frame) = recorder.aim(&episodes[0])? {
        let estimate = recorder.estimate(frame, frames_left);
        if verbose {
            crate::log::console::line(&estimate);
        }
    }
    let total = episodes.iter().map(|e| e.frames as u64).sum();
    let pb = crate::log::console::progress_bar(verbose, total, "render");
    let at = (itr, step);
    let files = log_eval_videos(recorder, &episodes, run, at, events, &pb, actor.stop)?;
    if verbose {
        crate::log::console::line(&format!(
            "Saved {} eval rollouts as videos ({} ...) and into TensorBoard",
            files.len(),
            files[0].0.display()
        ));
    }
    Ok(files)
}

/// Draws one video iteration's `episodes` in parallel into MP4s in the run's folder `dir`
/// named by iteration `itr` (the cameras aimed first, see `VideoRecorder::aim`), and the
/// side-by-side GIF into TensorBoard at `step`. Returns each MP4 (as messages name it) and
/// its frame count.
#[allow(clippy::too_many_arguments)]
pub fn log_eval_videos(
    recorder: &mut VideoRecorder,
    episodes: &[StateEpisode],
    dir: &Folder,
    (itr, step): (usize, usize),
    events: &mut EventWriter,
    progress: &ProgressBar,
    stop: Option<&AtomicBool>,
) -> Result<Vec<(PathBuf, usize)>> {
    recorder.aim(&episodes[0])?;
    let names: Vec<String> = (0..episodes.len())
        .map(|k| format!("{VIDEO_TAG}_itr{itr}_{k}.mp4"))
        .collect();
    // Written and read through the folder's descriptor; messages name the folder's own path.
    let paths: Vec<PathBuf> = names.iter().map(|n| dir.at(n)).collect();
    let shown = |e: Error| e.map_path(|p| dir.shown_of(p));
    let counts = recorder
        .write_mp4s(episodes, &paths, progress, stop)
        .map_err(shown)?;
    progress.finish_and_clear();
    let enc = &recorder.encoder;
    if enc.settings.tb_gif {
        let gif = gif_side_by_side(&enc.ffmpeg, &paths, enc.fps).map_err(shown)?;
        let size = (
            enc.settings.width * paths.len() / GIF_SCALE,
            enc.settings.height / GIF_SCALE,
        );
        events.image(VIDEO_TAG, size, &gif, step as i64)?;
        events.flush()?;
    }
    Ok(names.iter().map(|n| dir.join(n)).zip(counts).collect())
}
