//! The `sweep` section: parameters to vary, and their expansion into manifest variants.
//!
//! ```yaml
//! sweep:
//!   scene.materials.ball.exponent: [1, 10, 100, 1000]        # a list of values
//!   render.spp: {from: 1, to: 10000, steps: 9, scale: log}   # a range (scale: linear default)
//!   zip: false                                               # true: pair the i-th values
//! ```
//!
//! A key other than `zip` is a path of field names (and list indices) into the typed
//! manifest. Several keys form the cartesian product of their values, in the order written
//! (the last key varies fastest); with `zip: true` all keys must have equally many values and
//! variant *i* takes the *i*-th of each. Each variant is the manifest with those values set;
//! the plan deduplicates stages that come out identical, so stages that do not depend on a
//! swept value exist once.

use std::fmt;

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use super::check::{Check, CheckCx};

/// Most variants a sweep may expand to; more is almost certainly a mistake.
pub const MAX_VARIANTS: usize = 100_000;

/// The `sweep:` section.
#[derive(Debug, Clone, Default)]
pub struct SweepSection {
    /// Pair the values instead of taking the cartesian product.
    pub zip: Option<Spanned<bool>>,
    /// The swept parameters, in the order written.
    pub params: Vec<SweepParam>,
}

/// One swept parameter.
#[derive(Debug, Clone)]
pub struct SweepParam {
    /// Dotted path into the manifest (`scene.materials.ball.exponent`).
    pub path: Spanned<String>,
    /// Its values.
    pub values: Spanned<SweepValues>,
}

/// The values of a swept parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepValues {
    /// Written out: `[1, 10, 100]`.
    List(Vec<serde_json::Value>),
    /// A range: `{from, to, steps, scale}`.
    Range(RangeSpec),
}

/// `{from: 1, to: 10000, steps: 9, scale: log}`: `steps` values from `from` to `to`
/// inclusive, evenly spaced on the scale.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// How many values (≥ 2; the ends are included).
    pub steps: u32,
    /// Spacing of the values.
    #[serde(default)]
    pub scale: Scale,
}

/// How the values of a range are spaced.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Equal differences: `from + (to − from)·i/(steps − 1)`.
    #[default]
    Linear,
    /// Equal ratios: `from·(to/from)^(i/(steps − 1))`; needs `from, to > 0`.
    Log,
}

impl RangeSpec {
    /// The values, or why there are none. Integral values come out as JSON integers so that
    /// they fit integer fields.
    pub fn values(&self) -> Result<Vec<serde_json::Value>, String> {
        if !self.from.is_finite() || !self.to.is_finite() {
            return Err("`from` and `to` must be finite numbers".into());
        }
        if self.steps < 2 {
            return Err(format!("`steps: {}` must be at least 2 (the ends are included); for one value write a list", self.steps));
        }
        if self.scale == Scale::Log && (self.from <= 0.0 || self.to <= 0.0) {
            return Err("`scale: log` needs `from` and `to` greater than 0".into());
        }
        let n = self.steps - 1;
        Ok((0..=n)
            .map(|i| {
                let t = f64::from(i) / f64::from(n);
                let x = match (i, self.scale) {
                    (0, _) => self.from,
                    (i, _) if i == n => self.to,
                    (_, Scale::Linear) => self.from + (self.to - self.from) * t,
                    (_, Scale::Log) => self.from * (self.to / self.from).powf(t),
                };
                json_number(x)
            })
            .collect())
    }
}

/// `x` as JSON: an integer if it is one (and exactly representable), else a float.
fn json_number(x: f64) -> serde_json::Value {
    if x.fract() == 0.0 && x.abs() < 9.007_199_254_740_992e15 {
        serde_json::Value::from(x as i64)
    } else {
        serde_json::Value::from(x)
    }
}

impl SweepValues {
    /// The values in order.
    pub fn values(&self) -> Result<Vec<serde_json::Value>, String> {
        match self {
            SweepValues::List(v) if v.is_empty() => Err("the list of values is empty".into()),
            SweepValues::List(v) => Ok(v.clone()),
            SweepValues::Range(r) => r.values(),
        }
    }
}

/// One point of a sweep: a value for every swept path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// `(path, value)` in the order the sweep names them.
    pub values: Vec<(String, serde_json::Value)>,
}

