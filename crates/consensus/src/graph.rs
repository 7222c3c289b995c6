//! The communication graph of a group (§3.1.7): robots `i`, `j` of the same
//! group are neighbours iff `‖X_i − X_j‖ ≤ R_com`, so
//! `M_i = { j ∈ V_i | ‖X_i − X_j‖ ≤ R_com }`. The diameter `d` of the graph
//! (the longest shortest path, in hops) is the number of rounds of Alg. 3.1
//! and Alg. 3.4.
//!
//! The positions are the ones every member agrees on (the previous step's
//! shared positions), and members are sorted by id, so every member builds
//! the same graph and the same `d`.

use std::collections::VecDeque;

/// Undirected communication graph over a group's members.
#[derive(Clone, Debug, PartialEq)]
pub struct CommGraph {
    /// Member ids, increasing.
    ids: Vec<u32>,
    /// Words per member in `bits`: `⌈n / 64⌉`.
    words: usize,
    /// The neighbours of `ids[k]` as a bit set in
    /// `bits[k · words .. (k + 1) · words]`: bit `j` (word `j / 64`) is set
    /// iff `ids[j]` is a neighbour. One allocation for the whole graph.
    bits: Vec<u64>,
}

impl CommGraph {
    /// Builds the graph from `(id, position)` pairs and `r_com` (m). Edges:
    /// `‖X_i − X_j‖ ≤ r_com`. A member with a non-finite position, or a
    /// non-finite / negative `r_com`, has no edges (the comparison is false),
    /// so it forms its own component. Duplicate ids keep the last position.
    pub fn new(members: impl IntoIterator<Item = (u32, [f64; 3])>, r_com: f64) -> Self {
        let mut by_id: Vec<(u32, [f64; 3])> = members.into_iter().collect();
        // Stable, so that of equal ids the last comes last; already sorted
        // (a `Membership`'s) costs one pass.
        by_id.sort_by_key(|m| m.0);
        let mut members: Vec<(u32, [f64; 3])> = Vec::with_capacity(by_id.len());
        for m in by_id {
            match members.last_mut() {
                Some(last) if last.0 == m.0 => *last = m,
                _ => members.push(m),
            }
        }
        let n = members.len();
        let words = n.div_ceil(64);
        let mut bits = vec![0u64; n * words];
        for i in 0..n {
            let p = members[i].1;
            for j in (i + 1)..n {
                let q = members[j].1;
                let d2: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum();
                // `d ≤ r` as `d² ≤ r²` for r ≥ 0; NaN compares false.
                if r_com >= 0.0 && d2 <= r_com * r_com {
                    bits[i * words + j / 64] |= 1 << (j % 64);
                    bits[j * words + i / 64] |= 1 << (i % 64);
                }
            }
        }
        Self {
            ids: members.into_iter().map(|m| m.0).collect(),
            words,
            bits,
        }
    }

    /// The neighbour set of index `k`.
    fn row(&self, k: usize) -> &[u64] {
        &self.bits[k * self.words..(k + 1) * self.words]
    }

    /// The neighbours of index `k` as indices, increasing.
    fn adjacent(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        self.row(k).iter().enumerate().flat_map(|(w, &word)| {
            let mut rest = word;
            std::iter::from_fn(move || {
                (rest != 0).then(|| {
                    let b = rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    w * 64 + b
                })
            })
        })
    }

