//! What the step loop accumulates over a run: one [`Acc<T>`] at the loop's width, whole
//! values of `T` for the accumulators over agents and samples (one SIMD operation each in
//! lanes, the scalar operations of a run alone at width one), per lane for what is an index
//! or a record with branches (`T::Lanes`: the last-index accumulators, the first non-finite
//! sample, the disagreement and Lyapunov records). [`Acc::lane`] is one lane's `Acc<f64>`, as
//! [`super::finish`] reads it.
//!
//! The accumulated quantities are declared once, in the list at the bottom of this file
//! (`accumulators!`): each entry names the accumulator, its [`Kind`] (what it does with what
//! it reads), where the loop feeds it (`state`: each agent of a state sample; `sample`: each
//! state sample, once its agents are seen; `control`: each agent of a control sample, before
//! the plant step) and what it reads there. From the list come the fields of `Acc<T>`, its
//! start, its lane extraction and the updates the loop calls ([`Acc::state`],
//! [`Acc::sample`], [`Acc::control`]).

use super::lyapunov;
use crate::real::{LaneMask, Real};

/// One kind of accumulator: its state over the run at width `T`, what it reads at each
/// update, and one lane of it. Every operation is the `f64` operation lane by lane, so a
/// lane's state is that of its run alone, bit for bit.
pub(crate) trait Kind {
    type State<T: Real>: Copy + std::fmt::Debug;
    /// What an update reads: a value or a lane mask.
    type In<T: Real>;
    /// The state before the first sample: the entry's `(init)` if it gives one.
    fn start<T: Real>(init: Option<f64>) -> Self::State<T>;
    /// Before the updates of one pass (a state or control sample).
    #[inline(always)]
    fn begin<T: Real>(_: &mut Self::State<T>) {}
    fn add<T: Real>(s: &mut Self::State<T>, x: Self::In<T>);
    /// After the updates of the pass of sample `k`.
    #[inline(always)]
    fn end<T: Real>(_: &mut Self::State<T>, _k: usize) {}
    fn lane<T: Real>(s: &Self::State<T>, l: usize) -> Self::State<f64>;
}

/// The largest value read (`f64::max` lane by lane: a NaN is passed over); starts at `init`,
/// by default `-inf`.
pub(crate) struct Max;
/// The smallest value read; starts at `init`, by default `+inf`.
pub(crate) struct Min;
/// The sum of the values read, in the order read; starts at `init`, by default `0`.
pub(crate) struct Sum;
/// How many times the mask read was set (in `f64`: exact below `2^53`).
pub(crate) struct Count;
/// The last sample `k` at which the mask read was set (for some agent: the masks of a pass
/// are or-ed), per lane; `None` if never.
pub(crate) struct Last;

impl Kind for Max {
    type State<T: Real> = T;
    type In<T: Real> = T;
    #[inline(always)]
    fn start<T: Real>(init: Option<f64>) -> T {
        T::splat(init.unwrap_or(f64::NEG_INFINITY))
    }
    #[inline(always)]
    fn add<T: Real>(s: &mut T, x: T) {
        *s = s.max(x);
    }
    #[inline(always)]
    fn lane<T: Real>(s: &T, l: usize) -> f64 {
        s.lane(l)
    }
}

impl Kind for Min {
    type State<T: Real> = T;
    type In<T: Real> = T;
    #[inline(always)]
    fn start<T: Real>(init: Option<f64>) -> T {
        T::splat(init.unwrap_or(f64::INFINITY))
    }
    #[inline(always)]
    fn add<T: Real>(s: &mut T, x: T) {
        *s = s.min(x);
    }
    #[inline(always)]
    fn lane<T: Real>(s: &T, l: usize) -> f64 {
        s.lane(l)
    }
}

impl Kind for Sum {
    type State<T: Real> = T;
    type In<T: Real> = T;
    #[inline(always)]
    fn start<T: Real>(init: Option<f64>) -> T {
        T::splat(init.unwrap_or(0.0))
    }
    #[inline(always)]
    fn add<T: Real>(s: &mut T, x: T) {
        *s = *s + x;
    }
    #[inline(always)]
    fn lane<T: Real>(s: &T, l: usize) -> f64 {
        s.lane(l)
    }
}