impl Point {
    /// A short label: `exponent=10,spp=64,name=D65` (last path segment of each; strings
    /// unquoted).
    pub fn label(&self) -> String {
        let parts: Vec<String> = self
            .values
            .iter()
            .map(|(path, v)| {
                let v = v.as_str().map_or_else(|| v.to_string(), str::to_string);
                format!("{}={v}", path.rsplit('.').next().unwrap_or(path))
            })
            .collect();
        parts.join(",")
    }
}

impl SweepSection {
    /// The points of the sweep (the cartesian product or the zip of the values), or the
    /// index of the parameter at fault and why.
    pub fn points(&self) -> Result<Vec<Point>, (Option<usize>, String)> {
        let lists: Vec<Vec<serde_json::Value>> = self
            .params
            .iter()
            .enumerate()
            .map(|(i, p)| p.values.value.values().map_err(|e| (Some(i), e)))
            .collect::<Result<_, _>>()?;
        let paths: Vec<&str> = self.params.iter().map(|p| p.path.value.as_str()).collect();
        if lists.is_empty() {
            return Ok(Vec::new());
        }
        if self.zip.as_ref().is_some_and(|z| z.value) {
            let n = lists[0].len();
            if let Some(i) = lists.iter().position(|l| l.len() != n) {
                return Err((Some(i), format!("`zip: true` needs equally many values for every key: `{}` has {n}, `{}` has {}", paths[0], paths[i], lists[i].len())));
            }
            return Ok((0..n).map(|k| Point { values: paths.iter().zip(&lists).map(|(p, l)| (p.to_string(), l[k].clone())).collect() }).collect());
        }
        let total = lists.iter().try_fold(1usize, |acc, l| acc.checked_mul(l.len()).filter(|&t| t <= MAX_VARIANTS));
        let Some(total) = total else {
            return Err((None, format!("the sweep expands to more than {MAX_VARIANTS} variants; sweep fewer values")));
        };
        // Mixed-radix counting, the last key varying fastest.
        Ok((0..total)
            .map(|mut k| {
                let mut values = vec![(String::new(), serde_json::Value::Null); lists.len()];
                for (j, l) in lists.iter().enumerate().rev() {
                    values[j] = (paths[j].to_string(), l[k % l.len()].clone());
                    k /= l.len();
                }
                Point { values }
            })
            .collect())
    }
}

/// Sets the field at dotted `path` in `doc` (the manifest as JSON) to `value`, or says which
/// segment does not exist.
pub fn set_path(doc: &mut serde_json::Value, path: &str, value: serde_json::Value) -> Result<(), String> {
    let mut here = doc;
    let mut walked = String::new();
    for segment in path.split('.') {
        let at = if walked.is_empty() { "the manifest".to_string() } else { format!("`{walked}`") };
        here = match here {
            serde_json::Value::Object(map) => {
                let known: Vec<&str> = map.keys().map(String::as_str).collect();
                if !map.contains_key(segment) {
                    let hint = super::diagnostics::did_you_mean(segment, known.iter().copied());
                    return Err(format!("{at} has no field `{segment}`{hint} (it has: {})", known.join(", ")));
                }
                map.get_mut(segment).expect("checked above")
            }
            serde_json::Value::Array(items) => {
                let len = items.len();
                match segment.parse::<usize>().ok().and_then(|i| items.get_mut(i)) {
                    Some(item) => item,
                    None => return Err(format!("{at} is a list of {len}; `{segment}` is not an index in it")),
                }
            }
            serde_json::Value::Null => return Err(format!("{at} is not set in the manifest; write it out to sweep inside it")),
            _ => return Err(format!("{at} is a single value; it has no field `{segment}`")),
        };
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(segment);
    }
    *here = value;
    Ok(())
}

impl Check for SweepSection {
    fn check(&self, cx: &mut CheckCx) {
        let mut values_ok = true;
        for p in &self.params {
            if p.path.value.split('.').next() == Some("sweep") {
                cx.error(&p.path, "a sweep cannot sweep its own section");
            }
            if let Err(e) = p.values.value.values() {
                cx.error(&p.values, e);
                values_ok = false;
            }
        }
        if values_ok && let Err((at, e)) = self.points() {
            let at = at.or((!self.params.is_empty()).then_some(0)).map_or(serde_saphyr::Location::UNKNOWN, |i| self.params[i].path.referenced);
            cx.error_at(&at, e);
        }
    }
}

