//! A setting declared once (name, aliases, type, default, help, and whether a sweep, the
//! report or a resume may touch it), and the one conversion from given values to a typed
//! config that the command line, Python, sweeps, tune and Ray all go through.
use std::path::PathBuf;

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::error::{Error, Result};

/// How the report treats a setting (its place among the others is the rank).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Report {
    /// Not stated.
    No,
    /// The homework's: a column when the runs differ, else in the caption.
    Homework(u8),
    /// The lab's: a column when the runs differ, in the caption only when a run changed it
    /// from its default.
    Lab(u8),
}

/// What values a sweep gives a setting, and how its figure places them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SweepKind {
    Float,
    Int,
    /// One of these names (drawn as categories).
    Choice(&'static [&'static str]),
    /// Free text the setting parses itself (a β schedule), drawn as categories in the order
    /// given; values are separated by ';', since they may hold commas.
    Text,
}

/// What a declaration says besides the name, type, default and help.
#[derive(Debug, Clone, Copy)]
pub struct Meta {
    /// CS285's single-dash aliases (`-epf`; a one-letter one such as `-n` is a short flag).
    pub aliases: &'static [&'static str],
    /// A sweep and a tune may vary it.
    pub sweep: bool,
    pub report: Report,
    /// A resumed run may change it: it changes neither the numbers nor where the run writes.
    pub resume_may_change: bool,
    /// Settings that may not be given together with this one.
    pub conflicts: &'static [&'static str],
    /// What no value means, in words (a report's cell for `--num_expert_trajs`: "all").
    pub unset: Option<&'static str>,
    /// The default in words, where its value depends on the machine (`all cores`): what
    /// the manual states.
    pub default_words: Option<&'static str>,
}

impl Meta {
    pub const NONE: Meta = Meta {
        aliases: &[],
        sweep: false,
        report: Report::No,
        resume_may_change: false,
        conflicts: &[],
        unset: None,
        default_words: None,
    };
}

/// One setting of an algorithm's config.
pub struct Setting {
    pub name: &'static str,
    /// The declaration's doc comment.
    pub doc: &'static str,
    /// No default: it must be given.
    pub required: bool,
    /// A switch: given means true.
    pub flag: bool,
    /// What a sweep may give it, by its type.
    pub sweep_kind: Option<SweepKind>,
    /// The default, as the config's JSON holds it (null when there is none).
    pub default: fn() -> Value,
    /// A value from text (a command-line word).
    pub parse: fn(&str) -> std::result::Result<Value, String>,
    /// A value as given from data (JSON, a Python object): checked against the type; text is
    /// parsed as on the command line.
    pub coerce: fn(Value) -> std::result::Result<Value, String>,
    /// The Python type a caller gives it as (`SettingValue::py_type`).
    pub py_type: fn() -> String,
    pub meta: Meta,
}

impl Setting {
    /// The help line: the doc comment, the default and the aliases.
    pub fn help(&self) -> String {
        let mut out = self.doc_line();
        if !self.is_switch() && !self.required {
            out += &format!(" [default: {}]", self.default_text());
        }
        if !self.meta.aliases.is_empty() {
            out += &format!(" [alias: {}]", self.meta.aliases.join(", "));
        }
        out
    }

    /// The default as the manual and Python's docstrings state it: `required`, `off` for a
    /// switch, the words of a machine's default (`all cores`), else `default_text`.
    pub fn default_words(&self) -> String {
        if self.required {
            "required".into()
        } else if self.is_switch() {
            "off".into()
        } else if let Some(words) = self.meta.default_words {
            words.into()
        } else {
            self.default_text()
        }
    }

    /// The doc comment as one line: what the setting does, in the words of `--help`.
    pub fn doc_line(&self) -> String {
        self.doc.split_whitespace().collect::<Vec<_>>().join(" ")
    }

    /// The default as a command line writes it (`5e-3` is `0.005`; none: its `unset` words).
    pub fn default_text(&self) -> String {
        value_text(&(self.default)()).unwrap_or_else(|| self.meta.unset.unwrap_or("none").into())
    }

