//! The manual's generated and checked parts: flag tables and the commands table written from
//! the commands' own declarations (`mjil docs --write`, run by `scripts/docs`), and every
//! command line, flag and stated default in the README and `docs/` checked against the real
//! parsers (`mjil docs --check`, and the `docs::` tests).
use std::path::{Path, PathBuf};

use clap::{Arg, ArgAction, Command, CommandFactory};

use super::doc_text::{
    Block, code_spans, dated_words, fenced_commands, heading_slugs, links, shell_words,
};
use crate::exp::{Algorithm, Setting};

/// The files the manual is made of, relative to the checkout: the README, every page of
/// `docs/` and the experts' README.
pub fn pages(root: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = vec![
        PathBuf::from("README.md"),
        PathBuf::from("experts/README.md"),
    ];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .filter_map(|p| p.strip_prefix(root).ok().map(Path::to_path_buf))
        .collect();
    docs.sort();
    out.extend(docs);
    // The Python stubs' generated signatures are checked and written as the pages' blocks.
    out.push(PathBuf::from(super::py_stubs::STUB_FILE));
    Ok(out)
}

/// Every command whose flags the manual tabulates, by the name a user types: `run_hw1` and
/// each visible `mjil` subcommand (`mjil sac` is made from its settings, as it runs).
pub fn commands() -> Vec<(String, Command)> {
    let mut out = vec![("run_hw1".to_string(), super::hw1::hw1_command())];
    for sub in super::app::Cli::command().get_subcommands() {
        if sub.is_hide_set() {
            continue;
        }
        let cmd = match super::sac::off_policy(sub.get_name()) {
            Some((cmd, _)) => cmd,
            None => sub.clone(),
        };
        out.push((format!("mjil {}", sub.get_name()), cmd));
    }
    out
}

/// The declared settings behind a command, where it is made from them.
fn settings_of(name: &str) -> Option<&'static [Setting]> {
    match name {
        "run_hw1" => Some(crate::il::BcDagger::settings()),
        _ => super::sac::off_policy(name.strip_prefix("mjil ")?).map(|(_, s)| s),
    }
}

/// One flag as the manual states it: its names, its default and what it does.
struct Flag {
    names: Vec<String>,
    default: String,
    help: String,
}

fn flags_of(name: &str, cmd: &Command) -> Vec<Flag> {
    if let Some(settings) = settings_of(name) {
        return settings.iter().map(setting_flag).collect();
    }
    cmd.get_arguments()
        .filter(|a| !matches!(a.get_id().as_str(), "help" | "version"))
        .filter(|a| !a.is_hide_set())
        .map(arg_flag)
        .collect()
}

fn setting_flag(s: &Setting) -> Flag {
    let mut names = vec![format!("--{}", s.name)];
    names.extend(s.meta.aliases.iter().map(|a| a.to_string()));
    Flag {
        names,
        default: s.default_words(),
        help: s.doc_line(),
    }
}

fn arg_flag(a: &Arg) -> Flag {
    let mut names = Vec::new();
    match (a.get_long(), a.get_short()) {
        (Some(l), s) => {
            names.push(format!("--{l}"));
            names.extend(s.map(|c| format!("-{c}")));
        }
        (None, Some(c)) => names.push(format!("-{c}")),
        (None, None) => names.push(positional_name(a)),
    }
    if let Some(aliases) = a.get_visible_aliases() {
        names.extend(aliases.iter().map(|x| format!("--{x}")));
    }
    let defaults: Vec<String> = a
        .get_default_values()
        .iter()
        .map(|v| v.to_string_lossy().into_owned())
        .collect();
    let default = match a.get_action() {
        ArgAction::SetTrue => "off".into(),
        _ if a.is_required_set() => "required".into(),
        _ if defaults.is_empty() => "none".into(),
        _ => defaults.join(","),
    };
    let help = a
        .get_long_help()
        .or(a.get_help())
        .map(|h| h.to_string())
        .unwrap_or_default();
    Flag {
        names,
        default,
        help: help.split_whitespace().collect::<Vec<_>>().join(" "),
    }
}

