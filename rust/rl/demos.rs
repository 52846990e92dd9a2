//! Demonstrations as transitions, for imitation and for SAC's fine-tuning from a clone: expert
//! paths (CS285's format or `mjil collect`'s), the first N of them, checked against the env, as
//! a replay of transitions whose `done` marks true terminations only — a path cut by a time
//! limit bootstraps at its end, as IQ-Learn's `done_no_lim` has it. CS285's `terminal` marks
//! the end of every path, so the env itself says whether a path's last step fell.
use std::path::Path;

use super::replay::TransitionReplay;
use crate::env::EnvSpec;
use crate::error::{Error, Result};
use crate::run::Trajectory;

/// The expert's transitions and what the run says about them.
pub struct Demonstrations {
    pub replay: TransitionReplay,
    /// The average return of the paths taken (`Expert_AverageReturn`).
    pub average_return: f64,
    pub paths: usize,
    /// Paths that end in a termination (not at the time limit).
    pub terminated: usize,
}

/// `file`'s first `n` paths (all when `None`), widths and physics checked for `spec`'s env.
pub fn load(file: &Path, n: Option<usize>, spec: &EnvSpec) -> Result<Demonstrations> {
    from_paths(&checked_paths(file, n, spec, "expert_data")?, spec)
}

/// `file`'s first `n` paths, widths and physics checked for `spec`'s env; a file with no
/// transitions is refused as the setting `flag`'s.
pub fn checked_paths(
    file: &Path,
    n: Option<usize>,
    spec: &EnvSpec,
    flag: &str,
) -> Result<Vec<Trajectory>> {
    let mut paths = crate::run::load_paths(file)?;
    crate::run::check_widths(file, &paths, spec)?;
    if let Some(n) = n {
        if n > paths.len() {
            return Err(Error::Config {
                name: "num_expert_trajs".into(),
                message: format!(
                    "{n} trajectories asked for, but {} holds {}",
                    file.display(),
                    paths.len()
                ),
            });
        }
        paths.truncate(n);
    }
    crate::run::data_check::check_physics(file, &paths, &spec.id)?;
    if paths.iter().all(Trajectory::is_empty) {
        return Err(Error::Config {
            name: flag.into(),
            message: format!("{} holds no transitions", file.display()),
        });
    }
    Ok(paths)
}

/// Checked paths (`checked_paths`) as transitions, each path's end a termination where the env
/// says it fell.
pub fn from_paths(paths: &[Trajectory], spec: &EnvSpec) -> Result<Demonstrations> {
    let mut ends = Vec::new();
    for p in paths {
        ends.push(crate::run::data_check::ends_in_termination(spec, p)?);
    }
    let bounds = (&spec.action_low[..], &spec.action_high[..]);
    Ok(demonstrations(paths, &ends, bounds))
}

/// The paths as transitions: the last of a path whose `terminates` is true is a termination
/// (`done` 1); every other transition bootstraps (`done` 0), a time limit's too. Actions are
/// clipped to `bounds` (low, high), as MuJoCo clips the control it was given: the course's
/// Gaussian experts act far outside them (44% of Hopper's actions), which the env never
/// executed, a squashed actor cannot take, and a critic would tell expert from policy by.
pub fn demonstrations(
    paths: &[Trajectory],
    terminates: &[bool],
    bounds: (&[f64], &[f64]),
) -> Demonstrations {
    let rows = paths.iter().map(|p| p.len()).sum::<usize>().max(1);
    let (o, a) = (paths[0].ob_dim, paths[0].ac_dim);
    let mut replay = TransitionReplay::new(o, a, rows);
    let mut terminated = 0;
    for (p, &ends_early) in paths.iter().zip(terminates) {
        let n = p.len();
        terminated += (ends_early && n > 0) as usize;
        // The action the env was stepped with goes with its next observation (a noisy
        // collection's executed action, not its clean label).
        let stepped = p.stepped_actions();
        for t in 0..n {
            let action: Vec<f32> = (stepped[t * a..(t + 1) * a].iter().enumerate())
                .map(|(j, &v)| v.clamp(bounds.0[j], bounds.1[j]) as f32)
                .collect();
            replay.add(
                &p.observation[t * o..(t + 1) * o],
                &p.next_observation[t * o..(t + 1) * o],
                &action,
                p.reward[t],
                ends_early && t + 1 == n,
            );
        }
    }
    let returns: f64 = paths.iter().map(|p| p.total_reward()).sum();
    Demonstrations {
        replay,
        average_return: returns / paths.len() as f64,
        paths: paths.len(),
        terminated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(len: usize) -> Trajectory {
        let mut p = Trajectory::new(2, 1);
        for t in 0..len {
            p.observation.extend([t as f64, 0.0]);
            p.next_observation.extend([t as f64 + 1.0, 0.0]);
            p.action.push(0.5);
            p.reward.push(1.0);
            // CS285's paths mark the last step of every path, a time limit's too.
            p.terminal.push((t + 1 == len) as u8 as f64);
        }
        p
    }

    /// Only the last step of a path that fell is a termination; the end of one cut by a time
    /// limit is not, though CS285's `terminal` marks both.
    #[test]
    fn only_the_last_step_of_a_path_that_fell_terminates() {
        let d = demonstrations(&[path(3), path(5)], &[true, false], (&[-0.25], &[0.25]));
        assert_eq!((d.paths, d.terminated, d.replay.len()), (2, 1, 8));
        let dones = d.replay.chunk_since(0).terminations;
        assert_eq!(dones, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(d.average_return, 4.0);
        // The recorded 0.5 beyond the bounds is the 0.25 the env executed.
        assert!(d.replay.chunk_since(0).actions.iter().all(|&a| a == 0.25));
    }
}
