//! A sweep value: fixed, a list (a grid axis), or a distribution drawn per run.
//!
//! In TOML: `k = 0.8` (fixed), `k = [0.4, 0.8, 1.2]` (grid axis: every grid point gets
//! `runs` runs), `k = { uniform = [0.2, 1.2] }`, `{ log_uniform = [1e-3, 1e-1] }`,
//! `{ normal = { mean = 1.0, sd = 0.1, lo = 0.8, hi = 1.2 } }` (truncated to `[lo, hi]`),
//! `{ choice = [0.1, 0.5] }`. Strings take a fixed value, a list, or `{ choice = [...] }`.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use toml::Spanned;

use super::SpecError;

/// A numeric sweep value after validation.
#[derive(Debug, Clone, PartialEq)]
pub enum Num {
    Fixed(f64),
    /// Index into the sweep's grid axes.
    Grid(usize),
    Uniform(f64, f64),
    LogUniform(f64, f64),
    Normal {
        mean: f64,
        sd: f64,
        lo: f64,
        hi: f64,
    },
    Choice(Vec<f64>),
}

/// A string sweep value after validation.
#[derive(Debug, Clone, PartialEq)]
pub enum Text {
    Fixed(String),
    Grid(usize),
    Choice(Vec<String>),
}

/// One grid axis: its key path and its values.
#[derive(Debug, Clone, PartialEq)]
pub enum GridAxis {
    Num { key: String, values: Vec<f64> },
    Text { key: String, values: Vec<String> },
}

