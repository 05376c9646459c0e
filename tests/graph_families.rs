//! Graph families, structure and spectra, checked against independent brute force written
//! here: BFS reachability over the edge list, Gaussian elimination for `omega`, closed-form
//! spectra and trace identities for the eigenvalues.

use consensus_mc::graph::Digraph;
use consensus_mc::graph::facts::{GraphFacts, facts};
use consensus_mc::graph::families::{
    Extra, FamilyError, Layers, Weights, bidirectional_ring, complete, directed_path,
    directed_ring, erdos_renyi, in_star, layered, no_spanning_tree, out_star, paper7, reweighted,
    scale_to_max_in_degree, spanning_tree, strongly_connected,
};
use consensus_mc::graph::spectra::{
    eigenvalues_dense, is_nonsingular_m_matrix, laplacian_dense, left_null_vector, spectrum,
};
use consensus_mc::graph::structure::{block_triangular_ordering, connectivity, perron_ordering};
use faer::Mat;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

// ---------------------------------------------------------------------------------------------
// Brute force, independent of the crate's graph code.

/// `reach[s][t]`: `t` is reachable from `s` along edges `j -> i` (BFS from every node).
fn reach(n: usize, edges: &[(usize, usize, f64)]) -> Vec<Vec<bool>> {
    let mut out = vec![Vec::new(); n];
    for &(j, i, _) in edges {
        out[j].push(i);
    }
    (0..n)
        .map(|s| {
            let mut seen = vec![false; n];
            seen[s] = true;
            let mut q = VecDeque::from([s]);
            while let Some(u) = q.pop_front() {
                for &v in &out[u] {
                    if !seen[v] {
                        seen[v] = true;
                        q.push_back(v);
                    }
                }
            }
            seen
        })
        .collect()
}

#[derive(Debug, PartialEq)]
struct Brute {
    strongly_connected: bool,
    has_spanning_tree: bool,
    /// Source components as sorted member lists, sorted.
    sources: Vec<Vec<usize>>,
    components: usize,
    /// `comp[i]`: smallest agent mutually reachable with `i`.
    comp: Vec<usize>,
}

fn brute(g: &Digraph) -> Brute {
    let n = g.n();
    let edges = g.edges();
    let r = reach(n, &edges);
    let comp: Vec<usize> = (0..n)
        .map(|i| (0..n).find(|&j| r[i][j] && r[j][i]).unwrap())
        .collect();
    let mut reps: Vec<usize> = comp.clone();
    reps.sort_unstable();
    reps.dedup();
    let mut sources = Vec::new();
    for &c in &reps {
        let entered = edges.iter().any(|&(j, i, _)| comp[i] == c && comp[j] != c);
        if !entered {
            sources.push((0..n).filter(|&i| comp[i] == c).collect::<Vec<_>>());
        }
    }
    Brute {
        strongly_connected: (0..n).all(|t| r[0][t]) && (0..n).all(|s| r[s][0]),
        has_spanning_tree: (0..n).any(|s| (0..n).all(|t| r[s][t])),
        sources,
        components: reps.len(),
        comp,
    }
}

fn assert_facts_match(g: &Digraph, f: &GraphFacts, b: &Brute, what: &str) {
    assert_eq!(f.n, g.n(), "{what}");
    assert_eq!(f.edges, g.edge_count(), "{what}");
    assert_eq!(f.strongly_connected, b.strongly_connected, "{what}");
    assert_eq!(f.has_spanning_tree, b.has_spanning_tree, "{what}");
    assert_eq!(f.source_components, b.sources.len(), "{what}");
    assert_eq!(f.components, b.components, "{what}");
    assert_eq!(f.thm1_2_3_cor1, b.strongly_connected, "{what}");
    assert_eq!(f.thm4, b.has_spanning_tree, "{what}");
    let c = connectivity(g);
    assert_eq!(
        (
            c.strongly_connected,
            c.has_spanning_tree,
            c.source_components,
            c.components
        ),
        (
            b.strongly_connected,
            b.has_spanning_tree,
            b.sources.len(),
            b.components
        ),
        "{what}"
    );
    if f.spectra_computed {
        // The zero eigenvalue of a Laplacian has multiplicity = number of source components.
        assert_eq!(f.zero_eigenvalues, Some(b.sources.len()), "{what}");
    }
}

/// Every edge weight lies in `[lo, hi]`, no self loop, no repeated pair.
fn assert_simple(g: &Digraph, lo: f64, hi: f64, what: &str) {
    let mut pairs: Vec<(usize, usize)> = g.edges().iter().map(|&(j, i, _)| (j, i)).collect();
    assert!(
        pairs.iter().all(|&(j, i)| j != i && j < g.n() && i < g.n()),
        "{what}"
    );
    pairs.sort_unstable();
    pairs.dedup();
    assert_eq!(pairs.len(), g.edge_count(), "{what}: repeated pair");
    assert!(
        g.weights().iter().all(|&w| (lo..=hi).contains(&w)),
        "{what}: weight outside [{lo}, {hi}]"
    );
}

fn random_weights(rng: &mut ChaCha8Rng) -> (Weights, f64, f64) {
    match rng.random_range(0..3) {
        0 => (Weights::UNIT, 1.0, 1.0),
        1 => (Weights::Uniform { lo: 0.5, hi: 2.0 }, 0.5, 2.0),
        _ => (Weights::Constant(0.25), 0.25, 0.25),
    }
}

