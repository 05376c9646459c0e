//! `[effects]` of a sweep: each level checked against its range over every value it can take
//! (fixed, grid axis or distribution), then drawn once per run into the scenario's
//! [`EffectsSpec`].

use rand_chacha::ChaCha8Rng;

use super::param::{Num, Parser, Point, Text};
use super::spec::{EffectsSweep, V};
use super::{EffectsDraw, SpecError, bounds};
use crate::effects::AgentEffect;
use crate::spec::{
    DelayPerEdge, DelaySpec, EffectsSpec, GilbertElliottSpec, MAX_DELAY, NoiseKind, NoiseScale,
    NoiseSpec, QuantSpec, World,
};

/// Checks that every value `n` can take lies in `[lo, hi]` (`open` excludes the ends).
fn within(
    p: &Parser,
    key: &str,
    v: &V,
    n: &Num,
    (lo, hi): (f64, f64),
    open: bool,
) -> Result<(), SpecError> {
    let (a, b) = bounds(n, &p.axes);
    let ok = if open {
        a > lo && b < hi
    } else {
        a >= lo && b <= hi
    };
    if ok {
        return Ok(());
    }
    let range = if open {
        format!("({lo}, {hi})")
    } else {
        format!("[{lo}, {hi}]")
    };
    let got = if a == b {
        format!("{a}")
    } else {
        format!("values in [{a}, {b}]")
    };
    Err(p.err(key, v, format!("must lie in {range}, got {got}")))
}

/// A level of `[effects]`: a value of `key` inside `range` (`open`: without its ends).
fn level(
    p: &mut Parser,
    key: &str,
    v: &Option<V>,
    range: (f64, f64),
    open: bool,
) -> Result<Option<Num>, SpecError> {
    v.as_ref()
        .map(|v| {
            let n = p.num(key, v)?;
            within(p, key, v, &n, range, open)?;
            Ok(n)
        })
        .transpose()
}

/// A word of `[effects]` among `allowed` (the first when the key is left out).
fn text(p: &mut Parser, key: &str, v: &Option<V>, allowed: &[&str]) -> Result<Text, SpecError> {
    match v {
        Some(v) => p.text(key, v, allowed),
        None => Ok(Text::Fixed(allowed[0].to_string())),
    }
}

/// A delay is a whole number of samples: a value given as such must be one (a drawn delay is
/// rounded to the nearest sample, docs/sweep.md).
fn check_whole_delay(p: &Parser, v: &Option<V>, delay: &Option<Num>) -> Result<(), SpecError> {
    if let (Some(v), Some(n)) = (v, delay) {
        let given: &[f64] = match n {
            Num::Fixed(x) => std::slice::from_ref(x),
            Num::Choice(xs) => xs,
            Num::Grid(a) => match &p.axes[*a] {
                super::param::GridAxis::Num { values, .. } => values,
                super::param::GridAxis::Text { .. } => &[],
            },
            _ => &[],
        };
        if let Some(x) = given.iter().find(|x| x.fract() != 0.0) {
            return Err(p.err(
                "effects.delay",
                v,
                format!("is a number of samples: {x} is not a whole number"),
            ));
        }
    }
    Ok(())
}

/// The loss model: one per sweep; Gilbert–Elliott needs its mean bad spell, and a long-run
/// rate the spell can give.
fn check_loss_model(
    p: &Parser,
    e: &EffectsSweep,
    loss_model: &Text,
    loss_burst: &Option<Num>,
    p_loss: &Option<Num>,
) -> Result<(), SpecError> {
    let ge = match (loss_model, &e.loss_model) {
        (Text::Fixed(m), _) => m == "gilbert_elliott",
        (_, Some(v)) => {
            return Err(p.err(
                "effects.loss_model",
                v,
                "must be one loss model (compare them in two sweeps at the same p_loss)",
            ));
        }
        (_, None) => unreachable!("the default loss model is a fixed word"),
    };
    match (ge, loss_burst, &e.loss_burst, &e.p_loss) {
        (false, Some(_), Some(v), _) => {
            return Err(p.err(
                "effects.loss_burst",
                v,
                "is the Gilbert–Elliott channel's mean bad spell: it needs loss_model = \"gilbert_elliott\"",
            ));
        }
        (true, None, _, _) => {
            let v = e.loss_model.as_ref().expect("given");
            return Err(p.err(
                "effects.loss_model",
                v,
                "gilbert_elliott needs loss_burst, the mean bad spell in samples (>= 1)",
            ));
        }
        (true, Some(b), _, Some(v)) => {
            // p_good_bad = p / (1 - p) / B must be a probability: p <= B / (B + 1).
            let (b_lo, _) = bounds(b, &p.axes);
            let (_, p_hi) = p_loss.as_ref().map_or((0.0, 0.0), |n| bounds(n, &p.axes));
            if p_hi > b_lo / (b_lo + 1.0) {
                return Err(p.err(
                    "effects.p_loss",
                    v,
                    format!(
                        "under loss_model = \"gilbert_elliott\" a long-run loss rate of {p_hi} needs bad spells of at least {} samples, and loss_burst can be {b_lo}: p_loss <= loss_burst / (loss_burst + 1)",
                        p_hi / (1.0 - p_hi)
                    ),
                ));
            }
        }
        _ => {}
    }
    Ok(())
}