fn positional_name(a: &Arg) -> String {
    let name = a
        .get_value_names()
        .and_then(|v| v.first().map(|s| s.to_string()))
        .unwrap_or_else(|| a.get_id().as_str().to_uppercase());
    if a.is_last_set() {
        format!("-- {name}...")
    } else if matches!(a.get_action(), ArgAction::Append) {
        format!("{name}...")
    } else {
        name
    }
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The Markdown table of a command's flags, as `<!-- gen:flags:NAME -->` blocks hold it.
pub fn flag_table(name: &str) -> Option<String> {
    let (_, cmd) = commands().into_iter().find(|(n, _)| n == name)?;
    let mut out = String::from("| flag | default | what it does |\n| --- | --- | --- |\n");
    for f in flags_of(name, &cmd) {
        let names = f
            .names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ");
        out += &format!("| {names} | {} | {} |\n", cell(&f.default), cell(&f.help));
    }
    Some(out)
}

/// The Markdown table of the commands, each linked to the page that holds its flags
/// (`<!-- gen:commands -->` in the README; `pages` are (path, text)).
pub fn commands_table(pages: &[(PathBuf, String)]) -> String {
    let mut out = String::from("| command | what it does |\n| --- | --- |\n");
    for (name, cmd) in commands() {
        let about = cmd
            .get_about()
            .map(|a| a.to_string())
            .unwrap_or_default()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        let marker = format!("<!-- gen:flags:{name} -->");
        let shown = match pages.iter().find(|(_, text)| text.contains(&marker)) {
            Some((path, _)) => format!("[`{name}`]({})", path.display()),
            None => format!("`{name}`"),
        };
        out += &format!("| {shown} | {} |\n", cell(&about));
    }
    out
}

/// What a generated block should hold, by its marker's name (`flags:run_hw1`, `commands`).
fn generated(name: &str, pages: &[(PathBuf, String)]) -> Option<String> {
    if let Some(algorithm) = name.strip_prefix("stub:") {
        return super::py_stubs::signature(algorithm);
    }
    match name.strip_prefix("flags:") {
        Some(cmd) => flag_table(cmd),
        None if name == "commands" => Some(commands_table(pages)),
        None => None,
    }
}

/// A problem the check found: where, and what.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub file: PathBuf,
    pub line: usize,
    pub message: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
    }
}

/// The text with every generated block written anew (unknown markers are problems).
pub fn write_blocks(
    file: &Path,
    text: &str,
    pages: &[(PathBuf, String)],
) -> (String, Vec<Problem>) {
    let mut out = String::new();
    let mut problems = Vec::new();
    let mut rest = text;
    let mut line = 1;
    while let Some(start) = rest.find("<!-- gen:") {
        let (before, from) = rest.split_at(start);
        line += before.matches('\n').count();
        out += before;
        let Some(close) = from.find(" -->") else {
            break;
        };
        let name = &from["<!-- gen:".len()..close];
        let end_marker = format!("<!-- /gen:{name} -->");
        let Some(end) = from.find(&end_marker) else {
            problems.push(Problem {
                file: file.into(),
                line,
                message: format!("`<!-- gen:{name} -->` has no `{end_marker}`"),
            });
            out += from;
            return (out, problems);
        };
        let body = generated(name, pages).unwrap_or_else(|| {
            problems.push(Problem {
                file: file.into(),
                line,
                message: format!("unknown generated block `{name}`"),
            });
            from[close + 4..end].trim_start_matches('\n').to_string()
        });
        out += &format!("<!-- gen:{name} -->\n{body}{end_marker}");
        line += from[..end + end_marker.len()].matches('\n').count();
        rest = &from[end + end_marker.len()..];
    }
    out += rest;
    (out, problems)
}

