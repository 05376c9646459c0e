//! Random and fixed graph families for the Monte-Carlo study, each built to satisfy (or to
//! break) the graph hypothesis of a result of the paper by construction:
//!
//! | family | property | paper |
//! |---|---|---|
//! | [`strongly_connected`] | strongly connected | Assumption 2 (Theorems 1-3, Corollary 1) |
//! | [`spanning_tree`], [`layered`] with one source | spanning tree, not strongly connected | Theorem 4 only |
//! | [`no_spanning_tree`], [`layered`] with several sources | >= 2 source components | no result applies |
//! | [`erdos_renyi`] | none imposed | - |
//!
//! plus deterministic shapes ([`directed_ring`], [`bidirectional_ring`], [`directed_path`],
//! [`in_star`], [`out_star`], [`complete`]) and [`paper7`], the 7-agent digraph chosen to
//! reproduce the paper's simulation (its Fig. 1 is empty in the source).
//!
//! Randomness only comes from the generator passed in (use a named algorithm such as
//! `rand_chacha::ChaCha8Rng`), so a seed fixes the graph. Edges are produced in a fixed
//! order and weights drawn after the structure, edge by edge in that order.
//!
//! Cost: `O(n + edges)` expected for every random family with [`Extra::Count`] (distinct
//! pairs are found by rejection sampling against a hash set of the pairs already present), and
//! `O(n + p n^2)` with [`Extra::Probability`] (geometric skips over the `n (n - 1)` ordered
//! pairs, so absent pairs are never visited one by one).

use super::Digraph;
use crate::error::FieldError;
use rand::seq::SliceRandom;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Geometric};
use std::collections::HashSet;
use std::fmt;

/// Which generator an error (or a Monte-Carlo row) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    StronglyConnected,
    SpanningTree,
    NoSpanningTree,
    Layered,
    ErdosRenyi,
    DirectedRing,
    BidirectionalRing,
    DirectedPath,
    InStar,
    OutStar,
    Complete,
    Paper7,
    Circulant,
    Reweighted,
}

impl Family {
    /// The snake_case name used in messages and output columns.
    pub fn name(self) -> &'static str {
        match self {
            Family::StronglyConnected => "strongly_connected",
            Family::SpanningTree => "spanning_tree",
            Family::NoSpanningTree => "no_spanning_tree",
            Family::Layered => "layered",
            Family::ErdosRenyi => "erdos_renyi",
            Family::DirectedRing => "directed_ring",
            Family::BidirectionalRing => "bidirectional_ring",
            Family::DirectedPath => "directed_path",
            Family::InStar => "in_star",
            Family::OutStar => "out_star",
            Family::Complete => "complete",
            Family::Paper7 => "paper7",
            Family::Circulant => "circulant",
            Family::Reweighted => "reweighted",
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Parameters no graph of the family can satisfy.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FamilyError {
    #[error("{family}: n = {n} is too small, the family needs at least {min} agents")]
    TooFewAgents {
        family: Family,
        n: usize,
        min: usize,
    },
    #[error("{family}: edge probability {p} must lie in [0, 1]")]
    Probability { family: Family, p: f64 },
    #[error(
        "{family}: {requested} extra edges requested but only {free} admissible pairs are free"
    )]
    TooManyEdges {
        family: Family,
        requested: usize,
        free: usize,
    },
    #[error(
        "{family}: {sources} source components are impossible with n = {n} (need 2 <= sources <= n)"
    )]
    Sources {
        family: Family,
        n: usize,
        sources: usize,
    },
    #[error(
        "{family}: a root component of {root_size} agents is impossible with n = {n} (need 1 <= root_size < n)"
    )]
    RootSize {
        family: Family,
        n: usize,
        root_size: usize,
    },
    #[error(
        "{family}: layers need at least one source, every source size >= 1, sizes summing to at most n = {n} \
         and block >= 1; got sources {sources:?}, block {block}"
    )]
    Layers {
        family: Family,
        n: usize,
        sources: Vec<usize>,
        block: usize,
    },
    #[error("{family}: weight {field} = {value} must be finite and > 0")]
    Weight {
        family: Family,
        field: &'static str,
        value: f64,
    },
    #[error("{family}: uniform weights need lo <= hi, got lo = {lo}, hi = {hi}")]
    WeightRange { family: Family, lo: f64, hi: f64 },
    /// The generated edge list was rejected by [`Digraph::from_edges`] (a bug, not bad input).
    #[error("{family}: {source}")]
    Graph {
        family: Family,
        #[source]
        source: FieldError,
    },
}