    /// Given alone on a command line, it means true: a bool that defaults to false. (A bool
    /// that defaults to true, CleanRL's `--autotune`, takes a value: `--autotune false`.)
    pub fn is_switch(&self) -> bool {
        self.flag && (self.default)() != Value::Bool(true)
    }

    /// The one-letter alias, if any (`-n`).
    pub fn short(&self) -> Option<char> {
        self.meta.aliases.iter().find_map(|a| {
            let mut c = a.strip_prefix('-')?.chars();
            let first = c.next()?;
            c.next().is_none().then_some(first)
        })
    }
}

/// A JSON value as a command line writes it; None for null.
pub fn value_text(v: &Value) -> Option<String> {
    match v {
        Value::Null => None,
        Value::String(s) => Some(s.clone()),
        other => Some(other.to_string()),
    }
}

/// A type a setting may have: how it reads from text, and what a sweep may do with it.
pub trait SettingValue: Serialize + DeserializeOwned {
    const FLAG: bool = false;
    const SWEEP: Option<SweepKind> = None;
    fn parse_text(s: &str) -> std::result::Result<Self, String>;
    /// The Python type a caller gives it as (the typed stubs of `mjil.sac` and the rest).
    fn py_type() -> String {
        match Self::SWEEP {
            Some(SweepKind::Int) => "int".into(),
            Some(SweepKind::Float) => "float".into(),
            Some(SweepKind::Choice(names)) => {
                let names: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
                format!("Literal[{}]", names.join(", "))
            }
            Some(SweepKind::Text) | None => "str".into(),
        }
    }
}

/// A count: a whole number; a negative one gets the same "must be positive" message as 0.
pub fn count(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i128>() {
        Ok(v) if v < 0 => Err(format!("must be positive (got {v})")),
        Ok(v) => usize::try_from(v).map_err(|_| format!("{v} is too large")),
        Err(_) => Err(format!("'{s}' is not a whole number")),
    }
}

/// A Gymnasium seed: a non-negative integer below 2^64.
pub fn parse_seed(s: &str) -> std::result::Result<u64, String> {
    match s.trim().parse::<i128>() {
        Ok(v) if v < 0 => Err(format!(
            "{v} is negative: Gymnasium seeds must be non-negative integers (np.random.SeedSequence rejects negative entropy)"
        )),
        Ok(v) => u64::try_from(v)
            .map_err(|_| format!("{v} is above 2^64 - 1, the largest seed mjil takes")),
        Err(_) => Err(format!("'{s}' is not an integer seed")),
    }
}

impl SettingValue for bool {
    const FLAG: bool = true;
    fn py_type() -> String {
        "bool".into()
    }
    fn parse_text(s: &str) -> std::result::Result<bool, String> {
        match s.trim() {
            "true" | "True" | "1" => Ok(true),
            "false" | "False" | "0" => Ok(false),
            _ => Err(format!("'{s}' is not true or false")),
        }
    }
}

impl SettingValue for usize {
    const SWEEP: Option<SweepKind> = Some(SweepKind::Int);
    fn parse_text(s: &str) -> std::result::Result<usize, String> {
        count(s)
    }
}

impl SettingValue for u64 {
    fn py_type() -> String {
        "int".into()
    }
    fn parse_text(s: &str) -> std::result::Result<u64, String> {
        parse_seed(s)
    }
}

impl SettingValue for i64 {
    fn py_type() -> String {
        "int".into()
    }
    fn parse_text(s: &str) -> std::result::Result<i64, String> {
        s.trim()
            .parse()
            .map_err(|_| format!("'{s}' is not an integer"))
    }
}

impl SettingValue for f64 {
    const SWEEP: Option<SweepKind> = Some(SweepKind::Float);
    fn parse_text(s: &str) -> std::result::Result<f64, String> {
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            // JSON (params.json, Python's settings) has no NaN or infinity to record it with.
            Ok(_) => Err(format!("'{s}' is not a finite number")),
            Err(_) => Err(format!("'{s}' is not a number")),
        }
    }
}

