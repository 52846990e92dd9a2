//! `run_hw1`: CS285 hw1's `run_hw1.py` command line (same flags, short aliases and defaults),
//! made from `Hw1Config`'s declaration, onto the experiment runner.
use clap::parser::ValueSource;
use clap::{Arg, ArgAction, ArgMatches, Command};
use serde_json::{Map, Value};

use crate::exp::{Setting, Stop, configure, run};
use crate::il::{Hw1, Hw1Config};

pub use crate::exp::setting::count;

/// The command line of an algorithm's settings: one argument per setting, its help line
/// (default and aliases included) and its conflicts from the declaration. No argument has a
/// clap default, so what was given is exactly what the user typed.
pub fn command(name: &'static str, about: &'static str, settings: &'static [Setting]) -> Command {
    let mut cmd = Command::new(name).about(about);
    for s in settings {
        let mut arg = Arg::new(s.name).long(s.name).help(s.help());
        if let Some(c) = s.short() {
            arg = arg.short(c);
        }
        arg = if s.flag {
            arg.action(ArgAction::SetTrue)
        } else {
            let parse = s.parse;
            arg.action(ArgAction::Set)
                .allow_hyphen_values(true)
                .value_parser(move |v: &str| parse(v))
        };
        if s.required {
            // A resume reads every setting from the run's params.json.
            arg = arg.required_unless_present("resume");
        }
        cmd = cmd.arg(arg.conflicts_with_all(s.meta.conflicts));
    }
    cmd
}

/// run_hw1's command line.
pub fn hw1_command() -> Command {
    command(
        "run_hw1",
        "Behaviour cloning and DAgger, with CS285 hw1's flags",
        Hw1Config::SETTINGS,
    )
}

/// The settings given on a parsed command line, typed.
pub fn given(settings: &[Setting], m: &ArgMatches) -> Map<String, Value> {
    settings
        .iter()
        .filter(|s| m.value_source(s.name) == Some(ValueSource::CommandLine))
        .map(|s| {
            let v = if s.flag {
                Value::Bool(m.get_flag(s.name))
            } else {
                m.get_one::<Value>(s.name).cloned().unwrap_or(Value::Null)
            };
            (s.name.to_string(), v)
        })
        .collect()
}

/// CS285's single-dash multi-letter aliases (`-epf`), rewritten to the long names for clap
/// (one-letter ones such as `-n` are clap's own short flags).
pub fn expand_aliases(settings: &[Setting], args: impl IntoIterator<Item = String>) -> Vec<String> {
    let aliases: Vec<(&str, &str)> = settings
        .iter()
        .flat_map(|s| s.meta.aliases.iter().map(move |a| (*a, s.name)))
        .filter(|(a, _)| a.len() > 2)
        .collect();
    args.into_iter()
        .map(|a| {
            for (short, long) in &aliases {
                if a == *short {
                    return format!("--{long}");
                }
                if let Some(v) = a.strip_prefix(&format!("{short}=")) {
                    return format!("--{long}={v}");
                }
            }
            a
        })
        .collect()
}

/// The run_hw1 settings in `argv` (after the program name and CS285's aliases): clap's
/// usage error as text, for the callers that print it.
pub fn parse(argv: impl IntoIterator<Item = String>) -> Result<Map<String, Value>, clap::Error> {
    let argv = expand_aliases(Hw1Config::SETTINGS, argv);
    let m = hw1_command().try_get_matches_from(argv)?;
    Ok(given(Hw1Config::SETTINGS, &m))
}

/// The command line's run: Ctrl-C and SIGTERM stop it; returns the exit code.
pub fn main(argv: impl IntoIterator<Item = String>) -> i32 {
    let given = match parse(argv) {
        Ok(given) => given,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match configure::<Hw1>(&given).and_then(|cfg| run::<Hw1>(&cfg, Stop::Signals, None)) {
        Ok(outcome) => outcome.code,
        Err(e) => super::app::report(&e.into()),
    }
}
