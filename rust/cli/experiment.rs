//! An algorithm's command line, made from its settings' declaration: one clap argument per
//! setting (its help line, default and aliases included), what was given, typed, and the run
//! onto the experiment runner. `run_hw1` and `mjil sac` are each a few lines over it.
use clap::parser::ValueSource;
use clap::{Arg, ArgAction, ArgMatches, Command};
use serde_json::{Map, Value};

use crate::exp::{Algorithm, Setting, Stop, configure, run};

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
        arg = if s.is_switch() {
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

/// Algorithm `A`'s command line (`run_hw1`, `mjil sac`).
pub fn command_of<A: Algorithm>() -> Command {
    command(A::command(), A::ABOUT, A::settings())
}

/// The settings given on a parsed command line, typed.
pub fn given(settings: &[Setting], m: &ArgMatches) -> Map<String, Value> {
    settings
        .iter()
        .filter(|s| m.value_source(s.name) == Some(ValueSource::CommandLine))
        .map(|s| {
            let v = if s.is_switch() {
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

/// The settings in `argv` (the program name first), CS285's aliases included: clap's usage
/// error as it is, for the callers that print it.
pub fn parse(
    cmd: Command,
    settings: &[Setting],
    argv: impl IntoIterator<Item = String>,
) -> Result<Map<String, Value>, clap::Error> {
    let argv = expand_aliases(settings, argv);
    let m = cmd.try_get_matches_from(argv)?;
    Ok(given(settings, &m))
}

/// The command line's run of algorithm `A`: Ctrl-C and SIGTERM stop it; returns the exit
/// code (2 for any error, as CS285's argparse gives for bad flags).
pub fn main<A: Algorithm>(cmd: Command, argv: impl IntoIterator<Item = String>) -> i32 {
    let argv: Vec<String> = argv.into_iter().collect();
    let given = match parse(cmd, A::settings(), argv.iter().cloned()) {
        Ok(given) => given,
        Err(e) => {
            let _ = e.print();
            if e.kind() == clap::error::ErrorKind::UnknownArgument {
                for (flag, instead) in A::flag_hints() {
                    let named = |a: &String| a.split('=').next() == Some(&format!("--{flag}"));
                    if argv.iter().any(named) {
                        eprintln!("note: {} has no --{flag}: {instead}", A::command());
                    }
                }
            }
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match configure::<A>(&given).and_then(|cfg| run::<A>(&cfg, Stop::Signals, None)) {
        Ok(outcome) => outcome.code,
        Err(e) => super::app::report(&e.into()),
    }
}