/// Every page of the manual, read.
pub fn read_pages(root: &Path) -> std::io::Result<Vec<(PathBuf, String)>> {
    pages(root)?
        .into_iter()
        .map(|p| Ok((p.clone(), std::fs::read_to_string(root.join(&p))?)))
        .collect()
}

/// Every problem of the manual under `root`: a generated block that is not its generator's
/// output, a command line the parsers refuse, a flag no command has, a default stated in
/// prose that is not the declared one.
pub fn check(root: &Path) -> std::io::Result<Vec<Problem>> {
    let pages = read_pages(root)?;
    let mut problems = Vec::new();
    for (path, text) in &pages {
        let (written, mut p) = write_blocks(path, text, &pages);
        problems.append(&mut p);
        if &written != text {
            let line = first_difference(text, &written);
            problems.push(Problem {
                file: path.clone(),
                line,
                message: "a generated block differs from its declarations: run ./scripts/docs"
                    .into(),
            });
        }
        problems.extend(check_text(root, path, text));
        problems.extend(check_links(root, path, text));
        if path.starts_with("docs") || path == Path::new("README.md") {
            problems.extend(check_history(path, text));
        }
    }
    Ok(problems)
}

fn first_difference(a: &str, b: &str) -> usize {
    a.lines()
        .zip(b.lines())
        .position(|(x, y)| x != y)
        .unwrap_or_else(|| a.lines().count().min(b.lines().count()))
        + 1
}

/// The problems of one page's text (its generated blocks excepted): its command lines, its
/// flags and its stated defaults.
pub fn check_text(root: &Path, file: &Path, text: &str) -> Vec<Problem> {
    let mut problems = Vec::new();
    let mut push = |line: usize, message: String| {
        problems.push(Problem {
            file: file.into(),
            line,
            message,
        })
    };
    for (line, words) in fenced_commands(text) {
        if let Err(e) = check_words(root, &words, false) {
            push(line, format!("`{}`: {e}", words.join(" ")));
        }
    }
    let known = known_flags();
    for span in code_spans(text) {
        match span.block {
            Block::Generated => continue,
            Block::Prose => {}
        }
        let words = shell_words(&span.code);
        if words.first().is_some_and(|w| is_command(w)) {
            if let Err(e) = check_words(root, &words, true) {
                push(span.line, format!("`{}`: {e}", span.code));
            }
            continue;
        }
        for name in flag_names(&span.code) {
            let Some(defaults) = known.iter().find(|(n, _)| *n == name).map(|(_, d)| d) else {
                push(
                    span.line,
                    format!("`{}` names --{name}, which no command has", span.code),
                );
                continue;
            };
            if let Some(stated) = stated_default(&span.after)
                && !defaults.iter().any(|d| same_value(d, &stated))
            {
                push(
                    span.line,
                    format!(
                        "`--{name}` is said to default to {stated}, but its declaration's default is {}",
                        defaults.join(" or ")
                    ),
                );
            }
        }
    }
    problems
}

/// The commands a manual's line may start with, as a user types them.
fn is_command(word: &str) -> bool {
    matches!(
        word,
        "mjil" | "run_hw1" | "./scripts/run_hw1" | "target/release/mjil" | "target/release/run_hw1"
    ) || word.starts_with("./scripts/")
}

/// Every flag name any command has, with its defaults (a name several commands share, such
/// as `--seed`, may have several).
fn known_flags() -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for (name, cmd) in commands() {
        for f in flags_of(&name, &cmd) {
            for n in &f.names {
                let Some(bare) = n.strip_prefix("--").or_else(|| n.strip_prefix('-')) else {
                    continue;
                };
                match out.iter_mut().find(|(k, _)| k == bare) {
                    Some((_, d)) => d.push(f.default.clone()),
                    None => out.push((bare.to_string(), vec![f.default.clone()])),
                }
            }
        }
    }
    out
}

