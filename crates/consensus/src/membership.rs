//! A group's members and the positions they agree on (§3.1.7: `V_i`, the
//! robots of the same formation). The communication graph of the next
//! exchange is built from these agreed positions, so every member derives
//! the same neighbours and the same diameter `d`.

use std::collections::BTreeMap;

use crate::graph::CommGraph;
use crate::wire::CostRow;

/// Member ids with their agreed positions (world frame, m).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Membership {
    positions: BTreeMap<u32, [f64; 3]>,
}

impl Membership {
    /// From `(id, agreed position)` pairs (a duplicate id keeps the last).
    pub fn new(members: impl IntoIterator<Item = (u32, [f64; 3])>) -> Self {
        Self {
            positions: members.into_iter().collect(),
        }
    }

    /// After the cost exchange (Alg. 3.1) positions travel with the rows:
    /// every member whose row arrived, with the position in its row. Every
    /// agent holding the same rows gets the same membership.
    pub fn from_rows(rows: &BTreeMap<u32, CostRow>) -> Self {
        Self::new(rows.values().map(|r| (r.robot, r.position)))
    }

    /// Member ids, increasing.
    pub fn ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.positions.keys().copied()
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True without members.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// True when `id` is a member.
    pub fn contains(&self, id: u32) -> bool {
        self.positions.contains_key(&id)
    }

    /// Agreed position of `id`.
    pub fn position(&self, id: u32) -> Option<[f64; 3]> {
        self.positions.get(&id).copied()
    }

    /// Members and positions, by id.
    pub fn positions(&self) -> &BTreeMap<u32, [f64; 3]> {
        &self.positions
    }

    /// The communication graph over the members for `r_com` (m).
    pub fn graph(&self, r_com: f64) -> CommGraph {
        CommGraph::new(self.positions.iter().map(|(&k, &v)| (k, v)), r_com)
    }

    /// The group without `lost` members.
    pub fn without(&self, lost: impl IntoIterator<Item = u32>) -> Self {
        let mut m = self.clone();
        for id in lost {
            m.positions.remove(&id);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_travel_with_rows() {
        let rows = BTreeMap::from([
            (
                4,
                CostRow {
                    robot: 4,
                    position: [1.0, 2.0, 3.0],
                    bins: vec![],
                },
            ),
            (
                2,
                CostRow {
                    robot: 2,
                    position: [0.0, 0.0, 1.0],
                    bins: vec![(0, 1.0)],
                },
            ),
        ]);
        let m = Membership::from_rows(&rows);
        assert_eq!(m.ids().collect::<Vec<_>>(), vec![2, 4]);
        assert_eq!(m.position(4), Some([1.0, 2.0, 3.0]));
        assert_eq!(m.position(3), None);
        assert_eq!(m.without([2]).ids().collect::<Vec<_>>(), vec![4]);
        // 1, 2 apart: distance √(1 + 4 + 4) = 3.
        assert_eq!(m.graph(3.0).neighbours(2), vec![4]);
        assert_eq!(m.graph(2.9).neighbours(2), Vec::<u32>::new());
    }
}