/// Edges added on top of a family's skeleton, among the pairs the family admits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Extra {
    /// Every admissible ordered pair not in the skeleton independently with probability `p`.
    Probability(f64),
    /// Exactly this many distinct admissible pairs not in the skeleton, uniformly at random.
    Count(usize),
}

impl Extra {
    /// No extra edge.
    pub const NONE: Extra = Extra::Count(0);
}

/// How the weights `a_ij > 0` are drawn. The k conditions of (parameter) and (parameter_new)
/// bound `k_i d_i`, so the in-degree scale matters; [`Weights::MaxInDegree`] fixes it.
#[derive(Debug, Clone, PartialEq)]
pub enum Weights {
    /// Every `a_ij = w`.
    Constant(f64),
    /// Every `a_ij` uniform on `[lo, hi]`, `0 < lo <= hi`.
    Uniform { lo: f64, hi: f64 },
    /// Draw with `base`, then multiply every weight by one factor so that `max_i d_i = target`
    /// (via [`Digraph::scaled`]). A graph without edges is returned unscaled.
    MaxInDegree { target: f64, base: Box<Weights> },
}

impl Weights {
    /// Unit weights, `a_ij = 1`.
    pub const UNIT: Weights = Weights::Constant(1.0);

    /// [`Weights::MaxInDegree`] without spelling the box.
    pub fn max_in_degree(target: f64, base: Weights) -> Self {
        Weights::MaxInDegree {
            target,
            base: Box::new(base),
        }
    }

    fn check(&self, family: Family) -> Result<(), FamilyError> {
        let positive = |field, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(FamilyError::Weight {
                    family,
                    field,
                    value,
                })
            }
        };
        match self {
            Weights::Constant(w) => positive("constant", *w),
            Weights::Uniform { lo, hi } => {
                positive("uniform.lo", *lo)?;
                positive("uniform.hi", *hi)?;
                if lo > hi {
                    Err(FamilyError::WeightRange {
                        family,
                        lo: *lo,
                        hi: *hi,
                    })
                } else {
                    Ok(())
                }
            }
            Weights::MaxInDegree { target, base } => {
                positive("max_in_degree.target", *target)?;
                base.check(family)
            }
        }
    }

    /// Draws one weight per edge `(j, i)` (in order) of a graph on `n` agents.
    fn draw<R: Rng + ?Sized>(&self, n: usize, edges: &[(usize, usize)], rng: &mut R) -> Vec<f64> {
        match self {
            Weights::Constant(w) => vec![*w; edges.len()],
            Weights::Uniform { lo, hi } => {
                edges.iter().map(|_| rng.random_range(*lo..=*hi)).collect()
            }
            Weights::MaxInDegree { target, base } => {
                let mut w = base.draw(n, edges, rng);
                let mut d = vec![0.0; n];
                for (&(_, i), &a) in edges.iter().zip(&w) {
                    d[i] += a;
                }
                let max = d.iter().copied().fold(0.0, f64::max);
                if max > 0.0 {
                    let factor = target / max;
                    w.iter_mut().for_each(|a| *a *= factor);
                }
                w
            }
        }
    }
}

fn build<R: Rng + ?Sized>(
    family: Family,
    n: usize,
    edges: &[(usize, usize)],
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let w = weights.draw(n, edges, rng);
    let list: Vec<(usize, usize, f64)> =
        edges.iter().zip(w).map(|(&(j, i), a)| (j, i, a)).collect();
    Digraph::from_edges(n, &list, family.name())
        .map_err(|source| FamilyError::Graph { family, source })
}

fn check_probability(family: Family, p: f64) -> Result<(), FamilyError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(FamilyError::Probability { family, p })
    }
}

fn check_n(family: Family, n: usize, min: usize) -> Result<(), FamilyError> {
    if n >= min {
        Ok(())
    } else {
        Err(FamilyError::TooFewAgents { family, n, min })
    }
}

