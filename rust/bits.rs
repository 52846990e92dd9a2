//! f64 fields through serde as their bit patterns (`#[serde(with = "crate::bits::...")]`):
//! JSON's decimal text need not give back the same float, and it has no NaN.
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One f64.
pub mod one {
    use super::*;

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        v.to_bits().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        u64::deserialize(d).map(f64::from_bits)
    }
}

/// A list of f64.
pub mod many {
    use super::*;

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| x.to_bits()))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<u64>::deserialize(d).map(|v| v.into_iter().map(f64::from_bits).collect())
    }
}

/// An optional f64.
pub mod optional {
    use super::*;

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.map(f64::to_bits).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<u64>::deserialize(d).map(|v| v.map(f64::from_bits))
    }
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct T {
        #[serde(with = "super::one")]
        a: f64,
        #[serde(with = "super::many")]
        b: Vec<f64>,
        #[serde(with = "super::optional")]
        d: Option<f64>,
    }

    #[test]
    fn json_gives_back_every_bit() {
        let t = T {
            a: 0.1 + 0.2,
            b: vec![f64::NAN, -0.0, f64::INFINITY, 1e-310, std::f64::consts::PI],
            d: Some(f64::MIN_POSITIVE),
        };
        let text = serde_json::to_string(&t).unwrap();
        let back: T = serde_json::from_str(&text).unwrap();
        assert_eq!(back.a.to_bits(), t.a.to_bits());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.b), bits(&t.b));
        assert_eq!(back.d.map(f64::to_bits), t.d.map(f64::to_bits));
    }
}