fn random_extra(rng: &mut ChaCha8Rng, max_count: usize) -> Extra {
    if rng.random_bool(0.5) {
        Extra::Probability([0.0, 0.02, 0.1, 0.3, 0.7, 1.0][rng.random_range(0..6)])
    } else {
        Extra::Count(rng.random_range(0..=max_count))
    }
}

const DRAWS: u64 = 3000;

// ---------------------------------------------------------------------------------------------
// Family promises over many seeded draws.

#[test]
fn strongly_connected_is_strongly_connected() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for draw in 0..DRAWS {
        let n = rng.random_range(1..=40);
        // The free pairs are n (n - 1) - n (the cycle) for n >= 2.
        let free = if n >= 2 { n * (n - 1) - n } else { 0 };
        let extra = random_extra(&mut rng, free.min(4 * n));
        let (weights, lo, hi) = random_weights(&mut rng);
        let g = strongly_connected(n, extra, &weights, &mut rng).unwrap();
        let what = format!("draw {draw}: n = {n}, {extra:?}");
        assert_simple(&g, lo, hi, &what);
        let b = brute(&g);
        assert!(b.strongly_connected, "{what}");
        if let Extra::Count(c) = extra {
            assert_eq!(g.edge_count(), if n >= 2 { n + c } else { 0 }, "{what}");
        }
        assert_facts_match(&g, &facts(&g, 500), &b, &what);
    }
}

#[test]
fn spanning_tree_has_one_root_and_is_not_strongly_connected() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for draw in 0..DRAWS {
        let n = rng.random_range(2..=40);
        let root_size = rng.random_range(1..n);
        let extra = random_extra(&mut rng, 3 * n);
        let (weights, lo, hi) = random_weights(&mut rng);
        let what = format!("draw {draw}: n = {n}, root {root_size}, {extra:?}");
        let g = match spanning_tree(n, root_size, extra, &weights, &mut rng) {
            Ok(g) => g,
            // Only a Count beyond the free pairs may fail.
            Err(FamilyError::TooManyEdges {
                requested, free, ..
            }) => {
                assert!(requested > free, "{what}");
                continue;
            }
            Err(e) => panic!("{what}: {e}"),
        };
        assert_simple(&g, lo, hi, &what);
        let b = brute(&g);
        assert!(b.has_spanning_tree, "{what}: nobody reaches everyone");
        assert!(!b.strongly_connected, "{what}: strongly connected");
        assert_eq!(b.sources.len(), 1, "{what}");
        assert_eq!(b.sources[0].len(), root_size, "{what}: root component size");
        // Outside the root every agent is its own component.
        assert_eq!(b.components, 1 + n - root_size, "{what}");
        let f = facts(&g, 500);
        assert_facts_match(&g, &f, &b, &what);
        assert_eq!(f.root_component_size, Some(root_size), "{what}");
        assert_eq!(
            f.omega_min,
            Some(0.0),
            "{what}: omega vanishes off the root"
        );
    }
}

#[test]
fn no_spanning_tree_has_no_root() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for draw in 0..DRAWS {
        let n = rng.random_range(2..=40);
        let sources = rng.random_range(2..=n);
        let extra = random_extra(&mut rng, 2 * n);
        let (weights, lo, hi) = random_weights(&mut rng);
        let what = format!("draw {draw}: n = {n}, sources {sources}, {extra:?}");
        let g = match no_spanning_tree(n, sources, extra, &weights, &mut rng) {
            Ok(g) => g,
            Err(FamilyError::TooManyEdges {
                requested, free, ..
            }) => {
                assert!(requested > free, "{what}");
                continue;
            }
            Err(e) => panic!("{what}: {e}"),
        };
        assert_simple(&g, lo, hi, &what);
        let b = brute(&g);
        assert!(!b.has_spanning_tree, "{what}: someone reaches everyone");
        assert_eq!(b.sources.len(), sources, "{what}");
        let f = facts(&g, 500);
        assert_facts_match(&g, &f, &b, &what);
        assert!(!f.thm1_2_3_cor1 && !f.thm4, "{what}");
        assert!(
            f.omega_min.is_none() && f.thm4_blocks_m_matrix.is_none(),
            "{what}"
        );
        assert!(perron_ordering(&g).is_none(), "{what}");
    }
}