/// The block structure every random family is an instance of, in "rank" space: ranks are
/// positions in a random permutation of the agents, and the blocks are consecutive rank
/// ranges. Blocks `0..sources` are source blocks, the rest downstream blocks.
///
/// Skeleton: a cycle through each block of two or more ranks (in rank order, so a random
/// cycle of its agents), and for every downstream rank an edge from a parent drawn uniformly
/// among the ranks of all earlier blocks.
///
/// Admissible extra pairs `a -> b` (rank `b` hears rank `a`): both in the same block, or `a` in
/// an earlier block than `b` and `b` downstream. Why this keeps the promised structure:
/// - no admissible edge enters a source block from outside it, so each source block stays a
///   source, and its cycle keeps it strongly connected;
/// - edges between different blocks only go from earlier to later blocks, so no cycle crosses
///   blocks: the strongly connected components are exactly the blocks (each has a cycle or is a
///   single rank);
/// - every downstream rank has its parent in an earlier block, so by induction on the block
///   index each downstream block is reached from some source block and is not itself a source.
///
/// Hence: exactly `sources` source components, and with one source, a spanning tree rooted in
/// block 0 which is not strongly connected as long as a downstream block exists.
struct Plan {
    n: usize,
    /// `perm[rank]` is the agent at that rank.
    perm: Vec<usize>,
    /// `block_of[rank]`.
    block_of: Vec<usize>,
    /// Start rank of each block, and `n` at the end.
    block_start: Vec<usize>,
    sources: usize,
}

impl Plan {
    fn new<R: Rng + ?Sized>(n: usize, sources: &[usize], block: usize, rng: &mut R) -> Self {
        let mut perm: Vec<usize> = (0..n).collect();
        perm.shuffle(rng);
        let mut block_start = vec![0];
        for &s in sources {
            block_start.push(block_start.last().unwrap() + s);
        }
        while *block_start.last().unwrap() < n {
            block_start.push((block_start.last().unwrap() + block).min(n));
        }
        let mut block_of = vec![0; n];
        for b in 0..block_start.len() - 1 {
            block_of[block_start[b]..block_start[b + 1]].fill(b);
        }
        Plan {
            n,
            perm,
            block_of,
            block_start,
            sources: sources.len(),
        }
    }

    fn allowed(&self, a: usize, b: usize) -> bool {
        let (ba, bb) = (self.block_of[a], self.block_of[b]);
        a != b && (ba == bb || (ba < bb && bb >= self.sources))
    }

    fn allowed_count(&self) -> usize {
        let mut count = 0;
        for b in 0..self.block_start.len() - 1 {
            let s = self.block_start[b + 1] - self.block_start[b];
            count += s * (s - 1);
            if b >= self.sources {
                count += s * self.block_start[b];
            }
        }
        count
    }

    fn skeleton<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<(usize, usize)> {
        let mut edges = Vec::with_capacity(2 * self.n);
        for b in 0..self.block_start.len() - 1 {
            let (start, end) = (self.block_start[b], self.block_start[b + 1]);
            if end - start >= 2 {
                for a in start..end {
                    edges.push((a, if a + 1 == end { start } else { a + 1 }));
                }
            }
            if b >= self.sources {
                for r in start..end {
                    edges.push((rng.random_range(0..start), r));
                }
            }
        }
        edges
    }

    /// Skeleton plus extras, mapped from ranks to agents.
    fn edges<R: Rng + ?Sized>(
        &self,
        family: Family,
        extra: Extra,
        rng: &mut R,
    ) -> Result<Vec<(usize, usize)>, FamilyError> {
        let mut edges = self.skeleton(rng);
        let allowed_count = self.allowed_count();
        add_extra(
            family,
            self.n,
            &mut edges,
            |a, b| self.allowed(a, b),
            allowed_count,
            extra,
            rng,
        )?;
        Ok(edges
            .into_iter()
            .map(|(a, b)| (self.perm[a], self.perm[b]))
            .collect())
    }
}

/// Decodes index `k` of the `n (n - 1)` ordered pairs `(a, b)`, `a != b`, row by row.
fn pair(n: usize, k: u64) -> (usize, usize) {
    let m = (n - 1) as u64;
    let a = (k / m) as usize;
    let r = (k % m) as usize;
    (a, r + usize::from(r >= a))
}