impl Kind for Count {
    type State<T: Real> = T;
    type In<T: Real> = T::Mask;
    #[inline(always)]
    fn start<T: Real>(init: Option<f64>) -> T {
        T::splat(init.unwrap_or(0.0))
    }
    #[inline(always)]
    fn add<T: Real>(s: &mut T, m: T::Mask) {
        *s = *s + T::select(m, T::splat(1.0), T::splat(0.0));
    }
    #[inline(always)]
    fn lane<T: Real>(s: &T, l: usize) -> f64 {
        s.lane(l)
    }
}

/// The state of a [`Last`] accumulator.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LastAt<T: Real> {
    /// The or-ed mask of the current (or last) pass.
    pub now: T::Mask,
    /// Per lane, the last sample at which the mask was set.
    pub at: T::Lanes<Option<usize>>,
}

impl LastAt<f64> {
    /// The last sample at which the mask was set (a run alone, or one lane).
    pub fn get(&self) -> Option<usize> {
        self.at[0]
    }
}

impl Kind for Last {
    type State<T: Real> = LastAt<T>;
    type In<T: Real> = T::Mask;
    #[inline(always)]
    fn start<T: Real>(_: Option<f64>) -> LastAt<T> {
        LastAt {
            now: <T::Mask as LaneMask>::splat(false),
            at: T::per_lane(None),
        }
    }
    #[inline(always)]
    fn begin<T: Real>(s: &mut LastAt<T>) {
        s.now = <T::Mask as LaneMask>::splat(false);
    }
    #[inline(always)]
    fn add<T: Real>(s: &mut LastAt<T>, m: T::Mask) {
        s.now = s.now.or(m);
    }
    #[inline(always)]
    fn end<T: Real>(s: &mut LastAt<T>, k: usize) {
        for l in 0..T::WIDTH {
            if s.now.get(l) {
                s.at[l] = Some(k);
            }
        }
    }
    #[inline(always)]
    fn lane<T: Real>(s: &LastAt<T>, l: usize) -> LastAt<f64> {
        LastAt {
            now: s.now.get(l),
            at: [s.at[l]],
        }
    }
}

/// Agent `i` at state sample `k`: what a `state` accumulator reads.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // what an entry may read
pub(crate) struct StateAgent<T> {
    pub k: usize,
    pub i: usize,
    pub x: T,
    pub v: T,
}

/// State sample `k` once its agents are seen: what a `sample` accumulator reads.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // what an entry may read
pub(crate) struct StateSample<T> {
    pub k: usize,
    /// `D_k = max_i x_i - min_i x_i`.
    pub d: T,
    /// The consensus tolerance `eps`.
    pub eps: T,
}

/// Agent `i` at control sample `k`, before the plant step: what a `control` accumulator
/// reads.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // what an entry may read
pub(crate) struct ControlAgent<T> {
    pub k: usize,
    pub i: usize,
    /// The state sample the law read (`x_k`, `v_k`).
    pub x: T,
    pub v: T,
    /// `u_{i,k}` as the law computed it (before any actuator effect).
    pub u: T,
    /// `u_{i,k-1}` (`u_{i,0}` at `k = 0`).
    pub u_prev: T,
    /// The sliding variable `e_i`.
    pub e: T,
    /// The sliding band `delta`.
    pub band: T,
    /// The input bound `u_max`.
    pub u_max: T,
}

/// The state samples at which the disagreement metrics record something, the same for every
/// lane of a run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Marks {
    /// `floor(f K)`, `f = 1/4, 1/2, 3/4`: `D` is recorded there.
    pub quarters: [usize; 3],
    /// `K - floor(K / 10)`: the first of the `floor(K/10) + 1` state samples up to and
    /// including `K` (the last tenth of the horizon) over which the steady-state disagreement
    /// is averaged.
    pub tail_from: usize,
}

/// The [`Marks`] of a run of `steps` samples.
pub(crate) fn disagreement_marks(steps: usize) -> Marks {
    Marks {
        quarters: [steps / 4, steps / 2, 3 * steps / 4],
        tail_from: steps - steps / 10,
    }
}

/// The disagreement metrics of one lane ([`Disagreement::sample`], per lane: a few
/// comparisons per sample, no per-agent work).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Disagreement {
    /// `D` at the last state sample seen.
    pub d_last: f64,
    /// `D_0`.
    pub d0: f64,
    /// `D_0 / 10` and `D_0 / 100`.
    pub d_thresholds: [f64; 2],
    /// Last state sample with `D > D_0 / 10`, resp. `D_0 / 100`.
    pub last_above: [Option<usize>; 2],
    /// `sum_k D_k` over the state samples seen.
    pub d_sum: f64,
    /// `D` at the state samples of [`Marks::quarters`].
    pub d_marks: [Option<f64>; 3],
    /// `sum_k D_k` over the state samples of the tail seen (from [`Marks::tail_from`]).
    pub d_tail_sum: f64,
}