/// The long flags a code span names (`--size`, `--n_iter/-n` gives `n_iter`): only a span that
/// is a flag, or a flag and its value, counts; `--` alone does not.
fn flag_names(code: &str) -> Vec<String> {
    let first = code.split_whitespace().next().unwrap_or("");
    let Some(rest) = first.strip_prefix("--") else {
        return Vec::new();
    };
    rest.split('/')
        .next()
        .map(|n| n.split('=').next().unwrap_or(n))
        .filter(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
        .map(|n| vec![n.to_string()])
        .unwrap_or_default()
}

/// A default stated right after a flag: ` (5e-3)`, ` (default: 1000)`, ` (default 1)`.
fn stated_default(after: &str) -> Option<String> {
    let inner = after.strip_prefix(" (")?;
    let inner = &inner[..inner.find(')')?];
    let inner = inner
        .strip_prefix("default: ")
        .or_else(|| inner.strip_prefix("default "))
        .unwrap_or(inner);
    let v = inner.trim().trim_matches('`');
    let numeric = v.parse::<f64>().is_ok();
    (numeric || inner.starts_with("default"))
        .then(|| v.to_string())
        .filter(|v| !v.contains(' ') && !v.is_empty())
}

fn same_value(a: &str, b: &str) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// A command line (its words) as the real parsers take it; `partial` (an inline fragment)
/// forgives a required argument left out.
pub fn check_words(root: &Path, words: &[String], partial: bool) -> Result<(), String> {
    let Some(first) = words.first() else {
        return Ok(());
    };
    let name = match first.as_str() {
        "mjil" | "target/release/mjil" => "mjil",
        "run_hw1" | "./scripts/run_hw1" | "target/release/run_hw1" => "run_hw1",
        script if script.starts_with("./scripts/") => {
            return if root.join(script).is_file() {
                Ok(())
            } else {
                Err(format!("{script} does not exist"))
            };
        }
        _ => return Ok(()),
    };
    let mut argv = vec![name.to_string()];
    argv.extend(words[1..].iter().cloned());
    // A fragment in prose may name a flag without its value (`mjil sweep --ray`).
    let partial = partial.then(|| words.last().is_some_and(|w| w.starts_with('-')));
    let result = if name == "run_hw1" {
        match super::hw1::parse(argv) {
            Ok(_) => Ok(()),
            Err(e) => ok_unless_empty(clap_error(e, partial)),
        }
    } else {
        check_mjil(argv, partial)
    };
    result.map_err(|e| e.trim().replace('\n', " "))
}

/// clap's error as the check reports it; empty when it is none: help asked for, or what a
/// fragment (`partial`: Some, true when it ends in a flag) may leave out.
fn clap_error(e: clap::Error, partial: Option<bool>) -> String {
    use clap::error::ErrorKind;
    match (e.kind(), partial) {
        (ErrorKind::DisplayHelp | ErrorKind::DisplayVersion, _) => String::new(),
        (
            ErrorKind::MissingRequiredArgument
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand,
            Some(_),
        ) => String::new(),
        (ErrorKind::InvalidValue, Some(true))
            if e.to_string().contains("but none was supplied") =>
        {
            String::new()
        }
        _ => e.render().to_string(),
    }
}

fn ok_unless_empty(e: String) -> Result<(), String> {
    if e.is_empty() { Ok(()) } else { Err(e) }
}

/// `mjil <name> ARGS` of an off-policy algorithm, through its settings' parser.
fn check_off_policy(name: &str, args: Vec<String>, partial: Option<bool>) -> Result<(), String> {
    let (cmd, settings) = super::sac::off_policy(name).expect("an off-policy algorithm");
    let argv = std::iter::once(format!("mjil {name}")).chain(args);
    match super::experiment::parse(cmd, settings, argv) {
        Ok(_) => Ok(()),
        Err(e) => ok_unless_empty(clap_error(e, partial)),
    }
}

fn check_mjil(argv: Vec<String>, partial: Option<bool>) -> Result<(), String> {
    use super::app::{Cli, Command as Sub};
    use clap::Parser;
    let argv = super::plot::expand_aliases(argv);
    let cli = match Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) => return ok_unless_empty(clap_error(e, partial)),
    };
    match cli.command {
        Sub::Sac(args) => check_off_policy("sac", args.args, partial),
        Sub::Sqil(args) => check_off_policy("sqil", args.args, partial),
        Sub::Iqlearn(args) => check_off_policy("iqlearn", args.args, partial),
        Sub::Dac(args) => check_off_policy("dac", args.args, partial),
        Sub::Sweep(args) => {
            crate::with_algorithm!(args.algorithm.as_str(), A => super::sweep::check_args::<A>(&args).map_err(|e| format!("{e:#}")), other => Err(super::sweep::unknown_algorithm(other).to_string()))
        }
        Sub::Tune(args) => {
            crate::with_algorithm!(args.algorithm.as_str(), A => super::tune::check_args::<A>(&args).map_err(|e| format!("{e:#}")), other => Err(super::sweep::unknown_algorithm(other).to_string()))
        }
        _ => Ok(()),
    }
}