/// Appends extra edges among the admissible pairs (`allowed`, `allowed_count` of them, which
/// include every pair already in `edges`).
fn add_extra<R: Rng + ?Sized>(
    family: Family,
    n: usize,
    edges: &mut Vec<(usize, usize)>,
    allowed: impl Fn(usize, usize) -> bool,
    allowed_count: usize,
    extra: Extra,
    rng: &mut R,
) -> Result<(), FamilyError> {
    let key = |a: usize, b: usize| (a as u64) * (n as u64) + b as u64;
    let total = n as u64 * (n as u64).saturating_sub(1);
    match extra {
        Extra::Probability(p) => {
            check_probability(family, p)?;
            if p == 0.0 || total == 0 {
                return Ok(());
            }
            let existing: HashSet<u64> = edges.iter().map(|&(a, b)| key(a, b)).collect();
            let geo = Geometric::new(p).map_err(|_| FamilyError::Probability { family, p })?;
            // Skip over the failures of the Bernoulli(p) trials of all pairs in index order.
            let mut k = geo.sample(rng);
            while k < total {
                let (a, b) = pair(n, k);
                if allowed(a, b) && !existing.contains(&key(a, b)) {
                    edges.push((a, b));
                }
                k = k.saturating_add(1).saturating_add(geo.sample(rng));
            }
        }
        Extra::Count(c) => {
            let free = allowed_count - edges.len();
            if c > free {
                return Err(FamilyError::TooManyEdges {
                    family,
                    requested: c,
                    free,
                });
            }
            if c == 0 {
                return Ok(());
            }
            let mut existing: HashSet<u64> = edges.iter().map(|&(a, b)| key(a, b)).collect();
            existing.reserve(c);
            if 2 * c <= free && 4 * free as u64 >= total {
                // Rejection sampling: each draw succeeds with probability >= 1/8, and the
                // accepted pairs are a uniform c-subset of the free admissible pairs.
                let mut added = 0;
                while added < c {
                    let (a, b) = pair(n, rng.random_range(0..total));
                    if allowed(a, b) && existing.insert(key(a, b)) {
                        edges.push((a, b));
                        added += 1;
                    }
                }
            } else {
                // Dense request (or few admissible pairs): list the free pairs and take a
                // uniform c-subset by a partial Fisher-Yates shuffle.
                let mut pool: Vec<(usize, usize)> = (0..total)
                    .map(|k| pair(n, k))
                    .filter(|&(a, b)| allowed(a, b) && !existing.contains(&key(a, b)))
                    .collect();
                for t in 0..c {
                    let s = rng.random_range(t..pool.len());
                    pool.swap(t, s);
                }
                edges.extend_from_slice(&pool[..c]);
            }
        }
    }
    Ok(())
}

/// A strongly connected digraph (Assumption 2, hypothesis of Theorems 1-3 and Corollary 1):
/// a directed cycle through a random permutation of the agents (a Hamiltonian cycle), plus
/// `extra` edges among all other ordered pairs. `n >= 1` (one agent: no edge).
///
/// ```
/// use consensus_mc_core::graph::families::{strongly_connected, Extra, Weights};
/// use consensus_mc_core::graph::structure::connectivity;
/// use rand::SeedableRng;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
/// let g = strongly_connected(20, Extra::Count(15), &Weights::UNIT, &mut rng).unwrap();
/// assert_eq!(g.edge_count(), 35);
/// assert!(connectivity(&g).strongly_connected);
/// ```
pub fn strongly_connected<R: Rng + ?Sized>(
    n: usize,
    extra: Extra,
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let family = Family::StronglyConnected;
    check_n(family, n, 1)?;
    weights.check(family)?;
    let edges = Plan::new(n, &[n], 1, rng).edges(family, extra, rng)?;
    build(family, n, &edges, weights, rng)
}

/// A digraph with a spanning tree that is not strongly connected (Theorem 4 applies, Theorems
/// 1-3 do not): a root component of `root_size` agents (one agent, or a random cycle through
/// them), every other agent hearing a parent drawn among the agents before it in a random
/// order (a random spanning arborescence from the root), plus `extra` edges that only go
/// forward in that order or stay inside the root component (see [`layered`]: this is
/// `layered` with `sources = [root_size]`, `block = 1`). So the root component is the only
/// source component, every other agent is its own component, and nobody outside the root
/// reaches it. `n >= 2`, `1 <= root_size < n`.
pub fn spanning_tree<R: Rng + ?Sized>(
    n: usize,
    root_size: usize,
    extra: Extra,
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let family = Family::SpanningTree;
    check_n(family, n, 2)?;
    if root_size == 0 || root_size >= n {
        return Err(FamilyError::RootSize {
            family,
            n,
            root_size,
        });
    }
    weights.check(family)?;
    let edges = Plan::new(n, &[root_size], 1, rng).edges(family, extra, rng)?;
    build(family, n, &edges, weights, rng)
}