    /// Number of neighbours of index `k`.
    fn degree(&self, k: usize) -> usize {
        self.row(k).iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Member ids, increasing.
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// `M_i`: the neighbours of `id`, increasing (empty for an unknown id).
    pub fn neighbours(&self, id: u32) -> Vec<u32> {
        match self.index(id) {
            Some(k) => self.adjacent(k).map(|j| self.ids[j]).collect(),
            None => Vec::new(),
        }
    }

    /// Connected components, each increasing, ordered by smallest id.
    pub fn components(&self) -> Vec<Vec<u32>> {
        let mut seen = vec![false; self.ids.len()];
        let mut out = Vec::new();
        for start in 0..self.ids.len() {
            if seen[start] {
                continue;
            }
            let dist = self.bfs(start);
            let mut comp: Vec<u32> = Vec::new();
            for (k, d) in dist.iter().enumerate() {
                if d.is_some() {
                    seen[k] = true;
                    comp.push(self.ids[k]);
                }
            }
            out.push(comp);
        }
        out
    }

    /// True when every member can reach every other (an empty or
    /// single-member group is connected).
    pub fn is_connected(&self) -> bool {
        self.components().len() <= 1
    }

    /// Diameter `d` of the component that contains `id`: the largest hop
    /// count of a shortest path between two of its members (0 for a single
    /// agent). `None` for an unknown id. This is the number of rounds `id`
    /// runs; each component of a disconnected group is handled separately.
    pub fn component_diameter(&self, id: u32) -> Option<u32> {
        let k = self.index(id)?;
        let mut search = Search::new(self.ids.len());
        let component = self.levels(k, &mut search).0;
        let size = component.iter().map(|w| w.count_ones()).sum::<u32>() as usize;
        if size == 1 {
            return Some(0);
        }
        let members = || {
            component.iter().enumerate().flat_map(|(w, &word)| {
                (0..64)
                    .filter(move |b| word & (1 << b) != 0)
                    .map(move |b| w * 64 + b)
            })
        };
        // Every member next to every other (a one-hop group): d = 1.
        if members().all(|j| self.degree(j) == size - 1) {
            return Some(1);
        }
        Some(
            members()
                .map(|j| self.levels(j, &mut search).1)
                .max()
                .unwrap_or(0),
        )
    }

    /// Breadth-first search from index `start` over the bit sets: the
    /// members reached (its component) and the number of levels below
    /// `start`, i.e. its eccentricity. Each level ORs the neighbour sets
    /// of its frontier: `O(n² / 64)` word operations per search, where a
    /// search over lists costs `O(n + edges)`, `O(n²)` for the one-hop
    /// groups a swarm usually is.
    fn levels(&self, start: usize, s: &mut Search) -> (Vec<u64>, u32) {
        s.seen.iter_mut().for_each(|w| *w = 0);
        s.frontier.iter_mut().for_each(|w| *w = 0);
        s.seen[start / 64] |= 1 << (start % 64);
        s.frontier[start / 64] |= 1 << (start % 64);
        let mut depth = 0;
        loop {
            s.next.iter_mut().for_each(|w| *w = 0);
            for (w, &word) in s.frontier.iter().enumerate() {
                let mut rest = word;
                while rest != 0 {
                    let u = w * 64 + rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    for (x, &b) in s.next.iter_mut().zip(self.row(u)) {
                        *x |= b;
                    }
                }
            }
            let mut any = false;
            for (x, seen) in s.next.iter_mut().zip(s.seen.iter_mut()) {
                *x &= !*seen;
                *seen |= *x;
                any |= *x != 0;
            }
            if !any {
                return (s.seen.clone(), depth);
            }
            depth += 1;
            std::mem::swap(&mut s.frontier, &mut s.next);
        }
    }

    /// Diameter of the whole graph, `None` when it is disconnected (then use
    /// [`component_diameter`](Self::component_diameter)). 0 for ≤ 1 member.
    pub fn diameter(&self) -> Option<u32> {
        if !self.is_connected() {
            return None;
        }
        let mut search = Search::new(self.ids.len());
        Some(
            (0..self.ids.len())
                .map(|k| self.levels(k, &mut search).1)
                .max()
                .unwrap_or(0),
        )
    }

    /// Hop distance between two members, `None` if unreachable or unknown.
    pub fn hops(&self, from: u32, to: u32) -> Option<u32> {
        let (a, b) = (self.index(from)?, self.index(to)?);
        self.bfs(a)[b]
    }

    fn index(&self, id: u32) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    /// Eccentricity of index `k` by the queue search (the reference of the
    /// level-by-level bit-set search in the tests).
    #[cfg(test)]
    fn eccentricity(&self, k: usize) -> u32 {
        self.bfs(k).into_iter().flatten().max().unwrap_or(0)
    }

    /// Breadth-first hop distances from index `start`.
    fn bfs(&self, start: usize) -> Vec<Option<u32>> {
        let mut dist = vec![None; self.ids.len()];
        dist[start] = Some(0);
        let mut queue = VecDeque::from([start]);
        while let Some(u) = queue.pop_front() {
            let du = dist[u].unwrap_or(0);
            for v in self.adjacent(u) {
                if dist[v].is_none() {
                    dist[v] = Some(du + 1);
                    queue.push_back(v);
                }
            }
        }
        dist
    }
}

/// The bit sets a breadth-first search over [`CommGraph`] works in, reused
/// from one search to the next.
struct Search {
    seen: Vec<u64>,
    frontier: Vec<u64>,
    next: Vec<u64>,
}

impl Search {
    fn new(n: usize) -> Self {
        let words = n.div_ceil(64);
        Self {
            seen: vec![0; words],
            frontier: vec![0; words],
            next: vec![0; words],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: u32, spacing: f64) -> Vec<(u32, [f64; 3])> {
        (0..n)
            .map(|i| (i, [i as f64 * spacing, 0.0, 0.0]))
            .collect()
    }

    fn ring(n: u32, radius: f64) -> Vec<(u32, [f64; 3])> {
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                (i, [radius * a.cos(), radius * a.sin(), 0.0])
            })
            .collect()
    }