/// `mjil docs`: writes the generated blocks (`--write`) or checks the whole manual.
#[derive(Debug, clap::Args)]
pub struct DocsArgs {
    /// Write every generated block anew instead of checking.
    #[arg(long)]
    pub write: bool,
    /// The checkout whose README and docs/ to read.
    #[arg(long, default_value = ".")]
    pub root: PathBuf,
}

/// Runs `mjil docs`; returns the exit code (1 when the check found problems).
pub fn run(args: &DocsArgs) -> anyhow::Result<i32> {
    let root = &args.root;
    if args.write {
        let pages = read_pages(root)?;
        for (path, text) in &pages {
            let (written, problems) = write_blocks(path, text, &pages);
            for p in &problems {
                eprintln!("{p}");
            }
            if &written != text {
                crate::outputs::write_atomic(&root.join(path), written.as_bytes())?;
                println!("wrote {}", path.display());
            }
        }
    }
    let problems = check(root)?;
    for p in &problems {
        println!("{p}");
    }
    Ok(if problems.is_empty() { 0 } else { 1 })
}

/// Dates and commit hashes outside the benchmarks' script-written blocks: history lives in
/// `git log`, not in the manual.
pub fn check_history(file: &Path, text: &str) -> Vec<Problem> {
    dated_words(text)
        .into_iter()
        .map(|(line, word)| Problem {
            file: file.into(),
            line,
            message: format!(
                "`{word}` looks like a date or a commit hash: history lives in git log, and a figure is its script's output"
            ),
        })
        .collect()
}

/// Links to pages that do not exist or headings they do not have, and numbers in a table row
/// that the page it cites does not hold.
pub fn check_links(root: &Path, file: &Path, text: &str) -> Vec<Problem> {
    let mut problems = Vec::new();
    let dir = file.parent().unwrap_or(Path::new(""));
    for link in links(text) {
        if link.target.contains("://") || link.target.starts_with("mailto:") {
            continue;
        }
        let (page, anchor) = match link.target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (link.target.as_str(), None),
        };
        let path = if page.is_empty() {
            file.to_path_buf()
        } else {
            dir.join(page)
        };
        let mut push = |message: String| {
            problems.push(Problem {
                file: file.into(),
                line: link.line,
                message,
            })
        };
        let Ok(target) = std::fs::read_to_string(root.join(&path)) else {
            if !root.join(&path).exists() {
                push(format!("the link to {} leads nowhere", link.target));
            }
            continue;
        };
        if let Some(anchor) = anchor
            && !heading_slugs(&target).iter().any(|s| s == anchor)
        {
            push(format!(
                "{} has no heading #{anchor} (its headings: {})",
                path.display(),
                heading_slugs(&target).join(", ")
            ));
        }
        for number in &link.row_numbers {
            if !target.contains(number.as_str()) {
                push(format!(
                    "{number} is not in {}, the page this row cites: rerun its script and copy what it wrote",
                    path.display()
                ));
            }
        }
    }
    problems
}
