//! Alg. 3.1 steps 3-9: `d` rounds of broadcast and element-wise maximum of
//! the cost matrix `C_i ∈ R^{n×m}`, `C_i ← max(C_i, C_j)`.
//!
//! The state is the set of rows known so far, keyed by robot id. A row
//! `c(j)` has a single author (robot `j` computes it with eq. 3-4 and nobody
//! else does), and a row not yet known is the zero row of step 1, so the
//! element-wise maximum reduces to the union of rows by robot. When two
//! copies of the same robot's row differ (only a fault can cause that) they
//! are still merged by the element-wise maximum: bins present in either, the
//! larger cost per bin (an absent bin is 0), and the larger coordinate per
//! position axis (by `f64::total_cmp`). That join is commutative,
//! associative and idempotent, so every agent that received the same copies
//! holds bit-identical rows whatever the arrival order.

use std::collections::{BTreeMap, BTreeSet};

use crate::ConsensusError;
use crate::chunk::pack;
use crate::protocol::{Dissemination, Protocol, Reject};
use crate::wire::{BIN_BOUND, CostRow, Payload, ROW_BOUND, row_len_bound};

/// The max-merge state machine of one agent (Alg. 3.1).
#[derive(Clone, Debug)]
pub struct MaxMerge {
    /// Number of headings `m`; bins are `0 .. m`.
    bins: usize,
    members: BTreeSet<u32>,
    rows: BTreeMap<u32, CostRow>,
    mode: Dissemination,
    /// Robots whose row was learned or changed since the last `outgoing`.
    fresh: BTreeSet<u32>,
}

impl MaxMerge {
    /// Step 1-2: the state knows only the agent's own row `own`. `bins` is
    /// `m` (1 ..= 65 536, bins are `u16`); `members` the group (must
    /// contain `own.robot`).
    pub fn new(
        own: CostRow,
        bins: usize,
        members: impl IntoIterator<Item = u32>,
        mode: Dissemination,
    ) -> Result<Self, ConsensusError> {
        if bins == 0 || bins > usize::from(u16::MAX) + 1 {
            return Err(ConsensusError::BadSettings(format!("m = {bins} headings")));
        }
        let members: BTreeSet<u32> = members.into_iter().collect();
        validate_row(&own, bins, &members).map_err(ConsensusError::InvalidOwn)?;
        let robot = own.robot;
        Ok(Self {
            bins,
            members,
            rows: BTreeMap::from([(robot, own)]),
            mode,
            fresh: BTreeSet::from([robot]),
        })
    }

    /// The rows known so far, by robot id.
    pub fn rows(&self) -> &BTreeMap<u32, CostRow> {
        &self.rows
    }

    /// The rows known so far, by robot id.
    pub fn into_rows(self) -> BTreeMap<u32, CostRow> {
        self.rows
    }

    /// Members whose row is not known (empty after `d` lossless rounds).
    pub fn missing(&self) -> BTreeSet<u32> {
        self.members
            .iter()
            .copied()
            .filter(|id| !self.rows.contains_key(id))
            .collect()
    }

    /// Merges one validated row; true when the state changed.
    fn merge(&mut self, row: &CostRow) -> bool {
        match self.rows.get_mut(&row.robot) {
            None => {
                self.rows.insert(row.robot, row.clone());
                true
            }
            Some(known) if known == row => false,
            Some(known) => {
                let merged = join(known, row);
                let changed = merged != *known;
                *known = merged;
                changed
            }
        }
    }
}

/// Larger of two floats in the total order (deterministic for ±0).
fn fmax(a: f64, b: f64) -> f64 {
    if a.total_cmp(&b).is_ge() { a } else { b }
}

