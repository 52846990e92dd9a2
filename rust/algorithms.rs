//! The algorithm registry: every `exp::Algorithm` mjil runs, by name — the one list the
//! command line, sweeps, tune and Python dispatch through (the experiment core itself knows
//! none of them).
use crate::exp::Algorithm;

/// The algorithms by name (`Algorithm::NAME`), for messages: the same list as
/// `with_algorithm!`'s.
pub const ALGORITHMS: &[&str] = &[
    <crate::il::BcDagger as Algorithm>::NAME,
    <crate::rl::Sac as Algorithm>::NAME,
    <crate::lfd::Sqil as Algorithm>::NAME,
    <crate::lfd::IqLearn as Algorithm>::NAME,
    <crate::lfd::Dac as Algorithm>::NAME,
];

/// `with_algorithm!(name, A => expr, other => fallback)`: `expr` with the type `A` bound to the
/// algorithm whose `Algorithm::NAME` is `name` (the one list of them: the sweep, tune and
/// Python dispatch through it), or `fallback` with the unknown name bound to `other`.
#[macro_export]
macro_rules! with_algorithm {
    ($name:expr, $a:ident => $body:expr, $other:ident => $unknown:expr) => {{
        let $other: &str = $name;
        if $other == <$crate::il::BcDagger as $crate::exp::Algorithm>::NAME {
            type $a = $crate::il::BcDagger;
            $body
        } else if $other == <$crate::rl::Sac as $crate::exp::Algorithm>::NAME {
            type $a = $crate::rl::Sac;
            $body
        } else if $other == <$crate::lfd::Sqil as $crate::exp::Algorithm>::NAME {
            type $a = $crate::lfd::Sqil;
            $body
        } else if $other == <$crate::lfd::IqLearn as $crate::exp::Algorithm>::NAME {
            type $a = $crate::lfd::IqLearn;
            $body
        } else if $other == <$crate::lfd::Dac as $crate::exp::Algorithm>::NAME {
            type $a = $crate::lfd::Dac;
            $body
        } else {
            $unknown
        }
    }};
}