/// The quantiser: uniform with its step, or logarithmic with its ratio (`None`: off).
fn quantiser(
    p: &mut Parser,
    quantisation: &Option<V>,
    step: Option<Num>,
    ratio: Option<Num>,
) -> Result<Option<(Text, Num)>, SpecError> {
    Ok(match quantisation {
        None => {
            if step.is_some() || ratio.is_some() {
                return Err(SpecError::new(
                    "effects.quantisation",
                    "missing: quantisation_step or quantisation_ratio is given without the quantiser (uniform or logarithmic)",
                ));
            }
            None
        }
        Some(v) => {
            let kind = p.text("effects.quantisation", v, &["uniform", "logarithmic"])?;
            let Text::Fixed(k) = &kind else {
                return Err(p.err(
                    "effects.quantisation",
                    v,
                    "must be one quantiser (vary its step or ratio instead)",
                ));
            };
            let lv = match (k.as_str(), step, ratio) {
                ("uniform", Some(s), None) => s,
                ("logarithmic", None, Some(r)) => r,
                ("uniform", _, _) => {
                    return Err(p.err(
                        "effects.quantisation_step",
                        v,
                        "the uniform quantiser takes quantisation_step (and no quantisation_ratio)",
                    ));
                }
                _ => {
                    return Err(p.err(
                        "effects.quantisation_ratio",
                        v,
                        "the logarithmic quantiser takes quantisation_ratio (and no quantisation_step)",
                    ));
                }
            };
            Some((kind, lv))
        }
    })
}

