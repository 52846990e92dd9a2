//! Constructor options by Gymnasium's names: `EnvOptions` as a caller gives them, `Opt` (a
//! task field an option sets) and `apply`, which parses each value into its field.
use crate::error::{Error, Result};

/// Constructor arguments for `make`, by Gymnasium's names (`ctrl_cost_weight=0.1`,
/// `healthy_z_range=0.8,2.0`, `terminate_when_unhealthy=false`), plus `max_episode_steps`.
#[derive(Debug, Clone, Default)]
pub struct EnvOptions {
    pub args: Vec<(String, String)>,
    pub max_episode_steps: Option<usize>,
}

impl EnvOptions {
    pub fn with_max_episode_steps(steps: Option<usize>) -> EnvOptions {
        EnvOptions {
            args: Vec::new(),
            max_episode_steps: steps,
        }
    }
    /// Parses `name=value` pairs.
    pub fn parse_args(pairs: &[String]) -> Result<Vec<(String, String)>> {
        pairs
            .iter()
            .map(|p| {
                p.split_once('=')
                    .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                    .ok_or_else(|| Error::Config {
                        name: "env option".into(),
                        message: format!("'{p}' is not name=value"),
                    })
            })
            .collect()
    }
}

/// A task field an option sets, by the type its value parses as.
pub enum Opt<'a> {
    F64(&'a mut f64),
    Bool(&'a mut bool),
    /// Gymnasium's `(low, high)` tuple, written `low,high` (parentheses allowed).
    Range(&'a mut (f64, f64)),
    Str(&'a mut String),
    Usize(&'a mut usize),
}

/// An option's value, typed (what Python gives Gymnasium's constructor).
#[derive(Debug, Clone, PartialEq)]
pub enum OptValue {
    F64(f64),
    Bool(bool),
    Range(f64, f64),
    Str(String),
    Usize(usize),
}

impl Opt<'_> {
    /// The field's current value.
    pub fn value(&self) -> OptValue {
        match self {
            Opt::F64(x) => OptValue::F64(**x),
            Opt::Bool(x) => OptValue::Bool(**x),
            Opt::Range(x) => OptValue::Range(x.0, x.1),
            Opt::Str(x) => OptValue::Str(x.to_string()),
            Opt::Usize(x) => OptValue::Usize(**x),
        }
    }
}

/// The value as `apply` parses it, so a default written back is the same config.
impl std::fmt::Display for OptValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OptValue::F64(x) => write!(f, "{x}"),
            OptValue::Bool(x) => write!(f, "{x}"),
            OptValue::Range(lo, hi) => write!(f, "{lo},{hi}"),
            OptValue::Str(x) => write!(f, "{x}"),
            OptValue::Usize(x) => write!(f, "{x}"),
        }
    }
}

/// Sets each `name=value` of `args` into the field of that name; an unknown name or a value
/// that does not parse is an error naming the env (`id`) and what it expected.
pub fn apply(
    id: &str,
    args: &[(String, String)],
    mut fields: Vec<(&'static str, Opt<'_>)>,
) -> Result<()> {
    for (name, value) in args {
        let Some((_, field)) = fields.iter_mut().find(|(n, _)| n == name) else {
            return Err(Error::UnknownOption {
                env: id.into(),
                name: name.clone(),
                known: fields
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        set(field, value).map_err(|expected| Error::BadOption {
            env: id.into(),
            name: name.clone(),
            expected,
            value: value.clone(),
        })?;
    }
    Ok(())
}

/// Parses `value` into `field`; the error is what the field expects.
fn set(field: &mut Opt<'_>, value: &str) -> std::result::Result<(), &'static str> {
    match field {
        Opt::F64(x) => **x = parse_f64(value).ok_or("a number")?,
        Opt::Usize(x) => **x = value.parse().map_err(|_| "a whole number")?,
        Opt::Str(x) => **x = value.to_string(),
        Opt::Bool(x) => {
            **x = match value.to_ascii_lowercase().as_str() {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err("true or false"),
            }
        }
        Opt::Range(x) => {
            let range = "two numbers 'low,high'";
            let v = value.trim_matches(|c| c == '(' || c == ')');
            let (lo, hi) = v.split_once(',').ok_or(range)?;
            **x = (parse_f64(lo).ok_or(range)?, parse_f64(hi).ok_or(range)?);
        }
    }
    Ok(())
}

fn parse_f64(s: &str) -> Option<f64> {
    match s.trim() {
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        t => t.parse().ok(),
    }
}