impl<'de> Deserialize<'de> for SweepSection {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct SectionVisitor;
        impl<'de> Visitor<'de> for SectionVisitor {
            type Value = SweepSection;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of parameter paths to value lists or ranges, with an optional `zip: true`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SweepSection, A::Error> {
                let mut section = SweepSection::default();
                while let Some(key) = map.next_key::<Spanned<String>>()? {
                    if key.value == "zip" {
                        section.zip = Some(map.next_value()?);
                    } else if section.params.iter().any(|p| p.path.value == key.value) {
                        return Err(de::Error::custom(format!("`{}` is swept twice", key.value)));
                    } else {
                        section.params.push(SweepParam { path: key, values: map.next_value()? });
                    }
                }
                Ok(section)
            }
        }
        d.deserialize_map(SectionVisitor)
    }
}

impl<'de> Deserialize<'de> for SweepValues {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ValuesVisitor;
        impl<'de> Visitor<'de> for ValuesVisitor {
            type Value = SweepValues;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of values `[1, 2, 3]` or a range `{from: 1, to: 10, steps: 4, scale: linear}`")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SweepValues, A::Error> {
                let mut values = Vec::new();
                while let Some(v) = seq.next_element()? {
                    values.push(v);
                }
                Ok(SweepValues::List(values))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<SweepValues, A::Error> {
                RangeSpec::deserialize(de::value::MapAccessDeserializer::new(map)).map(SweepValues::Range)
            }
        }
        d.deserialize_any(ValuesVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn range(from: f64, to: f64, steps: u32, scale: Scale) -> Vec<serde_json::Value> {
        RangeSpec { from, to, steps, scale }.values().unwrap()
    }

    #[test]
    fn log_range_hits_decades_exactly() {
        let v = range(1.0, 10_000.0, 5, Scale::Log);
        assert_eq!(v, [1, 10, 100, 1000, 10000].map(serde_json::Value::from));
    }

    #[test]
    fn linear_range_includes_ends() {
        assert_eq!(range(0.0, 1.0, 3, Scale::Linear), vec![serde_json::json!(0), serde_json::json!(0.5), serde_json::json!(1)]);
    }

    #[test]
    fn bad_ranges_say_why() {
        assert!(RangeSpec { from: 0.0, to: 1.0, steps: 3, scale: Scale::Log }.values().unwrap_err().contains("greater than 0"));
        assert!(RangeSpec { from: 0.0, to: 1.0, steps: 1, scale: Scale::Linear }.values().unwrap_err().contains("at least 2"));
        assert!(RangeSpec { from: f64::NAN, to: 1.0, steps: 3, scale: Scale::Linear }.values().is_err());
    }

    fn section(yaml: &str) -> SweepSection {
        serde_saphyr::from_str(yaml).unwrap()
    }

    #[test]
    fn product_varies_last_key_fastest() {
        let s = section("a: [1, 2]\nb: [p, q, r]\n");
        let pts = s.points().unwrap();
        assert_eq!(pts.len(), 6);
        assert_eq!(pts[1].label(), "a=1,b=q");
        assert_eq!(pts[3].label(), "a=2,b=p");
    }

    #[test]
    fn zip_pairs_and_needs_equal_lengths() {
        assert_eq!(section("zip: true\na: [1, 2]\nb: [3, 4]\n").points().unwrap().len(), 2);
        assert!(section("zip: true\na: [1, 2]\nb: [3]\n").points().is_err());
    }

    #[test]
    fn set_path_reports_missing_segment() {
        let mut doc = serde_json::json!({"scene": {"spp": 1}, "render": null});
        set_path(&mut doc, "scene.spp", 4.into()).unwrap();
        assert_eq!(doc["scene"]["spp"], 4);
        assert!(set_path(&mut doc, "scene.sp", 4.into()).unwrap_err().contains("did you mean `spp`"));
        assert!(set_path(&mut doc, "render.spp", 4.into()).unwrap_err().contains("not set"));
    }
}