/// Element-wise maximum of two copies of one robot's row.
fn join(a: &CostRow, b: &CostRow) -> CostRow {
    let mut bins: BTreeMap<u16, f64> = a.bins.iter().copied().collect();
    for &(k, c) in &b.bins {
        bins.entry(k).and_modify(|v| *v = fmax(*v, c)).or_insert(c);
    }
    CostRow {
        robot: a.robot,
        position: [0, 1, 2].map(|k| fmax(a.position[k], b.position[k])),
        bins: bins.into_iter().collect(),
    }
}

/// Checks one row: robot a member, position finite, bins strictly
/// increasing and `< m`, costs `≥ 0` or `+∞` (NaN, negative and −0.0 are
/// rejected, so that ±0 cannot make two agents' bits differ).
pub fn validate_row(row: &CostRow, bins: usize, members: &BTreeSet<u32>) -> Result<(), Reject> {
    if !members.contains(&row.robot) {
        return Err(Reject::ForeignRow);
    }
    if !row.position.iter().all(|v| v.is_finite()) {
        return Err(Reject::BadPosition);
    }
    if row.bins.len() > bins {
        return Err(Reject::TooLong);
    }
    let mut prev: Option<u16> = None;
    for &(k, c) in &row.bins {
        if usize::from(k) >= bins || prev.is_some_and(|p| k <= p) {
            return Err(Reject::BadBin);
        }
        if c.is_nan() || c.is_sign_negative() {
            return Err(Reject::BadCost);
        }
        prev = Some(k);
    }
    Ok(())
}

impl Protocol for MaxMerge {
    /// Step 4: `Full` broadcasts every known row, `Delta` the rows learned
    /// since the previous round; rows in increasing robot order, packed
    /// greedily by [`row_len_bound`].
    fn outgoing(&mut self, _round: u32, max_payload_len: usize) -> Vec<Payload> {
        let rows: Vec<CostRow> = match self.mode {
            Dissemination::Full => self.rows.values().cloned().collect(),
            Dissemination::Delta => self
                .fresh
                .iter()
                .filter_map(|id| self.rows.get(id).cloned())
                .collect(),
        };
        self.fresh.clear();
        pack(&rows, row_len_bound, max_payload_len)
            .into_iter()
            .map(Payload::Costs)
            .collect()
    }

    /// Steps 5-7: `C_i ← max(C_i, C_j)` for a `Costs` payload. At most `n`
    /// rows per payload; every row is validated first ([`validate_row`]).
    fn absorb(&mut self, _from: u32, payload: &Payload) -> Result<(), Reject> {
        let Payload::Costs(rows) = payload else {
            return Err(Reject::WrongPayload);
        };
        if rows.len() > self.members.len() {
            return Err(Reject::TooLong);
        }
        for row in rows {
            validate_row(row, self.bins, &self.members)?;
        }
        for row in rows {
            if self.merge(row) {
                self.fresh.insert(row.robot);
            }
        }
        Ok(())
    }