/// A digraph with exactly `sources >= 2` source components, so no spanning tree (no result of
/// the paper applies; consensus generally fails since sources never hear each other): the
/// `sources` first agents of a random order hear nobody, every other agent hears a parent drawn
/// among the agents before it, plus `extra` edges going forward in that order into non-source
/// agents (`layered` with `sources` ones and `block = 1`). `2 <= sources <= n`.
pub fn no_spanning_tree<R: Rng + ?Sized>(
    n: usize,
    sources: usize,
    extra: Extra,
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let family = Family::NoSpanningTree;
    check_n(family, n, 2)?;
    if sources < 2 || sources > n {
        return Err(FamilyError::Sources { family, n, sources });
    }
    weights.check(family)?;
    let edges = Plan::new(n, &vec![1; sources], 1, rng).edges(family, extra, rng)?;
    build(family, n, &edges, weights, rng)
}

/// Block sizes for [`layered`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layers {
    /// Size of each source component (each of two or more agents gets a random cycle).
    pub sources: Vec<usize>,
    /// Size of the downstream strongly connected components (the last may be smaller).
    pub block: usize,
}

/// The general condensation-chain family behind [`strongly_connected`], [`spanning_tree`] and
/// [`no_spanning_tree`]: source components of the given sizes, then the remaining agents cut
/// into downstream components of `block` agents, each component of two or more agents held
/// together by a random cycle, every downstream agent hearing a random agent of an earlier
/// component, and `extra` edges inside components or from earlier into downstream ones. The
/// strongly connected components are exactly these blocks and the sources exactly the source
/// blocks, so with one source this is Theorem 4's eq. (Perron) with non-trivial diagonal blocks
/// `L_ll` of size `block`.
pub fn layered<R: Rng + ?Sized>(
    n: usize,
    layers: &Layers,
    extra: Extra,
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let family = Family::Layered;
    check_n(family, n, 1)?;
    let total: usize = layers.sources.iter().sum();
    if layers.sources.is_empty() || layers.sources.contains(&0) || total > n || layers.block == 0 {
        return Err(FamilyError::Layers {
            family,
            n,
            sources: layers.sources.clone(),
            block: layers.block,
        });
    }
    weights.check(family)?;
    let edges = Plan::new(n, &layers.sources, layers.block, rng).edges(family, extra, rng)?;
    build(family, n, &edges, weights, rng)
}

/// Directed Erdős-Rényi `G(n, p)`: every ordered pair `(j, i)`, `j != i`, is an edge
/// independently with probability `p`. No property imposed (record it with
/// [`super::facts::facts`]). `n >= 1`, `0 <= p <= 1`.
pub fn erdos_renyi<R: Rng + ?Sized>(
    n: usize,
    p: f64,
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let family = Family::ErdosRenyi;
    check_n(family, n, 1)?;
    check_probability(family, p)?;
    weights.check(family)?;
    let mut edges = Vec::new();
    add_extra(
        family,
        n,
        &mut edges,
        |_, _| true,
        n * (n - 1),
        Extra::Probability(p),
        rng,
    )?;
    build(family, n, &edges, weights, rng)
}

/// New weights drawn with `weights` on the edges of `g` (in [`Digraph::edges`] order), e.g. to
/// give a fixed shape random weights.
pub fn reweighted<R: Rng + ?Sized>(
    g: &Digraph,
    weights: &Weights,
    rng: &mut R,
) -> Result<Digraph, FamilyError> {
    let family = Family::Reweighted;
    weights.check(family)?;
    let edges: Vec<(usize, usize)> = g.edges().into_iter().map(|(j, i, _)| (j, i)).collect();
    build(family, g.n(), &edges, weights, rng)
}

/// `g` with every weight multiplied by one factor so that `max_i d_i = target` (the scale the
/// k conditions of (parameter) and (parameter_new) depend on). A graph without edges is
/// returned unchanged.
pub fn scale_to_max_in_degree(g: &Digraph, target: f64) -> Result<Digraph, FamilyError> {
    Weights::max_in_degree(target, Weights::UNIT).check(Family::Reweighted)?;
    let max = g.in_degrees().iter().copied().fold(0.0, f64::max);
    Ok(if max > 0.0 {
        g.scaled(target / max)
    } else {
        g.clone()
    })
}

fn fixed(
    family: Family,
    n: usize,
    min: usize,
    w: f64,
    edges: impl Iterator<Item = (usize, usize)>,
) -> Result<Digraph, FamilyError> {
    check_n(family, n, min)?;
    let weights = Weights::Constant(w);
    weights.check(family)?;
    let list: Vec<(usize, usize, f64)> = edges.map(|(j, i)| (j, i, w)).collect();
    Digraph::from_edges(n, &list, family.name())
        .map_err(|source| FamilyError::Graph { family, source })
}