#[test]
fn layered_components_are_the_blocks() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for draw in 0..DRAWS {
        let n = rng.random_range(1..=40);
        let k = rng.random_range(1..=n.min(4));
        let mut sources: Vec<usize> = (0..k).map(|_| 1).collect();
        let mut left = n - k;
        for s in sources.iter_mut() {
            let more = rng.random_range(0..=left.min(5));
            *s += more;
            left -= more;
        }
        let block = rng.random_range(1..=5);
        let layers = Layers {
            sources: sources.clone(),
            block,
        };
        let extra = random_extra(&mut rng, 3 * n);
        let what = format!("draw {draw}: n = {n}, {layers:?}, {extra:?}");
        let g = match layered(n, &layers, extra, &Weights::UNIT, &mut rng) {
            Ok(g) => g,
            Err(FamilyError::TooManyEdges {
                requested, free, ..
            }) => {
                assert!(requested > free, "{what}");
                continue;
            }
            Err(e) => panic!("{what}: {e}"),
        };
        assert_simple(&g, 1.0, 1.0, &what);
        let b = brute(&g);
        let mut got: Vec<usize> = b.sources.iter().map(Vec::len).collect();
        got.sort_unstable();
        let mut want = sources.clone();
        want.sort_unstable();
        assert_eq!(got, want, "{what}: source component sizes");
        let rest: usize = n - sources.iter().sum::<usize>();
        assert_eq!(b.components, sources.len() + rest.div_ceil(block), "{what}");
        assert_eq!(b.has_spanning_tree, sources.len() == 1, "{what}");
        let f = facts(&g, 500);
        assert_facts_match(&g, &f, &b, &what);
        if sources.len() == 1 {
            // Theorem 4: the blocks after the root are nonsingular M-matrices.
            assert_eq!(f.thm4_blocks_m_matrix, Some(true), "{what}");
            assert_eq!(f.thm4_min_block_re.is_some(), b.components > 1, "{what}");
            assert!(f.thm4_min_block_re.is_none_or(|m| m > 0.0), "{what}");
        }
    }
}

#[test]
fn erdos_renyi_facts_match_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut seen = [0usize; 4]; // (sc, st not sc, none) counts, to know the draws are mixed
    for draw in 0..DRAWS {
        let n = rng.random_range(1..=40);
        let p = [0.0, 0.01, 0.03, 0.06, 0.1, 0.2, 0.5, 1.0][rng.random_range(0..8)];
        let g = erdos_renyi(n, p, &Weights::Uniform { lo: 0.1, hi: 1.0 }, &mut rng).unwrap();
        let what = format!("draw {draw}: n = {n}, p = {p}");
        assert_simple(&g, 0.1, 1.0, &what);
        if p == 1.0 {
            assert_eq!(g.edge_count(), n * (n - 1), "{what}");
        }
        if p == 0.0 {
            assert_eq!(g.edge_count(), 0, "{what}");
        }
        let b = brute(&g);
        assert_facts_match(&g, &facts(&g, 500), &b, &what);
        seen[if b.strongly_connected {
            0
        } else if b.has_spanning_tree {
            1
        } else {
            2
        }] += 1;
    }
    assert!(
        seen[..3].iter().all(|&c| c > 100),
        "draws not mixed: {seen:?}"
    );
}

#[test]
fn erdos_renyi_includes_each_pair_with_probability_p() {
    // 20 ordered pairs on 5 agents, 20000 draws: each frequency within 5 sigma of p.
    let (n, p, draws) = (5usize, 0.3, 20_000);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut count = vec![vec![0usize; n]; n];
    for _ in 0..draws {
        for (j, i, _) in erdos_renyi(n, p, &Weights::UNIT, &mut rng).unwrap().edges() {
            count[j][i] += 1;
        }
    }
    let sigma = (draws as f64 * p * (1.0 - p)).sqrt();
    for (j, row) in count.iter().enumerate() {
        for (i, &c) in row.iter().enumerate() {
            let expect = if i == j { 0.0 } else { draws as f64 * p };
            assert!(
                (c as f64 - expect).abs() <= 5.0 * sigma,
                "pair {j} -> {i}: {c}"
            );
        }
    }
}

fn edge_set_histogram(
    draws: usize,
    mut make: impl FnMut() -> Digraph,
) -> std::collections::HashMap<Vec<(usize, usize)>, usize> {
    let mut hist = std::collections::HashMap::new();
    for _ in 0..draws {
        let mut e: Vec<(usize, usize)> = make().edges().iter().map(|&(j, i, _)| (j, i)).collect();
        e.sort_unstable();
        *hist.entry(e).or_insert(0usize) += 1;
    }
    hist
}

fn assert_uniform(
    hist: &std::collections::HashMap<Vec<(usize, usize)>, usize>,
    outcomes: usize,
    draws: usize,
) {
    assert_eq!(hist.len(), outcomes, "{hist:?}");
    let p = 1.0 / outcomes as f64;
    let sigma = (draws as f64 * p * (1.0 - p)).sqrt();
    for (e, &c) in hist {
        assert!(
            (c as f64 - draws as f64 * p).abs() < 5.0 * sigma,
            "{e:?}: {c} of {draws}"
        );
    }
}

#[test]
fn extra_count_is_uniform_over_free_pairs() {
    // Three agents: the Hamiltonian cycle is one of 2 orientations, the free pairs are its 3
    // reversed edges. Count(1) (rejection sampling) and Count(2) (enumeration, since 2 > 3/2)
    // each give 2 x 3 equally likely edge sets.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for c in [1, 2] {
        let hist = edge_set_histogram(6000, || {
            strongly_connected(3, Extra::Count(c), &Weights::UNIT, &mut rng).unwrap()
        });
        assert!(hist.keys().all(|e| e.len() == 3 + c));
        assert_uniform(&hist, 6, 6000);
    }
}