    #[test]
    fn line_diameter_is_n_minus_1() {
        // Spacing 1, r_com 1.5: only consecutive agents are neighbours.
        let g = CommGraph::new(line(5, 1.0), 1.5);
        assert_eq!(g.diameter(), Some(4));
        assert_eq!(g.neighbours(0), vec![1]);
        assert_eq!(g.neighbours(2), vec![1, 3]);
        assert_eq!(g.hops(0, 4), Some(4));
        // r_com 2.0 reaches two hops along the line: d = ceil(4 / 2) = 2.
        assert_eq!(CommGraph::new(line(5, 1.0), 2.0).diameter(), Some(2));
    }

    #[test]
    fn edge_at_exactly_r_com() {
        // ‖X_i − X_j‖ ≤ R_com includes equality (§3.1.7).
        let g = CommGraph::new(line(2, 2.0), 2.0);
        assert_eq!(g.neighbours(0), vec![1]);
    }

    #[test]
    fn ring_diameter_is_floor_half_n() {
        // Ring of radius 1: chord between consecutive agents 2 sin(π/n);
        // r_com just above it connects only ring neighbours.
        for n in [5u32, 6, 8] {
            let chord = 2.0 * (std::f64::consts::PI / n as f64).sin();
            let g = CommGraph::new(ring(n, 1.0), chord * 1.01);
            assert_eq!(g.diameter(), Some(n / 2), "n = {n}");
        }
    }

    #[test]
    fn complete_and_star_and_single() {
        let g = CommGraph::new(ring(6, 1.0), 10.0);
        assert_eq!(g.diameter(), Some(1));
        assert_eq!(g.neighbours(3), vec![0, 1, 2, 4, 5]);
        // Star: hub 7 at the origin, leaves at distance 1 in four directions
        // (leaf-to-leaf ≥ √2 > r_com = 1.2).
        let star = vec![
            (7, [0.0, 0.0, 0.0]),
            (1, [1.0, 0.0, 0.0]),
            (2, [-1.0, 0.0, 0.0]),
            (3, [0.0, 1.0, 0.0]),
            (4, [0.0, 0.0, 1.0]),
        ];
        let g = CommGraph::new(star, 1.2);
        assert_eq!(g.diameter(), Some(2));
        assert_eq!(g.neighbours(7), vec![1, 2, 3, 4]);
        assert_eq!(g.neighbours(1), vec![7]);
        let single = CommGraph::new([(9, [1.0, 2.0, 3.0])], 1.0);
        assert_eq!(single.diameter(), Some(0));
        assert_eq!(single.component_diameter(9), Some(0));
        assert_eq!(CommGraph::new([], 1.0).diameter(), Some(0));
    }