macro_rules! agent_levels {
    ($(
        $(#[$doc:meta])*
        $kind:ident $name:ident { column: $column:literal, },
    )*) => {
        /// The levels of the per-agent effects of the list [`crate::for_each_effect`], each
        /// a value of its key `effects.<name>` (`None`: off).
        #[derive(Debug, Clone, PartialEq, Default)]
        pub struct AgentLevels {
            $(pub $name: Option<Num>,)*
        }

        impl AgentLevels {
            /// Each effect's key, checked over every value it can take against the levels
            /// its file gives ([`AgentEffect::LEVELS`]), in the order of the list.
            fn compile(p: &mut Parser, e: &EffectsSweep) -> Result<AgentLevels, SpecError> {
                Ok(AgentLevels {
                    $($name: {
                        let r = <crate::effects::$kind as AgentEffect>::LEVELS;
                        let key = concat!("effects.", stringify!($name));
                        level(p, key, &e.$name, (r.lo, r.hi), r.open)?
                    },)*
                })
            }

            /// Each level of one run drawn from `rng` in the order of the list, into the
            /// fields of an [`EffectsSpec`] otherwise default (a drawn 0 of an effect whose
            /// 0 is off leaves it off).
            fn draw(&self, point: &Point<'_>, rng: &mut ChaCha8Rng) -> EffectsSpec {
                let mut spec = EffectsSpec::default();
                $(spec.$name = self.$name.as_ref().map(|n| n.draw(point, rng)).filter(|&x| {
                    !(<crate::effects::$kind as AgentEffect>::LEVELS.zero_is_off && x == 0.0)
                });)*
                spec
            }
        }
    };
}

crate::for_each_effect!(agent_levels);

/// Compiles `[effects]`.
pub fn compile(p: &mut Parser, e: &EffectsSweep) -> Result<EffectsDraw, SpecError> {
    let inf = f64::INFINITY;
    let delay = level(p, "effects.delay", &e.delay, (0.0, MAX_DELAY as f64), false)?;
    check_whole_delay(p, &e.delay, &delay)?;
    let delay_per_edge = text(
        p,
        "effects.delay_per_edge",
        &e.delay_per_edge,
        &["constant", "uniform"],
    )?;
    let p_loss = level(p, "effects.p_loss", &e.p_loss, (0.0, 1.0), false)?;
    let loss_model = text(
        p,
        "effects.loss_model",
        &e.loss_model,
        &["iid", "gilbert_elliott"],
    )?;
    let loss_burst = level(p, "effects.loss_burst", &e.loss_burst, (1.0, inf), false)?;
    check_loss_model(p, e, &loss_model, &loss_burst, &p_loss)?;
    let noise = text(p, "effects.noise", &e.noise, &["gaussian", "uniform"])?;
    let noise_scale = text(
        p,
        "effects.noise_scale",
        &e.noise_scale,
        &["sample", "density"],
    )?;
    let noise_levels = [
        level(
            p,
            "effects.noise_position",
            &e.noise_position,
            (0.0, inf),
            false,
        )?,
        level(
            p,
            "effects.noise_velocity",
            &e.noise_velocity,
            (0.0, inf),
            false,
        )?,
        level(
            p,
            "effects.noise_received",
            &e.noise_received,
            (0.0, inf),
            false,
        )?,
    ];
    // A step of 0 is the quantiser off (the ideal point of a grid).
    let step = level(
        p,
        "effects.quantisation_step",
        &e.quantisation_step,
        (0.0, inf),
        false,
    )?;
    let ratio = level(
        p,
        "effects.quantisation_ratio",
        &e.quantisation_ratio,
        (0.0, 1.0),
        true,
    )?;
    let quantisation = quantiser(p, &e.quantisation, step, ratio)?;
    let agent = AgentLevels::compile(p, e)?;
    let world = text(p, "effects.world", &e.world, &["held", "continuous"])?;
    Ok(EffectsDraw {
        world,
        delay,
        delay_per_edge,
        p_loss,
        loss_model,
        loss_burst,
        noise,
        noise_scale,
        noise_levels,
        quantisation,
        agent,
    })
}

/// The effects of one run: levels drawn from `rng`, in key order; the run's in-loop streams
/// keyed by `seed` and `stream`.
pub fn draw(
    e: &EffectsDraw,
    point: &Point<'_>,
    rng: &mut ChaCha8Rng,
    seed: u64,
    stream: u64,
) -> EffectsSpec {
    let mut d = |n: &Num| n.draw(point, rng);
    let delay = e.delay.as_ref().map(&mut d).map(|x| x.round().max(0.0));
    let per_edge = e.delay_per_edge.draw(point, rng);
    let p_loss = e.p_loss.as_ref().map(|n| n.draw(point, rng));
    let noise_kind = e.noise.draw(point, rng);
    let lv: Vec<Option<f64>> = e
        .noise_levels
        .iter()
        .map(|n| n.as_ref().map(|n| n.draw(point, rng)))
        .collect();
    // A drawn quantisation step of 0 is the effect off.
    let quantisation = e.quantisation.as_ref().and_then(|(kind, lv)| {
        let x = lv.draw(point, rng);
        match kind.draw(point, rng).as_str() {
            "uniform" => (x > 0.0).then_some(QuantSpec::Uniform { step: x }),
            _ => Some(QuantSpec::Logarithmic { ratio: x }),
        }
    });
    // The per-agent effects of the list, in its order.
    let agent = e.agent.draw(point, rng);
    // Drawn last: the levels above are drawn as before the key existed.
    let world = if e.world.draw(point, rng) == "continuous" {
        World::Continuous
    } else {
        World::Held
    };
    // After the world, for the same reason: the loss model and the noise scale.
    let burst = e.loss_burst.as_ref().map(|n| n.draw(point, rng));
    let gilbert_elliott = (e.loss_model.draw(point, rng) == "gilbert_elliott").then(|| {
        let (p, b) = (p_loss.unwrap_or(0.0), burst.unwrap_or(1.0));
        GilbertElliottSpec {
            p_good_bad: p / (1.0 - p) / b,
            p_bad_good: 1.0 / b,
            loss_good: 0.0,
            loss_bad: 1.0,
        }
    });
    let noise_scale = if e.noise_scale.draw(point, rng) == "density" {
        NoiseScale::Density
    } else {
        NoiseScale::Sample
    };
    EffectsSpec {
        world,
        seed,
        stream,
        delay: delay.map(|samples| DelaySpec {
            samples,
            per_edge: if per_edge == "uniform" {
                DelayPerEdge::Uniform
            } else {
                DelayPerEdge::Constant
            },
        }),
        p_loss: if gilbert_elliott.is_some() {
            None
        } else {
            p_loss
        },
        gilbert_elliott,
        noise_scale,
        noise: lv.iter().any(Option::is_some).then(|| NoiseSpec {
            kind: if noise_kind == "uniform" {
                NoiseKind::Uniform
            } else {
                NoiseKind::Gaussian
            },
            position: lv[0].unwrap_or(0.0),
            velocity: lv[1].unwrap_or(0.0),
            received: lv[2].unwrap_or(0.0),
        }),
        quantisation,
        ..agent
    }
}
