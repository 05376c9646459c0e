//! Graph facts the theorems depend on, computed with petgraph's strongly connected components
//! and condensation (Assumption 2: strongly connected; Theorem 4: has a spanning tree).

use super::Digraph;
use petgraph::algo::{condensation, tarjan_scc};
use petgraph::graph::DiGraph;

/// The digraph as a petgraph graph with edges `j -> i` (information flows from `j` to `i`).
pub fn to_petgraph(g: &Digraph) -> DiGraph<usize, f64> {
    let mut pg = DiGraph::with_capacity(g.n(), g.edge_count());
    let nodes: Vec<_> = (0..g.n()).map(|i| pg.add_node(i)).collect();
    for (j, i, w) in g.edges() {
        pg.add_edge(nodes[j], nodes[i], w);
    }
    pg
}

/// Connectivity facts of a digraph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connectivity {
    /// Assumption 2 of the paper.
    pub strongly_connected: bool,
    /// Some agent reaches every other agent along directed edges (Theorem 4's hypothesis).
    pub has_spanning_tree: bool,
    /// Strongly connected components with no incoming edge from another component.
    /// A spanning tree exists iff there is exactly one.
    pub source_components: usize,
    /// Number of strongly connected components.
    pub components: usize,
}

/// Computes [`Connectivity`] from petgraph's SCC condensation.
pub fn connectivity(g: &Digraph) -> Connectivity {
    let pg = to_petgraph(g);
    let components = tarjan_scc(&pg).len();
    let cond = condensation(pg, true);
    let source_components = cond
        .node_indices()
        .filter(|&c| cond.neighbors_directed(c, petgraph::Direction::Incoming).next().is_none())
        .count();
    Connectivity {
        strongly_connected: components == 1,
        has_spanning_tree: source_components == 1,
        source_components,
        components,
    }
}