/// Circulant digraph: agent `i` hears `(i + o) mod n` for every offset `o`, in the order
/// given (self loops and repeats skipped), weight `w`. With offsets `[-1, 3]` and `w = 0.1`
/// this is the peers' graph (`../shared/peers/scenario.py`), summation order included.
pub fn circulant(n: usize, offsets: &[i64], w: f64) -> Result<Digraph, FamilyError> {
    let mut edges = Vec::with_capacity(n * offsets.len());
    for i in 0..n {
        let mut seen: Vec<usize> = Vec::with_capacity(offsets.len());
        for &o in offsets {
            let j = (i as i64 + o).rem_euclid(n as i64) as usize;
            if j != i && !seen.contains(&j) {
                seen.push(j);
                edges.push((j, i));
            }
        }
    }
    fixed(Family::Circulant, n, 1, w, edges.into_iter())
}

/// Directed ring: agent `i` hears `i - 1 (mod n)`, `d_i = w`. Strongly connected; its Laplacian
/// eigenvalues are `w (1 - exp(2 pi i k / n))`. `n >= 2`.
pub fn directed_ring(n: usize, w: f64) -> Result<Digraph, FamilyError> {
    fixed(
        Family::DirectedRing,
        n,
        2,
        w,
        (0..n).map(|i| ((i + n - 1) % n, i)),
    )
}

/// Bidirectional ring: agent `i` hears `i - 1` and `i + 1 (mod n)`, `d_i = 2 w`. `n >= 3`.
pub fn bidirectional_ring(n: usize, w: f64) -> Result<Digraph, FamilyError> {
    fixed(
        Family::BidirectionalRing,
        n,
        3,
        w,
        (0..n).flat_map(|i| [((i + n - 1) % n, i), ((i + 1) % n, i)]),
    )
}

/// Directed path: agent `i >= 1` hears `i - 1`; agent 0 is the root of the only spanning tree
/// (Theorem 4 applies, Assumption 2 does not). `d_0 = 0`, `d_i = w`. `n >= 2`.
pub fn directed_path(n: usize, w: f64) -> Result<Digraph, FamilyError> {
    fixed(Family::DirectedPath, n, 2, w, (1..n).map(|i| (i - 1, i)))
}

/// In-star: the centre 0 hears every leaf, leaves hear nobody (`d_0 = (n - 1) w`): for
/// `n >= 3` the leaves are `n - 1` source components, so there is no spanning tree. `n >= 2`.
pub fn in_star(n: usize, w: f64) -> Result<Digraph, FamilyError> {
    fixed(Family::InStar, n, 2, w, (1..n).map(|leaf| (leaf, 0)))
}

/// Out-star: every leaf hears the centre 0 (`d_leaf = w`, `d_0 = 0`): a spanning tree rooted
/// at 0, Theorem 4's simplest case. `n >= 2`.
pub fn out_star(n: usize, w: f64) -> Result<Digraph, FamilyError> {
    fixed(Family::OutStar, n, 2, w, (1..n).map(|leaf| (0, leaf)))
}

/// Complete digraph: everyone hears everyone, `d_i = (n - 1) w`. `n >= 2`.
pub fn complete(n: usize, w: f64) -> Result<Digraph, FamilyError> {
    fixed(
        Family::Complete,
        n,
        2,
        w,
        (0..n).flat_map(move |i| (0..n).filter(move |&j| j != i).map(move |j| (j, i))),
    )
}

/// The 7-agent strongly connected digraph used to reproduce the paper's simulation (Fig. 1 of
/// the paper is empty in the source, so this is a choice): agent 0 hears 6; 1 hears 0 and 4;
/// 2 hears 1; 3 hears 2 and 0; 4 hears 3; 5 hears 4 and 2; 6 hears 5. It contains the cycle
/// `0 -> 1 -> ... -> 6 -> 0`; with weight `w` every `d_i` is `w` or `2 w`.
pub fn paper7(w: f64) -> Result<Digraph, FamilyError> {
    const HEARS: [&[usize]; 7] = [&[6], &[0, 4], &[1], &[2, 0], &[3], &[4, 2], &[5]];
    fixed(
        Family::Paper7,
        7,
        7,
        w,
        HEARS
            .iter()
            .enumerate()
            .flat_map(|(i, js)| js.iter().map(move |&j| (j, i))),
    )
}