    #[test]
    fn split_graph_components() {
        // Two lines {0,1,2} and {10,11} 100 m apart.
        let mut m = line(3, 1.0);
        m.push((10, [100.0, 0.0, 0.0]));
        m.push((11, [101.0, 0.0, 0.0]));
        let g = CommGraph::new(m, 1.5);
        assert_eq!(g.components(), vec![vec![0, 1, 2], vec![10, 11]]);
        assert!(!g.is_connected());
        assert_eq!(g.diameter(), None);
        assert_eq!(g.component_diameter(1), Some(2));
        assert_eq!(g.component_diameter(11), Some(1));
        assert_eq!(g.component_diameter(5), None);
        assert_eq!(g.hops(0, 10), None);
    }

    #[test]
    fn bit_set_search_matches_the_list_search_on_random_graphs() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0D1A_3E7E);
        let mut seen_d = std::collections::BTreeSet::new();
        for case in 0..150 {
            let n = rng.random_range(1..=150u32);
            let side = rng.random_range(1.0..30.0);
            let members: Vec<(u32, [f64; 3])> = (0..n)
                .map(|i| {
                    let p = [0, 1, 2].map(|_| rng.random_range(0.0..side));
                    (i * 3 + 1, p)
                })
                .collect();
            let r = rng.random_range(0.5..12.0);
            // Listed out of order, with a stale position before the last
            // one of the first member: the last position counts.
            let mut listed = members.clone();
            listed.reverse();
            listed.insert(0, (members[0].0, [1e9; 3]));
            let g = CommGraph::new(listed, r);
            for (k, &(id, p)) in members.iter().enumerate() {
                // The edges: ‖X_i − X_j‖ ≤ r, from the positions directly.
                let near: Vec<u32> = members
                    .iter()
                    .filter(|&&(j, q)| {
                        j != id && (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>().sqrt() <= r
                    })
                    .map(|m| m.0)
                    .collect();
                assert_eq!(g.neighbours(id), near, "case {case}, id {id}");
                // The reference: queue searches from every member reached.
                let want = g
                    .bfs(k)
                    .iter()
                    .enumerate()
                    .filter(|(_, d)| d.is_some())
                    .map(|(j, _)| g.eccentricity(j))
                    .max();
                assert_eq!(g.component_diameter(id), want, "case {case}, id {id}");
                seen_d.insert(want.unwrap_or(0));
                let reached = g.bfs(k).iter().filter(|d| d.is_some()).count() as u32;
                let bits: u32 = g
                    .levels(k, &mut Search::new(g.ids.len()))
                    .0
                    .iter()
                    .map(|w| w.count_ones())
                    .sum();
                assert_eq!(bits, reached, "case {case}, id {id}");
            }
        }
        // The cases cover one-hop groups, long chains and isolated members.
        assert!(seen_d.contains(&0) && seen_d.contains(&1) && seen_d.iter().any(|&d| d >= 6));
    }

    #[test]
    fn nan_position_is_isolated_and_order_does_not_matter() {
        let mut m = line(3, 1.0);
        m.push((3, [f64::NAN, 0.0, 0.0]));
        let g = CommGraph::new(m.clone(), 1.5);
        assert_eq!(g.components(), vec![vec![0, 1, 2], vec![3]]);
        m.reverse();
        assert_eq!(CommGraph::new(m, 1.5), g);
        assert_eq!(CommGraph::new(line(3, 1.0), f64::NAN).components().len(), 3);
    }
}