    fn min_payload_len(&self) -> usize {
        ROW_BOUND + BIN_BOUND * self.bins
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(robot: u32, bins: &[(u16, f64)]) -> CostRow {
        CostRow {
            robot,
            position: [robot as f64, 0.0, 0.0],
            bins: bins.to_vec(),
        }
    }

    #[test]
    fn join_is_elementwise_max_and_order_free() {
        let a = row(1, &[(0, 1.0), (3, 2.0)]);
        let mut b = row(1, &[(3, 5.0), (4, f64::INFINITY)]);
        b.position = [0.5, 2.0, -1.0];
        let ab = join(&a, &b);
        assert_eq!(ab.bins, vec![(0, 1.0), (3, 5.0), (4, f64::INFINITY)]);
        assert_eq!(ab.position, [1.0, 2.0, 0.0]);
        assert_eq!(join(&b, &a), ab);
        assert_eq!(join(&ab, &a), ab);
    }

    #[test]
    fn validation_reasons() {
        let members = BTreeSet::from([1, 2]);
        let ok = row(1, &[(0, 0.0), (9, f64::INFINITY)]);
        assert_eq!(validate_row(&ok, 10, &members), Ok(()));
        assert_eq!(
            validate_row(&row(3, &[]), 10, &members),
            Err(Reject::ForeignRow)
        );
        assert_eq!(
            validate_row(&row(1, &[(10, 1.0)]), 10, &members),
            Err(Reject::BadBin)
        );
        assert_eq!(
            validate_row(&row(1, &[(2, 1.0), (2, 1.0)]), 10, &members),
            Err(Reject::BadBin)
        );
        assert_eq!(
            validate_row(&row(1, &[(2, f64::NAN)]), 10, &members),
            Err(Reject::BadCost)
        );
        assert_eq!(
            validate_row(&row(1, &[(2, -1.0)]), 10, &members),
            Err(Reject::BadCost)
        );
        assert_eq!(
            validate_row(&row(1, &[(2, -0.0)]), 10, &members),
            Err(Reject::BadCost)
        );
        assert_eq!(
            validate_row(&row(1, &[(2, f64::NEG_INFINITY)]), 10, &members),
            Err(Reject::BadCost)
        );
        let mut p = row(2, &[]);
        p.position[2] = f64::INFINITY;
        assert_eq!(validate_row(&p, 10, &members), Err(Reject::BadPosition));
    }

    #[test]
    fn rejected_payload_leaves_state_unchanged() {
        let mut m = MaxMerge::new(row(1, &[]), 4, [1, 2, 3], Dissemination::Delta).unwrap();
        let bad = Payload::Costs(vec![row(2, &[(1, 1.0)]), row(3, &[(4, 1.0)])]);
        assert_eq!(m.absorb(2, &bad), Err(Reject::BadBin));
        assert_eq!(m.rows().len(), 1);
        assert_eq!(
            m.absorb(2, &Payload::Region(vec![])),
            Err(Reject::WrongPayload)
        );
        let long = Payload::Costs(vec![row(2, &[]); 4]);
        assert_eq!(m.absorb(2, &long), Err(Reject::TooLong));
        assert_eq!(m.missing(), BTreeSet::from([2, 3]));
    }

    #[test]
    fn delta_forwards_each_new_row_once() {
        let mut m = MaxMerge::new(row(1, &[]), 4, [1, 2, 3], Dissemination::Delta).unwrap();
        let first = m.outgoing(1, usize::MAX);
        assert_eq!(first, vec![Payload::Costs(vec![row(1, &[])])]);
        m.absorb(2, &Payload::Costs(vec![row(2, &[(0, 1.0)]), row(1, &[])]))
            .unwrap();
        assert_eq!(
            m.outgoing(2, usize::MAX),
            vec![Payload::Costs(vec![row(2, &[(0, 1.0)])])]
        );
        // Nothing new: one empty part.
        assert_eq!(m.outgoing(3, usize::MAX), vec![Payload::Costs(vec![])]);
    }

    #[test]
    fn parts_stay_within_budget() {
        let members: Vec<u32> = (0..10).collect();
        let mut m = MaxMerge::new(row(0, &[(0, 1.0)]), 8, members, Dissemination::Full).unwrap();
        let all: Vec<CostRow> = (1..10).map(|r| row(r, &[(0, 1.0), (1, 2.0)])).collect();
        m.absorb(1, &Payload::Costs(all)).unwrap();
        // Row bound: 40 + 11·bins; budget for 3 rows of 2 bins (62 each).
        let parts = m.outgoing(1, 3 * 62);
        let sizes: Vec<usize> = parts.iter().map(crate::wire::payload_len_bound).collect();
        assert!(sizes.iter().all(|&s| s <= 3 * 62), "{sizes:?}");
        let rows: usize = parts
            .iter()
            .map(|p| {
                if let Payload::Costs(r) = p {
                    r.len()
                } else {
                    0
                }
            })
            .sum();
        assert_eq!(rows, 10);
        // Row 0 has one bin (51) so the first part holds rows 0, 1, 2 (175).
        assert_eq!(parts.len(), 4);
    }
}