impl Disagreement {
    /// Before the first sample: nothing seen yet.
    pub const NEW: Self = Self {
        d_last: 0.0,
        d0: 0.0,
        d_thresholds: [0.0; 2],
        last_above: [None; 2],
        d_sum: 0.0,
        d_marks: [None; 3],
        d_tail_sum: 0.0,
    };

    /// State sample `k`, whose `D_k` is `d`.
    #[inline(always)]
    pub fn sample(&mut self, k: usize, d: f64, marks: &Marks) {
        self.d_last = d;
        if k == 0 {
            self.d0 = d;
            self.d_thresholds = [d / 10.0, d / 100.0];
        }
        self.d_sum += d;
        for (last, &thr) in self.last_above.iter_mut().zip(&self.d_thresholds) {
            if d > thr {
                *last = Some(k);
            }
        }
        for (slot, &mk) in self.d_marks.iter_mut().zip(&marks.quarters) {
            if k == mk {
                *slot = Some(d);
            }
        }
        if k >= marks.tail_from {
            self.d_tail_sum += d;
        }
    }
}

impl<T: Real> Acc<T> {
    /// `V_k` (`v`, lane by lane) of the first `lanes` lanes after control sample `k`'s pass,
    /// whose `last_out` mask says which lanes had an agent outside the band.
    #[inline(always)]
    pub fn lyapunov(&mut self, v: T, lanes: usize) {
        for l in 0..lanes {
            self.ly[l].sample(v.lane(l), self.last_out.now.get(l));
        }
    }
}