#[test]
fn spanning_tree_orders_are_uniform() {
    // Spanning tree on 3 agents with a single root: a random order r0, r1, r2, r1 hearing r0,
    // r2 hearing r0 or r1. The admissible pairs are the 3 forward ones, so one extra edge
    // completes the forward triangle; the 3! orders give 6 distinct, equally likely triangles.
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let hist = edge_set_histogram(6000, || {
        spanning_tree(3, 1, Extra::Count(1), &Weights::UNIT, &mut rng).unwrap()
    });
    assert_uniform(&hist, 6, 6000);
    assert!(matches!(
        spanning_tree(3, 1, Extra::Count(2), &Weights::UNIT, &mut rng),
        Err(FamilyError::TooManyEdges {
            requested: 2,
            free: 1,
            ..
        })
    ));
}

#[test]
fn large_count_switches_to_enumeration_and_stays_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for n in 2..=12 {
        let free: usize = n * (n - 1) - n;
        for c in [free / 2, free / 2 + 1, free.saturating_sub(1), free]
            .into_iter()
            .filter(|&c| c <= free)
        {
            let g = strongly_connected(n, Extra::Count(c), &Weights::UNIT, &mut rng).unwrap();
            assert_eq!(g.edge_count(), n + c);
            assert!(brute(&g).strongly_connected);
        }
        assert!(matches!(
            strongly_connected(n, Extra::Count(free + 1), &Weights::UNIT, &mut rng),
            Err(FamilyError::TooManyEdges { .. })
        ));
    }
}

#[test]
fn impossible_parameters_are_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let w = Weights::UNIT;
    assert!(matches!(
        strongly_connected(0, Extra::NONE, &w, &mut rng),
        Err(FamilyError::TooFewAgents { n: 0, .. })
    ));
    assert!(matches!(
        strongly_connected(5, Extra::Probability(1.5), &w, &mut rng),
        Err(FamilyError::Probability { .. })
    ));
    assert!(matches!(
        strongly_connected(5, Extra::Probability(f64::NAN), &w, &mut rng),
        Err(FamilyError::Probability { .. })
    ));
    assert!(matches!(
        strongly_connected(5, Extra::Count(16), &w, &mut rng),
        Err(FamilyError::TooManyEdges {
            requested: 16,
            free: 15,
            ..
        })
    ));
    assert!(matches!(
        spanning_tree(1, 1, Extra::NONE, &w, &mut rng),
        Err(FamilyError::TooFewAgents { .. })
    ));
    assert!(matches!(
        spanning_tree(4, 4, Extra::NONE, &w, &mut rng),
        Err(FamilyError::RootSize { .. })
    ));
    assert!(matches!(
        spanning_tree(4, 0, Extra::NONE, &w, &mut rng),
        Err(FamilyError::RootSize { .. })
    ));
    assert!(matches!(
        no_spanning_tree(4, 5, Extra::NONE, &w, &mut rng),
        Err(FamilyError::Sources { .. })
    ));
    assert!(matches!(
        no_spanning_tree(4, 1, Extra::NONE, &w, &mut rng),
        Err(FamilyError::Sources { .. })
    ));
    assert!(matches!(
        erdos_renyi(4, -0.1, &w, &mut rng),
        Err(FamilyError::Probability { .. })
    ));
    let bad_layers = Layers {
        sources: vec![3, 3],
        block: 1,
    };
    assert!(matches!(
        layered(5, &bad_layers, Extra::NONE, &w, &mut rng),
        Err(FamilyError::Layers { .. })
    ));
    let zero_block = Layers {
        sources: vec![2],
        block: 0,
    };
    assert!(matches!(
        layered(5, &zero_block, Extra::NONE, &w, &mut rng),
        Err(FamilyError::Layers { .. })
    ));
    for bad in [
        Weights::Constant(0.0),
        Weights::Constant(-1.0),
        Weights::Constant(f64::INFINITY),
        Weights::Uniform { lo: 0.0, hi: 1.0 },
        Weights::max_in_degree(0.0, Weights::UNIT),
        Weights::max_in_degree(1.0, Weights::Constant(-2.0)),
    ] {
        assert!(
            matches!(
                strongly_connected(5, Extra::NONE, &bad, &mut rng),
                Err(FamilyError::Weight { .. })
            ),
            "{bad:?}"
        );
    }
    assert!(matches!(
        strongly_connected(
            5,
            Extra::NONE,
            &Weights::Uniform { lo: 2.0, hi: 1.0 },
            &mut rng
        ),
        Err(FamilyError::WeightRange { .. })
    ));
    assert!(matches!(
        directed_ring(1, 1.0),
        Err(FamilyError::TooFewAgents { .. })
    ));
    assert!(matches!(
        bidirectional_ring(2, 1.0),
        Err(FamilyError::TooFewAgents { .. })
    ));
    assert!(matches!(
        directed_ring(4, 0.0),
        Err(FamilyError::Weight { .. })
    ));
    assert!(matches!(
        complete(3, f64::NAN),
        Err(FamilyError::Weight { .. })
    ));
    assert!(matches!(paper7(-1.0), Err(FamilyError::Weight { .. })));
    // The messages name the family.
    let e = no_spanning_tree(4, 5, Extra::NONE, &w, &mut rng).unwrap_err();
    assert!(e.to_string().starts_with("no_spanning_tree:"), "{e}");
}