impl SettingValue for String {
    fn parse_text(s: &str) -> std::result::Result<String, String> {
        Ok(s.to_string())
    }
}

impl SettingValue for PathBuf {
    fn py_type() -> String {
        "str | os.PathLike[str]".into()
    }
    fn parse_text(s: &str) -> std::result::Result<PathBuf, String> {
        Ok(PathBuf::from(s))
    }
}

impl<T: SettingValue> SettingValue for Option<T> {
    const SWEEP: Option<SweepKind> = T::SWEEP;
    fn py_type() -> String {
        T::py_type()
    }
    fn parse_text(s: &str) -> std::result::Result<Option<T>, String> {
        T::parse_text(s).map(Some)
    }
}

/// `parse` for a setting of type `T`.
pub fn parse_as<T: SettingValue>(s: &str) -> std::result::Result<Value, String> {
    let v = T::parse_text(s)?;
    serde_json::to_value(v).map_err(|e| e.to_string())
}

/// `coerce` for a setting of type `T`: a number, switch or text is read as its command-line
/// text would be (so a negative count gets the count's message); null is no value.
pub fn coerce_as<T: SettingValue>(v: Value) -> std::result::Result<Value, String> {
    let typed: T = match &v {
        Value::Null => {
            serde_json::from_value(Value::Null).map_err(|_| "needs a value".to_string())?
        }
        Value::String(s) => T::parse_text(s)?,
        Value::Number(_) | Value::Bool(_) => T::parse_text(&v.to_string())?,
        _ => return Err(format!("{v} is not a valid value")),
    };
    serde_json::to_value(typed).map_err(|e| e.to_string())
}