/// Makes `Acc<T>` of the list of accumulators below.
macro_rules! accumulators {
    ($(
        $(#[$doc:meta])*
        $name:ident : $kind:ident $(($init:expr))? at $at:ident = |$q:ident| $e:expr $(=> $column:literal)?;
    )*) => {
        /// The metrics of the entries of the list that name a column (`=> "description"`):
        /// each the lane's accumulator at the end of the run (`Max`, `Min`, `Sum`, `Count`:
        /// an `f64`), a field of [`RunMetrics::measured`](super::RunMetrics) and a column of
        /// results files after the columns written out in `store/row.rs`.
        #[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
        pub struct Measured {
            $($( #[doc = $column] pub $name: f64, )?)*
        }

        impl Measured {
            /// `(name, description)` of each metric, in the order of the list.
            pub const COLUMNS: &'static [(&'static str, &'static str)] =
                &[$($( (stringify!($name), $column), )?)*];

            /// The metrics' values, in the order of [`Measured::COLUMNS`]. (`let _ = $column`
            /// here and in `measured` only makes the inner repetition run over the entries
            /// that name a column.)
            pub fn values(&self) -> Vec<f64> {
                vec![$($( { let _ = $column; self.$name }, )?)*]
            }
        }

        impl Acc<f64> {
            /// The metrics of the entries that name a column.
            pub fn measured(&self) -> Measured {
                Measured {
                    $($( $name: { let _ = $column; self.$name }, )?)*
                }
            }
        }

        /// What the step loop accumulates over a run, at its width (see the module).
        #[derive(Debug, Clone, Copy)]
        pub(crate) struct Acc<T: Real> {
            /// State samples simulated (`K`, or fewer when the run stopped).
            pub steps_done: usize,
            /// First state sample that was not finite.
            pub nonfinite_at: T::Lanes<Option<usize>>,
            /// The disagreement metrics.
            pub dis: T::Lanes<Disagreement>,
            /// `V` of Theorem 1's proof (when tracked).
            pub ly: T::Lanes<lyapunov::Tracker>,
            $( $(#[$doc])* pub $name: <$kind as Kind>::State<T>, )*
        }

        impl<T: Real> Acc<T> {
            /// Before the first sample: nothing seen yet.
            #[inline(always)]
            pub fn new() -> Self {
                Self {
                    steps_done: 0,
                    nonfinite_at: T::per_lane(None),
                    dis: T::per_lane(Disagreement::NEW),
                    ly: T::per_lane(lyapunov::Tracker::default()),
                    $( $name: <$kind as Kind>::start::<T>(None $(.or(Some($init)))?), )*
                }
            }

            /// Lane `l`'s accumulators: those of its run alone.
            #[inline(always)]
            pub fn lane(&self, l: usize) -> Acc<f64> {
                Acc {
                    steps_done: self.steps_done,
                    nonfinite_at: [self.nonfinite_at[l]],
                    dis: [self.dis[l]],
                    ly: [self.ly[l]],
                    $( $name: <$kind as Kind>::lane::<T>(&self.$name, l), )*
                }
            }

            /// Before the agents of a state sample.
            #[inline(always)]
            pub fn begin_state(&mut self) {
                $( accumulators!(@at state $at { <$kind as Kind>::begin::<T>(&mut self.$name) }); )*
            }

            /// Agent `a.i` of state sample `a.k`.
            #[inline(always)]
            pub fn state(&mut self, a: StateAgent<T>) {
                $( accumulators!(@at state $at {
                    let $q = a;
                    <$kind as Kind>::add::<T>(&mut self.$name, $e)
                }); )*
            }

            /// State sample `s.k`, once its agents are seen.
            #[inline(always)]
            pub fn sample(&mut self, s: StateSample<T>) {
                $( accumulators!(@at state $at { <$kind as Kind>::end::<T>(&mut self.$name, s.k) }); )*
                $( accumulators!(@at sample $at {
                    <$kind as Kind>::begin::<T>(&mut self.$name);
                    let $q = s;
                    <$kind as Kind>::add::<T>(&mut self.$name, $e);
                    <$kind as Kind>::end::<T>(&mut self.$name, s.k)
                }); )*
            }

            /// Before the agents of a control sample.
            #[inline(always)]
            pub fn begin_control(&mut self) {
                $( accumulators!(@at control $at { <$kind as Kind>::begin::<T>(&mut self.$name) }); )*
            }

            /// Agent `a.i` of control sample `a.k`.
            #[inline(always)]
            pub fn control(&mut self, a: ControlAgent<T>) {
                $( accumulators!(@at control $at {
                    let $q = a;
                    <$kind as Kind>::add::<T>(&mut self.$name, $e)
                }); )*
            }

            /// After the agents of control sample `k`.
            #[inline(always)]
            pub fn end_control(&mut self, k: usize) {
                $( accumulators!(@at control $at { <$kind as Kind>::end::<T>(&mut self.$name, k) }); )*
            }
        }
    };
    (@at state state $b:block) => { $b };
    (@at sample sample $b:block) => { $b };
    (@at control control $b:block) => { $b };
    (@at $want:ident $at:ident $b:block) => { accumulators!(@known $at) };
    (@known state) => {};
    (@known sample) => {};
    (@known control) => {};
}

// The accumulators of the step loop, one entry each (ARCHITECTURE.md, "A new metric"):
// `name: Kind(init) at where = |q| what;` with `Kind` one of `Max`, `Min`, `Sum`, `Count`,
// `Last` (the `(init)` is optional), `where` one of `state` (`q` is a `StateAgent`), `sample`
// (a `StateSample`) or `control` (a `ControlAgent`), and `what` a value of `T`, or a mask
// (`T::Mask`) for `Count` and `Last`.
accumulators! {
    /// The smallest sampled velocity.
    v_lo: Min(f64::INFINITY) at state = |a| a.v;
    /// The largest sampled velocity.
    v_hi: Max(f64::NEG_INFINITY) at state = |a| a.v;
    /// Last state sample with `D > eps`.
    last_bad: Last at sample = |s| s.d.gt(s.eps);
    /// `max |u|` over agents and control samples.
    u_peak: Max(0.0) at control = |a| a.u.abs();
    /// `sum |u_{i,k} - u_{i,k-1}|`, the total variation of `u`.
    tv: Sum at control = |a| (a.u - a.u_prev).abs();
    /// Sign changes of `u`: `u_{i,k} u_{i,k-1} < 0`.
    switches: Count at control = |a| (a.u * a.u_prev).lt(T::splat(0.0));
    /// `sum u^2`.
    energy: Sum at control = |a| a.u * a.u;
    /// Last control sample with some `|e_i| > delta` (its pass's mask is the Lyapunov
    /// tracker's `out`).
    last_out: Last at control = |a| a.e.abs().gt(a.band);
}