#[test]
fn max_in_degree_weights_hit_the_target() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for _ in 0..500 {
        let n = rng.random_range(2..=30);
        let target = rng.random_range(0.05..3.0);
        let w = Weights::max_in_degree(target, Weights::Uniform { lo: 0.2, hi: 5.0 });
        let g = strongly_connected(n, Extra::Probability(0.2), &w, &mut rng).unwrap();
        let max = g.in_degrees().iter().copied().fold(0.0, f64::max);
        assert!((max - target).abs() <= 1e-12 * target, "{max} vs {target}");
        let f = facts(&g, 0);
        assert!(!f.spectra_computed && f.algebraic_connectivity.is_none());
        assert_eq!(f.max_in_degree, max);
    }
    let ring = directed_ring(5, 1.0).unwrap();
    assert!((scale_to_max_in_degree(&ring, 0.2).unwrap().in_degree(3) - 0.2).abs() < 1e-15);
    let mut rng2 = ChaCha8Rng::seed_from_u64(11);
    let r = reweighted(&ring, &Weights::Uniform { lo: 1.0, hi: 2.0 }, &mut rng2).unwrap();
    assert_eq!(r.edge_count(), 5);
    assert!(r.weights().iter().all(|&w| (1.0..=2.0).contains(&w)));
}

// ---------------------------------------------------------------------------------------------
// Determinism and fixed shapes.

#[test]
fn same_seed_same_graph() {
    for seed in 0..50u64 {
        let make = |seed: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let w = Weights::Uniform { lo: 0.5, hi: 1.5 };
            (
                strongly_connected(25, Extra::Count(30), &w, &mut rng).unwrap(),
                spanning_tree(25, 3, Extra::Probability(0.1), &w, &mut rng).unwrap(),
                no_spanning_tree(25, 3, Extra::Count(10), &w, &mut rng).unwrap(),
                erdos_renyi(25, 0.1, &w, &mut rng).unwrap(),
                layered(
                    25,
                    &Layers {
                        sources: vec![4],
                        block: 3,
                    },
                    Extra::Count(5),
                    &w,
                    &mut rng,
                )
                .unwrap(),
            )
        };
        assert_eq!(make(seed), make(seed));
        assert_ne!(make(seed), make(seed + 1000));
    }
    // Golden edge list: a change of generator algorithm (or of rand / rand_chacha's sampling)
    // shows up here; update it deliberately. Cycle 0 -> 2 -> 1 -> 5 -> 4 -> 3 -> 0, extras
    // 2 -> 0 and 3 -> 4.
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let g = strongly_connected(6, Extra::Count(2), &Weights::UNIT, &mut rng).unwrap();
    let pairs: Vec<(usize, usize)> = g.edges().iter().map(|&(j, i, _)| (j, i)).collect();
    assert_eq!(
        pairs,
        [
            (3, 0),
            (2, 0),
            (2, 1),
            (0, 2),
            (4, 3),
            (5, 4),
            (3, 4),
            (1, 5)
        ]
    );
}

#[test]
fn fixed_shapes_have_the_documented_in_degrees() {
    let w = 0.5;
    let n = 6;
    assert!(
        directed_ring(n, w)
            .unwrap()
            .in_degrees()
            .iter()
            .all(|&d| d == w)
    );
    assert!(
        bidirectional_ring(n, w)
            .unwrap()
            .in_degrees()
            .iter()
            .all(|&d| d == 2.0 * w)
    );
    let path = directed_path(n, w).unwrap();
    assert_eq!(path.in_degree(0), 0.0);
    assert!((1..n).all(|i| path.in_neighbours(i).collect::<Vec<_>>() == vec![(i - 1, w)]));
    let inn = in_star(n, w).unwrap();
    assert_eq!(inn.in_degree(0), (n - 1) as f64 * w);
    assert!((1..n).all(|i| inn.in_degree(i) == 0.0));
    let out = out_star(n, w).unwrap();
    assert_eq!(out.in_degree(0), 0.0);
    assert!((1..n).all(|i| out.in_neighbours(i).collect::<Vec<_>>() == vec![(0, w)]));
    let k = complete(n, w).unwrap();
    assert_eq!(k.edge_count(), n * (n - 1));
    assert!(k.in_degrees().iter().all(|&d| d == (n - 1) as f64 * w));

    let p = paper7(1.0).unwrap();
    let hears: Vec<Vec<usize>> = (0..7)
        .map(|i| {
            let mut v: Vec<usize> = p.in_neighbours(i).map(|(j, _)| j).collect();
            v.sort_unstable();
            v
        })
        .collect();
    assert_eq!(
        hears,
        vec![
            vec![6],
            vec![0, 4],
            vec![1],
            vec![0, 2],
            vec![3],
            vec![2, 4],
            vec![5]
        ]
    );
    assert_eq!(p.in_degrees(), &[1.0, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0]);

    // Structure of the shapes, against brute force.
    let cases: Vec<(Digraph, bool, bool)> = vec![
        (directed_ring(n, w).unwrap(), true, true),
        (bidirectional_ring(n, w).unwrap(), true, true),
        (directed_path(n, w).unwrap(), false, true),
        (in_star(n, w).unwrap(), false, false),
        (out_star(n, w).unwrap(), false, true),
        (complete(n, w).unwrap(), true, true),
        (p, true, true),
    ];
    for (g, sc, st) in cases {
        let b = brute(&g);
        assert_eq!((b.strongly_connected, b.has_spanning_tree), (sc, st));
        assert_facts_match(&g, &facts(&g, 500), &b, "fixed shape");
    }
}