/// Declares a config struct and its `SETTINGS` table from one list: each field's doc comment
/// is its help, `= default` its default (none: required), `{ ... }` its `Meta`.
#[macro_export]
macro_rules! settings {
    (
        $(#[$outer:meta])*
        pub struct $config:ident {
            $(
                $(#[doc = $doc:literal])*
                $name:ident : $ty:ty $(= $default:expr)? , { $($meta:tt)* }
            )*
        }
    ) => {
        $(#[$outer])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        pub struct $config {
            $( $(#[doc = $doc])* pub $name: $ty, )*
        }

        impl $config {
            /// Every setting, in the order of the declaration.
            pub const SETTINGS: &'static [$crate::exp::Setting] = &[
                $(
                    $crate::exp::Setting {
                        name: stringify!($name),
                        doc: concat!($($doc, " "),*),
                        required: $crate::settings!(@required $($default)?),
                        flag: <$ty as $crate::exp::SettingValue>::FLAG,
                        sweep_kind: <$ty as $crate::exp::SettingValue>::SWEEP,
                        default: || $crate::settings!(@default $ty $(, $default)?),
                        parse: $crate::exp::setting::parse_as::<$ty>,
                        coerce: $crate::exp::setting::coerce_as::<$ty>,
                        py_type: <$ty as $crate::exp::SettingValue>::py_type,
                        meta: $crate::exp::Meta { $($meta)* ..$crate::exp::Meta::NONE },
                    },
                )*
            ];
        }
    };
    (@required) => { true };
    (@required $default:expr) => { false };
    (@default $ty:ty) => { serde_json::Value::Null };
    (@default $ty:ty, $default:expr) => {{
        let v: $ty = $default;
        serde_json::to_value(v).expect("a default serializes")
    }};
}

/// The setting called `name` (or aliased so) in `settings`.
pub fn find<'s>(settings: &'s [Setting], name: &str) -> Option<&'s Setting> {
    let bare = name.trim_start_matches('-');
    settings.iter().find(|s| {
        s.name == bare
            || s.meta
                .aliases
                .iter()
                .any(|a| a.trim_start_matches('-') == bare)
    })
}

fn unknown(settings: &[Setting], name: &str) -> Error {
    Error::UnknownSetting {
        name: name.to_string(),
        known: settings
            .iter()
            .map(|s| s.name)
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A value is "given" unless it is null or a switch left off.
fn present(v: &Value) -> bool {
    !matches!(v, Value::Null | Value::Bool(false))
}

/// A config from the settings a user gave (by name or alias), each coerced to its type, with
/// every other at its default. Unknown names, two conflicting settings and a missing required
/// one are errors naming them.
pub fn from_given<C: DeserializeOwned>(
    settings: &[Setting],
    given: &Map<String, Value>,
) -> Result<C> {
    let mut values = Map::new();
    for (name, v) in given {
        let s = find(settings, name).ok_or_else(|| unknown(settings, name))?;
        let v = (s.coerce)(v.clone()).map_err(|message| Error::Config {
            name: s.name.into(),
            message,
        })?;
        values.insert(s.name.to_string(), v);
    }
    for s in settings {
        for other in s.meta.conflicts {
            if values.get(s.name).is_some_and(present) && values.get(*other).is_some_and(present) {
                return Err(Error::Config {
                    name: s.name.into(),
                    message: format!("cannot be given together with {other}"),
                });
            }
        }
    }
    complete(settings, values)
}

/// A config from a full record (params.json's `args`): each setting as recorded, a missing
/// one at its default (a record older than the setting).
pub fn from_record<C: DeserializeOwned>(
    settings: &[Setting],
    record: &Map<String, Value>,
) -> Result<C> {
    let values = settings
        .iter()
        .filter_map(|s| record.get(s.name).map(|v| (s.name.to_string(), v.clone())))
        .collect();
    complete(settings, values)
}

fn complete<C: DeserializeOwned>(
    settings: &[Setting],
    mut values: Map<String, Value>,
) -> Result<C> {
    for s in settings {
        if !values.contains_key(s.name) {
            if s.required {
                return Err(Error::Config {
                    name: s.name.into(),
                    message: "is required".into(),
                });
            }
            values.insert(s.name.to_string(), (s.default)());
        }
    }
    serde_json::from_value(Value::Object(values.clone())).map_err(|e| {
        // serde names no field: the setting whose default in its place makes the rest
        // deserialize is the one at fault.
        let culprit = settings.iter().find(|s| {
            let mut fixed = values.clone();
            fixed.insert(s.name.to_string(), (s.default)());
            serde_json::from_value::<C>(Value::Object(fixed)).is_ok()
        });
        Error::Config {
            name: culprit.map_or("config", |s| s.name).into(),
            message: match culprit {
                Some(s) => format!("{e} (got {})", values[s.name]),
                None => e.to_string(),
            },
        }
    })
}

/// The settings in `argv` (`--name v`, `--name=v`, a bare switch, CS285's aliases), as text:
/// the command-line form for callers without a command-line parser (Python's
/// `run_hw1(["-env", "Hopper-v4", ...])`).
pub fn given_from_argv(settings: &[Setting], argv: &[String]) -> Result<Map<String, Value>> {
    let mut given = Map::new();
    let mut words = argv.iter();
    while let Some(word) = words.next() {
        let Some(flag) = word.strip_prefix('-') else {
            return Err(Error::Config {
                name: word.clone(),
                message: "is not a flag (flags start with --)".into(),
            });
        };
        let (name, inline) = match flag.split_once('=') {
            Some((n, v)) => (n, Some(v.to_string())),
            None => (flag, None),
        };
        let s = find(settings, name).ok_or_else(|| unknown(settings, name))?;
        let text = match (s.is_switch(), inline) {
            (true, None) => "true".to_string(),
            (_, Some(v)) => v,
            (false, None) => words.next().cloned().ok_or_else(|| Error::Config {
                name: s.name.into(),
                message: "needs a value".into(),
            })?,
        };
        let v = (s.parse)(&text).map_err(|message| Error::Config {
            name: s.name.into(),
            message,
        })?;
        given.insert(s.name.to_string(), v);
    }
    Ok(given)
}
