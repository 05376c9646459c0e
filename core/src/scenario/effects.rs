//! `effects` of a scenario → the checked [`Effects`] the step loop reads: levels in range,
//! the delays of the edges drawn (`per_edge = "uniform"`) from word 0 of the run's effect
//! stream. Every error names the key path.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{DelayPerEdge, EffectsSpec, NoiseScale, QuantSpec};
use crate::effects::AgentEffects;
use crate::error::FieldError;
use crate::graph::Digraph;
use crate::problem::Effects;
use crate::spec::MAX_DELAY;

fn level(field: &str, x: f64) -> Result<f64, FieldError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(FieldError::new(
            field,
            format!("must be finite and >= 0, got {x}"),
        ))
    }
}

fn positive(field: &str, x: f64) -> Result<f64, FieldError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(FieldError::new(
            field,
            format!("must be finite and > 0, got {x}"),
        ))
    }
}

/// The effect stream of a run, positioned at `word`.
pub fn effect_stream(seed: u64, stream: u64, word: u128) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng.set_word_pos(word);
    rng
}

/// The delay of each of the `m` edges, in samples: the same for all, or drawn uniformly per
/// edge from the run's effect stream.
fn edge_delays(e: &EffectsSpec, m: usize) -> Result<Vec<u32>, FieldError> {
    Ok(match &e.delay {
        None => vec![0; m],
        Some(d) => {
            let s = d.samples;
            if !(s.is_finite() && s >= 0.0 && s.fract() == 0.0) {
                return Err(FieldError::new(
                    "effects.delay.samples",
                    format!("must be a whole number of samples >= 0, got {s}"),
                ));
            }
            if s > MAX_DELAY as f64 {
                return Err(FieldError::new(
                    "effects.delay.samples",
                    format!(
                        "{s} samples is more than the limit of {MAX_DELAY} (each agent keeps its last delay + 1 messages)"
                    ),
                ));
            }
            let s = s as u32;
            match d.per_edge {
                DelayPerEdge::Constant => vec![s; m],
                DelayPerEdge::Uniform => {
                    let mut rng = effect_stream(e.seed, e.stream, 0);
                    (0..m).map(|_| rng.random_range(0..=s)).collect()
                }
            }
        }
    })
}

/// The Gilbert–Elliott channel, checked: a loss model of its own (not beside `p_loss`), its
/// bad spells ending, every probability in [0, 1].
fn gilbert_elliott(
    e: &EffectsSpec,
    p_loss: f64,
) -> Result<Option<crate::spec::GilbertElliottSpec>, FieldError> {
    Ok(match e.gilbert_elliott {
        None => None,
        Some(g) => {
            if p_loss > 0.0 {
                return Err(FieldError::new(
                    "effects.gilbert_elliott",
                    format!(
                        "is a loss model of its own: give it or p_loss (here {p_loss}), not both"
                    ),
                ));
            }
            let x = g.p_bad_good;
            if !(x > 0.0 && x <= 1.0) {
                return Err(FieldError::new(
                    "effects.gilbert_elliott.p_bad_good",
                    format!("must be a probability in (0, 1] (a bad spell must end), got {x}"),
                ));
            }
            for (field, x) in [
                ("effects.gilbert_elliott.p_good_bad", g.p_good_bad),
                ("effects.gilbert_elliott.loss_good", g.loss_good),
                ("effects.gilbert_elliott.loss_bad", g.loss_bad),
            ] {
                if !(0.0..=1.0).contains(&x) {
                    return Err(FieldError::new(
                        field,
                        format!("must be a probability in [0, 1], got {x}"),
                    ));
                }
            }
            Some(g)
        }
    })
}

/// Checks `e` for a run on `g` with sampling period `h`.
pub fn compile(e: &EffectsSpec, g: &Digraph, h: f64) -> Result<Effects, FieldError> {
    let m = g.cols32().len();
    let delays = edge_delays(e, m)?;
    let p_loss = match e.p_loss {
        None => 0.0,
        Some(p) if (0.0..=1.0).contains(&p) => p,
        Some(p) => {
            return Err(FieldError::new(
                "effects.p_loss",
                format!("must be a probability in [0, 1], got {p}"),
            ));
        }
    };
    let burst = gilbert_elliott(e, p_loss)?;
    // A density's level per sample is `level / sqrt(h)`.
    let per_sample = match e.noise_scale {
        NoiseScale::Sample => 1.0,
        NoiseScale::Density => 1.0 / h.sqrt(),
    };
    let noise = match &e.noise {
        None => None,
        Some(n) => Some((
            n.kind,
            [
                level("effects.noise.position", n.position)? * per_sample,
                level("effects.noise.velocity", n.velocity)? * per_sample,
                level("effects.noise.received", n.received)? * per_sample,
            ],
        )),
    };
    let quantiser = match e.quantisation {
        None => None,
        Some(QuantSpec::Uniform { step }) => Some(QuantSpec::Uniform {
            step: positive("effects.quantisation.step", step)?,
        }),
        Some(QuantSpec::Logarithmic { ratio }) => {
            if !(ratio > 0.0 && ratio < 1.0) {
                return Err(FieldError::new(
                    "effects.quantisation.ratio",
                    format!("must be in (0, 1), got {ratio}"),
                ));
            }
            Some(QuantSpec::Logarithmic { ratio })
        }
    };
    // The per-agent effects of the list, each checked by its file.
    let agent = AgentEffects::compile(e, h)?;
    Ok(Effects {
        spec: e.clone(),
        delays,
        p_loss,
        burst,
        noise,
        quantiser,
        agent,
    })
}