// ---------------------------------------------------------------------------------------------
// Perron ordering, eq. (Perron).

#[test]
fn perron_ordering_is_block_lower_triangular_with_source_first() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for draw in 0..1500 {
        let n = rng.random_range(2..=35);
        let g = match draw % 3 {
            0 => spanning_tree(
                n,
                rng.random_range(1..n),
                Extra::Probability(0.15),
                &Weights::UNIT,
                &mut rng,
            )
            .unwrap(),
            1 => layered(
                n,
                &Layers {
                    sources: vec![rng.random_range(1..=n.min(6))],
                    block: rng.random_range(1..=4),
                },
                Extra::Probability(0.1),
                &Weights::UNIT,
                &mut rng,
            )
            .unwrap(),
            _ => erdos_renyi(n, 0.08, &Weights::UNIT, &mut rng).unwrap(),
        };
        let b = brute(&g);
        let Some(p) = perron_ordering(&g) else {
            assert!(!b.has_spanning_tree, "draw {draw}");
            continue;
        };
        assert!(b.has_spanning_tree, "draw {draw}");
        // A permutation.
        let mut sorted = p.order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n).collect::<Vec<_>>());
        assert_eq!(p.block_sizes.iter().sum::<usize>(), n);
        // block of each agent
        let mut blk = vec![0; n];
        for (l, r) in p.block_ranges().into_iter().enumerate() {
            for &i in &p.order[r] {
                blk[i] = l;
            }
        }
        // Permuted L: the entry (pos i, pos j) is -a_ij; above the block diagonal means
        // blk[j] > blk[i], which must never carry an edge.
        let l = laplacian_dense(&g);
        for (pi, &i) in p.order.iter().enumerate() {
            for (pj, &j) in p.order.iter().enumerate() {
                if blk[j] > blk[i] {
                    assert_eq!(
                        l[(i, j)],
                        0.0,
                        "draw {draw}: L entry ({pi}, {pj}) above the block diagonal"
                    );
                }
            }
        }
        // Blocks are the strongly connected components, the first the source one.
        for i in 0..n {
            for j in 0..n {
                assert_eq!(blk[i] == blk[j], b.comp[i] == b.comp[j], "draw {draw}");
            }
        }
        assert_eq!(
            p.block(0),
            b.sources[0].as_slice(),
            "draw {draw}: first block is not the source"
        );
    }
    // Without a spanning tree the general ordering is still block lower triangular.
    let g = in_star(5, 1.0).unwrap();
    assert!(perron_ordering(&g).is_none());
    let o = block_triangular_ordering(&g);
    assert_eq!(o.block_sizes, vec![1; 5]);
    assert_eq!(
        *o.order.last().unwrap(),
        0,
        "the centre hears the leaves, so it comes last"
    );
}

// ---------------------------------------------------------------------------------------------
// omega of Lemma 1 against Gaussian elimination.

/// Solves `omega L = 0`, `sum omega = 1` by Gaussian elimination with partial pivoting on the
/// system `L^T omega = 0` with its FIRST equation replaced by the normalisation.
fn omega_by_elimination(g: &Digraph) -> Vec<f64> {
    let n = g.n();
    let mut l = vec![vec![0.0; n]; n];
    for (j, i, w) in g.edges() {
        l[i][j] -= w;
        l[i][i] += w;
    }
    // a = L^T, row 0 replaced; augmented column n.
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|q| {
            let mut row: Vec<f64> = (0..n).map(|p| if q == 0 { 1.0 } else { l[p][q] }).collect();
            row.push(if q == 0 { 1.0 } else { 0.0 });
            row
        })
        .collect();
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
            .unwrap();
        a.swap(c, piv);
        assert!(a[c][c].abs() > 1e-12, "singular system");
        let pivot_row = a[c].clone();
        for (r, row) in a.iter_mut().enumerate() {
            let f = row[c] / pivot_row[c];
            if r != c && f != 0.0 {
                for (x, y) in row[c..].iter_mut().zip(&pivot_row[c..]) {
                    *x -= f * y;
                }
            }
        }
    }
    (0..n).map(|c| a[c][n] / a[c][c]).collect()
}