impl GridAxis {
    pub fn key(&self) -> &str {
        match self {
            GridAxis::Num { key, .. } | GridAxis::Text { key, .. } => key,
        }
    }
    pub fn len(&self) -> usize {
        match self {
            GridAxis::Num { values, .. } => values.len(),
            GridAxis::Text { values, .. } => values.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Where the values of one run come from: its grid coordinates and the axes.
pub struct Point<'a> {
    pub axes: &'a [GridAxis],
    pub coords: &'a [usize],
}

impl Num {
    /// The value for one run: grid values from `point`, draws from `rng`.
    pub fn draw<R: Rng + ?Sized>(&self, point: &Point<'_>, rng: &mut R) -> f64 {
        match self {
            Num::Fixed(x) => *x,
            Num::Grid(a) => match &point.axes[*a] {
                GridAxis::Num { values, .. } => values[point.coords[*a]],
                GridAxis::Text { .. } => unreachable!("numeric value bound to a text axis"),
            },
            Num::Uniform(lo, hi) => {
                if lo == hi {
                    *lo
                } else {
                    rng.random_range(*lo..*hi)
                }
            }
            Num::LogUniform(lo, hi) => {
                if lo == hi {
                    *lo
                } else {
                    rng.random_range(lo.ln()..hi.ln()).exp()
                }
            }
            Num::Normal { mean, sd, lo, hi } => {
                let d = Normal::new(*mean, *sd).expect("validated sd >= 0");
                // Rejection keeps the truncated normal exact; validation guarantees that
                // [lo, hi] holds a reasonable share of the mass. A bounded number of tries,
                // then the nearest bound, keeps the draw total.
                for _ in 0..10_000 {
                    let x = d.sample(rng);
                    if (*lo..=*hi).contains(&x) {
                        return x;
                    }
                }
                mean.clamp(*lo, *hi)
            }
            Num::Choice(xs) => xs[rng.random_range(0..xs.len())],
        }
    }

    /// Every value the parameter can take is inside `[lo, hi]`.
    pub fn within(&self, axes: &[GridAxis], lo: f64, hi: f64) -> bool {
        let ok = |x: f64| x >= lo && x <= hi;
        match self {
            Num::Fixed(x) => ok(*x),
            Num::Grid(a) => match &axes[*a] {
                GridAxis::Num { values, .. } => values.iter().all(|x| ok(*x)),
                GridAxis::Text { .. } => false,
            },
            Num::Uniform(a, b) | Num::LogUniform(a, b) => ok(*a) && ok(*b),
            Num::Normal { lo: a, hi: b, .. } => ok(*a) && ok(*b),
            Num::Choice(xs) => xs.iter().all(|x| ok(*x)),
        }
    }
}

impl Text {
    pub fn draw<R: Rng + ?Sized>(&self, point: &Point<'_>, rng: &mut R) -> String {
        match self {
            Text::Fixed(s) => s.clone(),
            Text::Grid(a) => match &point.axes[*a] {
                GridAxis::Text { values, .. } => values[point.coords[*a]].clone(),
                GridAxis::Num { .. } => unreachable!("text value bound to a numeric axis"),
            },
            Text::Choice(xs) => xs[rng.random_range(0..xs.len())].clone(),
        }
    }

    /// Every value the parameter can take.
    pub fn values<'a>(&'a self, axes: &'a [GridAxis]) -> Vec<&'a str> {
        match self {
            Text::Fixed(s) => vec![s.as_str()],
            Text::Grid(a) => match &axes[*a] {
                GridAxis::Text { values, .. } => values.iter().map(|s| s.as_str()).collect(),
                GridAxis::Num { .. } => vec![],
            },
            Text::Choice(xs) => xs.iter().map(|s| s.as_str()).collect(),
        }
    }
}

/// Parses sweep values, recording grid axes in the order they are met.
pub struct Parser<'a> {
    pub src: &'a str,
    pub axes: Vec<GridAxis>,
}

/// The magnitude no numeric sweep value may exceed ([`crate::spec::MAX_MAGNITUDE`]), refused
/// at load with its key path.
pub use crate::spec::MAX_MAGNITUDE;

/// The largest number of agents a sweep may ask for.
pub const MAX_AGENTS: f64 = 1e7;

/// The range `[lo, hi]` every value of the numeric sweep key `key` must lie in (its last
/// path segment decides): the number of agents in `[1, MAX_AGENTS]`; every other key in
/// `[-MAX_MAGNITUDE, MAX_MAGNITUDE]`, the keys' own checks (positive, within bounds, ...)
/// coming after. Subnormal values are refused for every key ([`Parser::num`]).
pub fn physical_range(key: &str) -> (f64, f64) {
    match key.rsplit('.').next().unwrap_or(key) {
        "n" => (1.0, MAX_AGENTS),
        _ => (-MAX_MAGNITUDE, MAX_MAGNITUDE),
    }
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

impl<'a> Parser<'a> {
    pub fn new(src: &'a str) -> Self {
        Self {
            src,
            axes: Vec::new(),
        }
    }

    /// 1-based line of a byte offset.
    pub(crate) fn line_of(&self, offset: usize) -> usize {
        self.src[..offset.min(self.src.len())]
            .bytes()
            .filter(|&b| b == b'\n')
            .count()
            + 1
    }

    pub fn err(&self, key: &str, v: &Spanned<toml::Value>, reason: impl Into<String>) -> SpecError {
        SpecError {
            key: key.to_string(),
            line: Some(self.line_of(v.span().start)),
            reason: reason.into(),
        }
    }

    fn pair(
        &self,
        key: &str,
        v: &Spanned<toml::Value>,
        x: &toml::Value,
        what: &str,
    ) -> Result<(f64, f64), SpecError> {
        match x
            .as_array()
            .map(|a| a.iter().map(as_f64).collect::<Option<Vec<f64>>>())
        {
            Some(Some(xs))
                if xs.len() == 2 && xs.iter().all(|x| x.is_finite()) && xs[0] <= xs[1] =>
            {
                Ok((xs[0], xs[1]))
            }
            _ => Err(self.err(
                key,
                v,
                format!("`{what}` takes [lo, hi] with finite lo <= hi"),
            )),
        }
    }

    /// A numeric value (fixed, grid, or distribution), every value it can take inside the
    /// key's physical range ([`physical_range`]).
    pub fn num(&mut self, key: &str, v: &Spanned<toml::Value>) -> Result<Num, SpecError> {
        let n = self.num_any(key, v)?;
        let (lo, hi) = physical_range(key);
        let values: Vec<f64> = match &n {
            Num::Fixed(x) => vec![*x],
            Num::Grid(a) => match &self.axes[*a] {
                GridAxis::Num { values, .. } => values.clone(),
                GridAxis::Text { .. } => Vec::new(),
            },
            Num::Uniform(a, b) | Num::LogUniform(a, b) => vec![*a, *b],
            Num::Normal { mean, lo, hi, .. } => vec![*mean, *lo, *hi],
            Num::Choice(xs) => xs.clone(),
        };
        for x in values {
            if x != 0.0 && x.abs() < f64::MIN_POSITIVE {
                return Err(self.err(key, v, format!("{x:e} is subnormal: no physical quantity of a run is that small (use 0 or a value of at least {:e})", f64::MIN_POSITIVE)));
            }
            if !(lo..=hi).contains(&x) {
                return Err(self.err(
                    key,
                    v,
                    format!("{x:e} is outside the physical range [{lo:e}, {hi:e}] of this key (docs/sweep.md, \"Ranges\")"),
                ));
            }
        }
        Ok(n)
    }

    fn num_any(&mut self, key: &str, v: &Spanned<toml::Value>) -> Result<Num, SpecError> {
        let inner = v.get_ref();
        if let Some(x) = as_f64(inner) {
            return if x.is_finite() {
                Ok(Num::Fixed(x))
            } else {
                Err(self.err(key, v, "must be finite"))
            };
        }
        match inner {
            toml::Value::Array(xs) => {
                let vals: Option<Vec<f64>> = xs.iter().map(as_f64).collect();
                match vals {
                    Some(vals) if !vals.is_empty() && vals.iter().all(|x| x.is_finite()) => {
                        self.axes.push(GridAxis::Num {
                            key: key.to_string(),
                            values: vals,
                        });
                        Ok(Num::Grid(self.axes.len() - 1))
                    }
                    Some(vals) if vals.is_empty() => {
                        Err(self.err(key, v, "an empty list gives a grid axis with no value"))
                    }
                    _ => Err(self.err(key, v, "a list (grid axis) must hold finite numbers")),
                }
            }
            toml::Value::Table(t) => {
                if t.len() != 1 {
                    return Err(self.err(key, v, "a distribution is a table with exactly one of uniform, log_uniform, normal, choice"));
                }
                let (name, x) = t.iter().next().unwrap();
                let nested = match x {
                    toml::Value::Array(xs) => xs.iter().any(|e| e.is_array() || e.is_table()),
                    toml::Value::Table(t) => t.values().any(|e| e.is_array() || e.is_table()),
                    _ => false,
                };
                if nested {
                    return Err(self.err(
                        key,
                        v,
                        "a grid axis (a list) cannot sit inside a distribution: a list of whole values is a grid (k = [0.2, 0.4]); to compare distributions, write one variant or one sweep per distribution",
                    ));
                }
                match name.as_str() {
                    "uniform" => {
                        let (lo, hi) = self.pair(key, v, x, "uniform")?;
                        Ok(Num::Uniform(lo, hi))
                    }
                    "log_uniform" => {
                        let (lo, hi) = self.pair(key, v, x, "log_uniform")?;
                        if lo <= 0.0 {
                            return Err(self.err(key, v, "`log_uniform` needs lo > 0"));
                        }
                        Ok(Num::LogUniform(lo, hi))
                    }
                    "normal" => {
                        let get = |f: &str| x.get(f).and_then(as_f64);
                        let extra = x.as_table().map(|t| t.keys().any(|k| !["mean", "sd", "lo", "hi"].contains(&k.as_str())));
                        match (get("mean"), get("sd"), get("lo"), get("hi"), extra) {
                            (Some(mean), Some(sd), Some(lo), Some(hi), Some(false))
                                if sd >= 0.0 && lo <= hi && [mean, sd, lo, hi].iter().all(|x| x.is_finite()) =>
                            {
                                // Rejection sampling needs some mass in [lo, hi].
                                if sd == 0.0 && !(lo..=hi).contains(&mean) || sd > 0.0 && (lo - mean) / sd > 3.0 || sd > 0.0 && (mean - hi) / sd > 3.0 {
                                    return Err(self.err(key, v, "`normal`: [lo, hi] lies more than 3 sd from the mean"));
                                }
                                Ok(Num::Normal { mean, sd, lo, hi })
                            }
                            _ => Err(self.err(key, v, "`normal` takes { mean, sd >= 0, lo <= hi } (finite numbers, no other key)")),
                        }
                    }
                    "choice" => match x.as_array().map(|a| a.iter().map(as_f64).collect::<Option<Vec<f64>>>()) {
                        Some(Some(xs)) if !xs.is_empty() && xs.iter().all(|x| x.is_finite()) => Ok(Num::Choice(xs)),
                        _ => Err(self.err(key, v, "`choice` takes a non-empty list of finite numbers")),
                    },
                    "tune" => Err(self.err(
                        key,
                        v,
                        "a { tune = [lo, hi] } range is searched by `consensus-mc tune` (with tuning.method = \"cmaes\"); `run` takes a value, a list or a distribution (uniform, log_uniform, normal, choice)",
                    )),
                    other => Err(self.err(
                        key,
                        v,
                        format!("unknown distribution `{other}`: expected uniform, log_uniform, normal or choice"),
                    )),
                }
            }
            other => Err(self.err(
                key,
                v,
                format!(
                    "expected a number, a list or a distribution, got {}",
                    other.type_str()
                ),
            )),
        }
    }

    /// A string value (fixed, grid, or choice) that must be one of `allowed`.
    pub fn text(
        &mut self,
        key: &str,
        v: &Spanned<toml::Value>,
        allowed: &[&str],
    ) -> Result<Text, SpecError> {
        let check = |s: &str| -> Result<String, SpecError> {
            if allowed.contains(&s) {
                Ok(s.to_string())
            } else {
                Err(self.err(
                    key,
                    v,
                    format!(
                        "unknown value `{s}`, expected one of {}",
                        allowed.join(", ")
                    ),
                ))
            }
        };
        let strings = |xs: &Vec<toml::Value>| -> Option<Vec<String>> {
            xs.iter()
                .map(|x| x.as_str().map(|s| s.to_string()))
                .collect()
        };
        match v.get_ref() {
            toml::Value::String(s) => Ok(Text::Fixed(check(s)?)),
            toml::Value::Array(xs) => match strings(xs) {
                Some(vals) if !vals.is_empty() => {
                    for s in &vals {
                        check(s)?;
                    }
                    self.axes.push(GridAxis::Text {
                        key: key.to_string(),
                        values: vals,
                    });
                    Ok(Text::Grid(self.axes.len() - 1))
                }
                Some(_) => Err(self.err(key, v, "an empty list gives a grid axis with no value")),
                None => Err(self.err(key, v, "a list (grid axis) must hold strings")),
            },
            toml::Value::Table(t) if t.len() == 1 && t.contains_key("choice") => {
                match t["choice"].as_array().and_then(strings) {
                    Some(vals) if !vals.is_empty() => {
                        for s in &vals {
                            check(s)?;
                        }
                        Ok(Text::Choice(vals))
                    }
                    _ => Err(self.err(key, v, "`choice` takes a non-empty list of strings")),
                }
            }
            other => Err(self.err(
                key,
                v,
                format!(
                    "expected a string, a list of strings or {{ choice = [...] }}, got {}",
                    other.type_str()
                ),
            )),
        }
    }
}