#[test]
fn omega_matches_gaussian_elimination() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for draw in 0..1000 {
        let n = rng.random_range(1..=30);
        let w = Weights::Uniform { lo: 0.1, hi: 3.0 };
        let g = if draw % 2 == 0 {
            strongly_connected(n, Extra::Probability(0.15), &w, &mut rng).unwrap()
        } else {
            let n = n.max(2);
            spanning_tree(
                n,
                rng.random_range(1..n),
                Extra::Probability(0.15),
                &w,
                &mut rng,
            )
            .unwrap()
        };
        let got = left_null_vector(&g).unwrap();
        let want = omega_by_elimination(&g);
        for (i, (a, b)) in got.omega.iter().zip(&want).enumerate() {
            assert!((a - b).abs() <= 1e-10, "draw {draw}: omega[{i}] {a} vs {b}");
        }
        assert!((got.omega.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(
            got.residual < 1e-12,
            "draw {draw}: residual {}",
            got.residual
        );
        let f = facts(&g, 500);
        if draw % 2 == 0 {
            assert!(f.omega_min.unwrap() > 0.0, "Lemma 1: omega is positive");
        }
        assert_eq!(f.omega_residual, Some(got.residual));
    }
    // Hand example: 0 <-> 1 <-> 2 path with a_01 = 1, a_10 = 2, a_12 = 1, a_21 = 4.
    // omega L = 0 gives omega_0 a_01 = omega_1 a_10 and omega_1 a_12 = omega_2 a_21 (detailed
    // balance on a tree): omega proportional to (2, 1, 1/4), i.e. (8, 4, 1)/13.
    let g = Digraph::from_edges(
        3,
        &[(1, 0, 1.0), (0, 1, 2.0), (2, 1, 1.0), (1, 2, 4.0)],
        "hand",
    )
    .unwrap();
    let w = left_null_vector(&g).unwrap();
    for (a, b) in w.omega.iter().zip([8.0 / 13.0, 4.0 / 13.0, 1.0 / 13.0]) {
        assert!((a - b).abs() < 1e-15, "{a} vs {b}");
    }
    assert!(left_null_vector(&in_star(4, 1.0).unwrap()).is_none());
}

// ---------------------------------------------------------------------------------------------
// Eigenvalues.

/// Greedy one-to-one match of two multisets of complex numbers; returns the worst distance.
fn match_multisets(got: &[faer::c64], want: &[faer::c64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let mut used = vec![false; got.len()];
    let mut worst = 0.0f64;
    for w in want {
        let (k, d) = got
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, z)| (k, (z - w).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        used[k] = true;
        worst = worst.max(d);
    }
    worst
}

#[test]
fn directed_cycle_eigenvalues_are_w_times_one_minus_roots_of_unity() {
    for n in 2..=40 {
        for w in [0.3, 1.0, 2.5] {
            let g = directed_ring(n, w).unwrap();
            let s = spectrum(&g).unwrap();
            let want: Vec<faer::c64> = (0..n)
                .map(|k| {
                    let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    faer::c64::new(w * (1.0 - t.cos()), -w * t.sin())
                })
                .collect();
            let worst = match_multisets(&s.eigenvalues, &want);
            assert!(worst < 1e-12 * n as f64, "n = {n}, w = {w}: off by {worst}");
            assert_eq!(s.zero_eigenvalues, 1);
            let ac = w * (1.0 - (2.0 * std::f64::consts::PI / n as f64).cos());
            assert!(
                (s.algebraic_connectivity.unwrap() - ac).abs() < 1e-12,
                "n = {n}"
            );
            // A ring agent placed elsewhere: relabelling agents does not change the spectrum.
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
            let shuffled =
                strongly_connected(n, Extra::NONE, &Weights::Constant(w), &mut rng).unwrap();
            assert!(
                match_multisets(&spectrum(&shuffled).unwrap().eigenvalues, &want)
                    < 1e-12 * n as f64
            );
        }
    }
}

#[test]
fn eigenvalues_satisfy_the_trace_identities() {
    // sum lambda = tr L = sum d_i and sum lambda^2 = tr L^2 = sum d_i^2 + sum_{i != j} a_ij a_ji:
    // checks the block-wise spectrum as a whole multiset, for graphs of every structure.
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    for draw in 0..1500 {
        let n = rng.random_range(1..=40);
        let w = Weights::Uniform { lo: 0.2, hi: 2.0 };
        let g = match draw % 3 {
            0 => erdos_renyi(n, 0.1, &w, &mut rng).unwrap(),
            1 => strongly_connected(n, Extra::Probability(0.1), &w, &mut rng).unwrap(),
            _ => layered(
                n,
                &Layers {
                    sources: vec![1.max(n / 3)],
                    block: 3,
                },
                Extra::Probability(0.2),
                &w,
                &mut rng,
            )
            .unwrap(),
        };
        let s = spectrum(&g).unwrap();
        assert_eq!(s.eigenvalues.len(), n);
        let l = laplacian_dense(&g);
        let tr: f64 = (0..n).map(|i| l[(i, i)]).sum();
        let tr2: f64 = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| l[(i, j)] * l[(j, i)])
            .sum();
        let sum: faer::c64 = s.eigenvalues.iter().sum();
        let sum2: faer::c64 = s.eigenvalues.iter().map(|z| z * z).sum();
        let scale = 1.0 + tr2.abs();
        assert!(
            (sum.re - tr).abs() < 1e-9 * scale && sum.im.abs() < 1e-9 * scale,
            "draw {draw}"
        );
        assert!(
            (sum2.re - tr2).abs() < 1e-9 * scale && sum2.im.abs() < 1e-9 * scale,
            "draw {draw}"
        );
        // The block-wise spectrum agrees with one dense eigenvalue problem when the graph is
        // strongly connected (a single block, no large Jordan blocks of a path).
        if brute(&g).strongly_connected && n >= 2 {
            let dense = eigenvalues_dense(l.as_ref()).unwrap();
            assert!(
                match_multisets(&s.eigenvalues, &dense) < 1e-8,
                "draw {draw}"
            );
        }
        // Every eigenvalue of a Laplacian has Re >= 0 and the non-zero ones Re > 0.
        assert!(
            s.eigenvalues.iter().all(|z| z.re > -1e-9 * scale),
            "draw {draw}"
        );
    }
    // A directed path: all non-zero eigenvalues are exactly d_i = w (one Jordan block of size
    // n - 1 that a dense QR iteration would smear out).
    let s = spectrum(&directed_path(30, 0.7).unwrap()).unwrap();
    assert_eq!(s.zero_eigenvalues, 1);
    assert_eq!(s.algebraic_connectivity, Some(0.7));
    // No edges: every eigenvalue is zero, there is no algebraic connectivity.
    let s = spectrum(&Digraph::from_edges(3, &[], "empty").unwrap()).unwrap();
    assert_eq!((s.zero_eigenvalues, s.algebraic_connectivity), (3, None));
}

#[test]
fn m_matrix_check_on_hand_examples() {
    let m = |rows: &[&[f64]]| Mat::<f64>::from_fn(rows.len(), rows.len(), |i, j| rows[i][j]);
    // Eigenvalues 1 and 3.
    assert!(is_nonsingular_m_matrix(m(&[&[2.0, -1.0], &[-1.0, 2.0]]).as_ref()).unwrap());
    // Z-matrix with eigenvalues -1 and 3: not an M-matrix.
    assert!(!is_nonsingular_m_matrix(m(&[&[1.0, -2.0], &[-2.0, 1.0]]).as_ref()).unwrap());
    // Positive eigenvalues but a positive off-diagonal entry: not a Z-matrix.
    assert!(!is_nonsingular_m_matrix(m(&[&[1.0, 0.5], &[0.0, 1.0]]).as_ref()).unwrap());
    // A Laplacian is a singular M-matrix.
    assert!(!is_nonsingular_m_matrix(m(&[&[1.0, -1.0], &[-1.0, 1.0]]).as_ref()).unwrap());
    // Complex pair with positive real part: 3x3 cyclic Z-matrix 2 I - P, eigenvalues 2 - 1,
    // 2 - exp(+-2 pi i / 3) = 2.5 -+ 0.866 i.
    assert!(
        is_nonsingular_m_matrix(
            m(&[&[2.0, -1.0, 0.0], &[0.0, 2.0, -1.0], &[-1.0, 0.0, 2.0]]).as_ref()
        )
        .unwrap()
    );

    // Theorem 4 on a hand graph: root 0; block {1, 2} with 1 <-> 2 and 1 hearing 0.
    // L_22 = [[2, -1], [-1, 1]], eigenvalues (3 +- sqrt 5)/2, min 0.381966...
    let g = Digraph::from_edges(3, &[(0, 1, 1.0), (2, 1, 1.0), (1, 2, 1.0)], "thm4").unwrap();
    let f = facts(&g, 500);
    assert!(f.thm4 && !f.thm1_2_3_cor1);
    assert_eq!(f.thm4_blocks_m_matrix, Some(true));
    assert!((f.thm4_min_block_re.unwrap() - (3.0 - 5f64.sqrt()) / 2.0).abs() < 1e-14);
    assert_eq!(f.root_component_size, Some(1));
    assert_eq!(f.omega_min, Some(0.0));
    assert_eq!(f.omega_max, Some(1.0));
    // Strongly connected: no block after the root, the condition is vacuous.
    let f = facts(&paper7(1.0).unwrap(), 500);
    assert_eq!(
        (f.thm4_blocks_m_matrix, f.thm4_min_block_re),
        (Some(true), None)
    );
    assert_eq!((f.max_in_degree, f.min_in_degree), (2.0, 1.0));
    assert!((f.mean_in_degree - 10.0 / 7.0).abs() < 1e-15);
}

#[test]
fn spectra_are_skipped_above_the_limit() {
    let g = directed_ring(50, 1.0).unwrap();
    let f = facts(&g, 49);
    assert!(!f.spectra_computed);
    assert!(f.strongly_connected && f.thm1_2_3_cor1 && f.thm4);
    assert_eq!(
        (
            f.zero_eigenvalues,
            f.algebraic_connectivity,
            f.spectral_radius,
            f.omega_residual,
            f.thm4_blocks_m_matrix
        ),
        (None, None, None, None, None)
    );
    let f = facts(&g, 50);
    assert!(f.spectra_computed && f.zero_eigenvalues == Some(1));
}

/// `eta = L x` is the same, bit for bit, whichever order the agents are visited in: below
/// `SORTED_FROM` agents in index order, above it by in-degree; both against the sum written
/// out from the edge list, on random weights and positions.
#[test]
fn laplacian_apply_is_the_edge_sum_at_every_size() {
    use consensus_mc::graph::SORTED_FROM;
    for n in [50, SORTED_FROM + 904] {
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        let w = Weights::Uniform { lo: 0.2, hi: 0.6 };
        let g = strongly_connected(n, Extra::Count(4 * n), &w, &mut rng).unwrap();
        let x: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
        let mut out = vec![f64::NAN; n];
        g.laplacian_apply(&x, &mut out);
        for i in 0..n {
            let mut s = 0.0;
            for (j, a) in g.in_neighbours(i) {
                s += a * (x[i] - x[j]);
            }
            assert_eq!(out[i].to_bits(), s.to_bits(), "n = {n}, agent {i}");
        }
    }
}
