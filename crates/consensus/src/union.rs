//! Alg. 3.4 steps 3-7: `d` rounds of broadcast and duplicate-free union
//! `A_i ← A_i ∪ A_j`, `b_i ← b_i ∪ b_j` of the hyperplanes (eq. 3-12).
//!
//! The state is the known rows `[a_x, a_y, a_z, b]` in the canonical order
//! of [`formation::region::union_rows`], which also decides what a duplicate
//! is ([`formation::region::same_row`] within `tol`). Exact duplicates (the
//! world bounds every agent adds, a row forwarded along two paths) appear
//! once, and every agent that received the same rows holds bit-identical
//! rows. Two *different* rows within `tol` of each other are one row, and
//! which of them is kept is the first to arrive, so such near-duplicates may
//! leave agents with representatives that differ by at most `tol`: the
//! agents use [`DEFAULT_TOL`] (`0`, exact duplicates only).
//!
//! **The row cap** ([`RowCap`]). At most `max_rows` rows are kept. Beyond
//! that the rows kept are the most constraining ones at a reference point
//! `c` the whole group shares (the IRIS seed): the smallest slack
//! `b − aᵀc`, ties in canonical order. Keeping the best `k` of a total
//! order is order-independent (`top_k(A ∪ B) = top_k(top_k(A) ∪ B)`), so
//! every agent that heard the same rows keeps the same ones, and a row
//! evicted once never comes back. A dropped row is a missing obstacle,
//! though, so at the cap [`HyperplaneUnion::region_rows`] adds the box
//! `|xᵢ − cᵢ| ≤ s_k/√3`, `s_k` the largest slack kept: every dropped row
//! has a slack `≥ s_k` (unit normals: its plane is at least `s_k` from
//! `c`), so the box lies in each dropped half-space and the region used is
//! inside the true union's. The rows dropped are counted
//! ([`HyperplaneUnion::dropped`]) for the agent to report.

use std::cmp::Ordering;

use formation::region::{Row3, same_row};

use crate::ConsensusError;
use crate::chunk::pack;
use crate::protocol::{Dissemination, Protocol, Reject};
use crate::wire::{PLANE_BOUND, Payload};

/// Default duplicate tolerance (max-norm on `[a, b]`): `0`, exact
/// duplicates only. With any `tol > 0` the representative of two rows
/// within `tol` is the first to arrive, and agents holding the same rows
/// may decide differently in the last digits: a 2-UAV group whose own
/// IRIS rows differed by 2e-11 kept one each, their formation decisions
/// differed by 3e-11 and the digests by everything (a decision hold,
/// and a merge the other group applied alone; forest campaign, dense
/// worlds, seed 86). The exact union is order-independent: every agent
/// that heard the same rows holds bit-identical ones.
pub const DEFAULT_TOL: f64 = 0.0;

/// The most rows a [`HyperplaneUnion`] keeps, and the point whose nearest
/// rows it keeps beyond that (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowCap {
    /// Most rows kept (and accepted in one payload), count ≥ 1; e.g. the
    /// group size × the IRIS row cap.
    pub max_rows: usize,
    /// Reference point `c` (m), the same on every member (the IRIS seed):
    /// at the cap the rows of smallest slack `b − aᵀc` are kept.
    pub reference: [f64; 3],
}

/// The hyperplane-union state machine of one agent (Alg. 3.4).
#[derive(Clone, Debug)]
pub struct HyperplaneUnion {
    known: Vec<Row3>,
    /// Rows added since the last `outgoing`.
    fresh: Vec<Row3>,
    /// Rows dropped at the cap (canonical order), so that one heard again
    /// is neither added nor counted twice.
    evicted: Vec<Row3>,
    /// With `tol = 0`: valid rows heard since the last [`Self::settle`],
    /// unsorted and possibly repeated (merged at the round's end).
    pending: Vec<Row3>,
    mode: Dissemination,
    tol: f64,
    cap: RowCap,
}

impl HyperplaneUnion {
    /// Step 2: the state holds the agent's own IRIS rows `own`. `tol` is the
    /// duplicate tolerance, `cap` the most rows kept (a payload beyond
    /// `cap.max_rows` is rejected) and whose rows are kept beyond it.
    /// Invalid own rows, or more own rows than the cap, are an error.
    pub fn new(
        own: &[Row3],
        mode: Dissemination,
        tol: f64,
        cap: RowCap,
    ) -> Result<Self, ConsensusError> {
        let max_rows = cap.max_rows;
        if !(tol.is_finite() && tol >= 0.0)
            || max_rows == 0
            || !cap.reference.iter().all(|v| v.is_finite())
        {
            return Err(ConsensusError::BadSettings(format!(
                "tol = {tol}, max_rows = {max_rows}, reference = {:?}",
                cap.reference
            )));
        }
        if own.len() > max_rows {
            return Err(ConsensusError::InvalidOwn(Reject::TooLong));
        }
        own.iter()
            .try_for_each(validate_plane)
            .map_err(ConsensusError::InvalidOwn)?;
        // Room for the whole group's rows up front (no regrowth while the
        // rounds add to it), within reason for a large `max_rows`.
        let room = max_rows.min(1 << 14);
        let mut s = Self {
            known: Vec::with_capacity(room),
            fresh: Vec::with_capacity(room.min(1 << 10)),
            evicted: Vec::new(),
            pending: Vec::new(),
            mode,
            tol,
            cap,
        };
        s.add(own);
        s.settle();
        Ok(s)
    }

    /// Step 8: the known rows `[A | b]`, canonical order (every row heard
    /// so far: what is pending is merged first).
    pub fn rows(&mut self) -> &[Row3] {
        self.settle();
        &self.known
    }

    /// The known rows `[A | b]`, canonical order.
    pub fn into_rows(mut self) -> Vec<Row3> {
        self.settle();
        self.known
    }

    /// Distinct rows dropped at the cap so far (0 while under it).
    pub fn dropped(&mut self) -> usize {
        self.settle();
        self.evicted.len()
    }

    /// The region to plan in: the known rows, and at the cap the box
    /// around the reference point that lies inside every dropped row's
    /// half-space (module docs), so that the region is never larger than
    /// the union of every row heard. At the cap even when nothing was
    /// dropped yet, so that agents holding the same rows use the same
    /// region.
    pub fn region_rows(&mut self) -> Vec<Row3> {
        self.settle();
        let mut rows = self.known.clone();
        if self.known.len() >= self.cap.max_rows {
            let c = self.cap.reference;
            let worst = self
                .known
                .iter()
                .map(|r| slack(r, &c))
                .fold(f64::NEG_INFINITY, f64::max);
            let h = worst.max(0.0) / 3f64.sqrt();
            for k in 0..3 {
                let mut a = [0.0; 3];
                a[k] = 1.0;
                rows.push([a[0], a[1], a[2], c[k] + h]);
                a[k] = -1.0;
                rows.push([a[0], a[1], a[2], -(c[k] - h)]);
            }
        }
        rows
    }

    /// Adds validated rows as `union_rows(known, &[r], tol)` would, one
    /// by one in order: a row is skipped when a known row, an earlier
    /// added row or an evicted row is within `tol`, else it is added. The
    /// added rows are collected in a small sorted batch and merged into
    /// the sorted `known` once per call, so a payload costs a binary
    /// search per row and one pass over `known` (not an insertion into
    /// `known` per row, nor `union_rows`' sortedness check of the whole
    /// set per call). Beyond the cap the least constraining rows are
    /// evicted ([`Self::trim`]).
    ///
    /// With `tol = 0` (exact duplicates, the agents' setting) the rows only
    /// join `pending` (a `−0` component made `+0`, so that equal rows are
    /// equal bits and `same_row`'s `−0 = +0` holds); [`Self::settle`]
    /// merges them.
    fn add(&mut self, rows: &[Row3]) {
        if self.tol == 0.0 {
            self.pending.extend(
                rows.iter()
                    .map(|r| r.map(|v| if v == 0.0 { 0.0 } else { v })),
            );
            // Bounded memory whatever the peers send between two settles.
            if self.pending.len() > 2 * self.cap.max_rows.max(1024) {
                self.settle();
            }
            return;
        }
        // The new rows (sorted) and each one's place in `known`, which
        // does not change until the merge.
        let mut batch: Vec<Row3> = Vec::with_capacity(rows.len());
        let mut place: Vec<usize> = Vec::with_capacity(rows.len());
        for r in rows {
            if let Err(in_known) = find(&self.known, r, self.tol)
                && let Err(at) = find(&batch, r, self.tol)
                && find(&self.evicted, r, self.tol).is_err()
            {
                batch.insert(at, *r);
                place.insert(at, in_known);
                self.fresh.push(*r);
            }
        }
        merge_into(&mut self.known, &batch, &place);
        if self.known.len() > self.cap.max_rows {
            self.trim();
        }
    }

    /// Merges `pending` (`tol = 0`): one sort of the rows heard since the
    /// last settle, their duplicates dropped, then one pass merging the
    /// rows new to `known` (not evicted either) into it; they are also
    /// `fresh`, in canonical order. The same rows as adding them one by
    /// one (for `tol = 0` the first to arrive of equal rows is any of them),
    /// and the same as one trim at the end instead of one per payload: the
    /// cap keeps the `max_rows` best of a total order (module docs). A
    /// payload's cost is a share of one sort instead of a search per row and
    /// a move of `known`.
    fn settle(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let mut heard = std::mem::take(&mut self.pending);
        heard.sort_unstable_by(lex);
        heard.dedup();
        let evicted = &self.evicted;
        let was_evicted =
            |r: &Row3| !evicted.is_empty() && evicted.binary_search_by(|e| lex(e, r)).is_ok();
        let mut merged = Vec::with_capacity(self.known.len() + heard.len());
        let (mut k, known) = (0, &self.known);
        for r in &heard {
            while k < known.len() && lex(&known[k], r).is_lt() {
                merged.push(known[k]);
                k += 1;
            }
            if k < known.len() && known[k] == *r {
                continue;
            }
            if !was_evicted(r) {
                merged.push(*r);
                self.fresh.push(*r);
            }
        }
        merged.extend_from_slice(&known[k..]);
        self.known = merged;
        heard.clear();
        self.pending = heard;
        if self.known.len() > self.cap.max_rows {
            self.trim();
        }
    }

    /// Keeps the `max_rows` most constraining rows at the reference point
    /// (smallest slack, ties in canonical order); the others are evicted
    /// and no longer sent.
    fn trim(&mut self) {
        let c = self.cap.reference;
        let key = |p: &Row3, q: &Row3| slack(p, &c).total_cmp(&slack(q, &c)).then(lex(p, q));
        let k = self.cap.max_rows;
        self.known.select_nth_unstable_by(k, key);
        let mut out = self.known.split_off(k);
        self.known.sort_by(lex);
        out.sort_by(lex);
        self.fresh
            .retain(|r| out.binary_search_by(|e| lex(e, r)).is_err());
        let mut evicted = std::mem::take(&mut self.evicted);
        evicted.append(&mut out);
        evicted.sort_by(lex);
        self.evicted = evicted;
    }
}

/// Slack `b − aᵀc` of row `r` at `c`: the distance of `c` inside the
/// half-space (unit normal), negative outside.
fn slack(r: &Row3, c: &[f64; 3]) -> f64 {
    r[3] - (r[0] * c[0] + r[1] * c[1] + r[2] * c[2])
}

/// The canonical order of `formation::region::union_rows`: lexicographic
/// by `f64::total_cmp`.
fn lex(p: &Row3, q: &Row3) -> Ordering {
    for (x, y) in p.iter().zip(q) {
        let o = x.total_cmp(y);
        if o.is_ne() {
            return o;
        }
    }
    Ordering::Equal
}

/// Where `r` goes in the sorted `known`: `Err(at)` when no row of `known`
/// is within `tol` of `r` (max-norm), `Ok(())` when one is. Rows within
/// `tol` of `r` have their first component in `[r₀ − tol, r₀ + tol]`, a
/// contiguous window of the sorted set (one binary search on the first
/// component); rows below the window are lexicographically below `r`, rows
/// above it above, so the window also gives the insertion place.
fn find(known: &[Row3], r: &Row3, tol: f64) -> Result<(), usize> {
    let from = known.partition_point(|k| k[0] < r[0] - tol);
    let mut at = from;
    for k in &known[from..] {
        if k[0] > r[0] + tol {
            break;
        }
        if same_row(k, r, tol) {
            return Ok(());
        }
        if lex(k, r).is_lt() {
            at += 1;
        }
    }
    Err(at)
}

/// Merges the sorted `batch` into the sorted `known` in place, from the
/// back; `place[j]` is the number of known rows below `batch[j]`
/// (non-decreasing in `j`). One block move per batch row: every known row
/// moves at most once.
fn merge_into(known: &mut Vec<Row3>, batch: &[Row3], place: &[usize]) {
    let mut end = known.len();
    known.resize(end + batch.len(), [0.0; 4]);
    for (j, (r, &at)) in batch.iter().zip(place).enumerate().rev() {
        // known[..end] is not yet moved; batch[j] ends up after the j
        // batch rows before it and the `at` known rows below it.
        known.copy_within(at..end, at + j + 1);
        known[at + j] = *r;
        end = at;
    }
}

/// A row is valid when finite with `|‖a‖ − 1| ≤ 1e-6` (the check of
/// `union_rows`, made explicit so the whole payload is rejected).
fn validate_plane(r: &Row3) -> Result<(), Reject> {
    let norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if r.iter().all(|v| v.is_finite()) && (norm - 1.0).abs() <= 1e-6 {
        Ok(())
    } else {
        Err(Reject::BadPlane)
    }
}

impl Protocol for HyperplaneUnion {
    /// Step 4: `Full` broadcasts every known row, `Delta` the rows added
    /// since the previous round.
    fn outgoing(&mut self, _round: u32, max_payload_len: usize) -> Vec<Payload> {
        self.settle();
        let rows = match self.mode {
            Dissemination::Full => self.known.clone(),
            Dissemination::Delta => self.fresh.clone(),
        };
        self.fresh.clear();
        pack(&rows, |_| PLANE_BOUND, max_payload_len)
            .into_iter()
            .map(Payload::Region)
            .collect()
    }

    /// Steps 5-6 for a `Region` payload of at most `max_rows` valid rows.
    fn absorb(&mut self, _from: u32, payload: &Payload) -> Result<(), Reject> {
        let Payload::Region(rows) = payload else {
            return Err(Reject::WrongPayload);
        };
        if rows.len() > self.cap.max_rows {
            return Err(Reject::TooLong);
        }
        rows.iter().try_for_each(validate_plane)?;
        self.add(rows);
        Ok(())
    }

    /// The rows heard in the round are merged now ([`Self::settle`]).
    fn end_round(&mut self, _round: u32) {
        self.settle();
    }

    fn min_payload_len(&self) -> usize {
        PLANE_BOUND
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation::region::union_rows;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The reference point of the tests' caps.
    const C: [f64; 3] = [0.5, -0.25, 1.0];

    /// The `k` rows of `rows` with the smallest slack at `C` (ties in
    /// canonical order), in canonical order: what the cap keeps, computed
    /// by sorting rather than by the union's selection.
    fn most_constraining(rows: &[Row3], k: usize) -> Vec<Row3> {
        let at_c = |r: &Row3| r[3] - (r[0] * C[0] + r[1] * C[1] + r[2] * C[2]);
        let mut v = rows.to_vec();
        v.sort_by(|p, q| at_c(p).total_cmp(&at_c(q)).then(lex(p, q)));
        v.truncate(k);
        v.sort_by(lex);
        v
    }

    /// A unit row `a·x ≤ b` with `a` from spherical angles.
    fn plane(theta: f64, phi: f64, b: f64) -> Row3 {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        [st * cp, st * sp, ct, b]
    }

    fn random_rows(rng: &mut ChaCha8Rng, n: usize) -> Vec<Row3> {
        (0..n)
            .map(|_| {
                let a = plane(
                    rng.random_range(0.0..std::f64::consts::PI),
                    rng.random_range(0.0..std::f64::consts::TAU),
                    0.0,
                );
                // Slack 0.5 … 6 m at C.
                let b = a[0] * C[0] + a[1] * C[1] + a[2] * C[2] + rng.random_range(0.5..6.0);
                [a[0], a[1], a[2], b]
            })
            .collect()
    }

    #[test]
    fn at_the_cap_the_nearest_rows_stay_and_the_region_stays_inside_the_dropped_ones() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let cap = RowCap {
            max_rows: 12,
            reference: C,
        };
        for _ in 0..50 {
            let rows = random_rows(&mut rng, 40);
            let mut u = HyperplaneUnion::new(&rows[..5], Dissemination::Delta, 0.0, cap).unwrap();
            for chunk in rows[5..].chunks(6) {
                u.absorb(2, &Payload::Region(chunk.to_vec())).unwrap();
            }
            let kept = most_constraining(&rows, 12);
            assert_eq!(u.rows(), kept.as_slice());
            assert_eq!(u.dropped(), 28);
            // The region: the kept rows and a box around C inside every
            // dropped half-space (all eight corners, so the whole box).
            let region = u.region_rows();
            assert_eq!(&region[..12], kept.as_slice());
            assert_eq!(region.len(), 18);
            let lo: Vec<f64> = (0..3).map(|k| -region[12 + 2 * k + 1][3]).collect();
            let hi: Vec<f64> = (0..3).map(|k| region[12 + 2 * k][3]).collect();
            for k in 0..3 {
                assert!(lo[k] < C[k] && C[k] < hi[k], "box {lo:?} {hi:?}");
            }
            let dropped: Vec<&Row3> = rows.iter().filter(|r| !kept.contains(r)).collect();
            for corner in 0..8 {
                let x: Vec<f64> = (0..3)
                    .map(|k| if corner >> k & 1 == 1 { hi[k] } else { lo[k] })
                    .collect();
                for r in &dropped {
                    let v = r[0] * x[0] + r[1] * x[1] + r[2] * x[2] - r[3];
                    assert!(v <= 1e-12, "corner {x:?} outside dropped {r:?} by {v}");
                }
            }
        }
        // Under the cap: no box, nothing dropped.
        let rows = random_rows(&mut rng, 12);
        let mut u = HyperplaneUnion::new(&rows[..11], Dissemination::Delta, 0.0, cap).unwrap();
        assert_eq!((u.dropped(), u.region_rows().len()), (0, 11));
    }

    #[test]
    fn the_cap_keeps_the_same_rows_whatever_the_arrival_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let cap = RowCap {
            max_rows: 10,
            reference: C,
        };
        for _ in 0..50 {
            let rows = random_rows(&mut rng, 30);
            let mut other = rows.clone();
            other.reverse();
            other.rotate_left(rng.random_range(0..30));
            let hear = |order: &[Row3], chunk: usize| {
                let mut u = HyperplaneUnion::new(&[], Dissemination::Delta, 1e-9, cap).unwrap();
                for c in order.chunks(chunk) {
                    u.absorb(1, &Payload::Region(c.to_vec())).unwrap();
                }
                // A dropped row heard again is neither kept nor counted.
                for c in order.chunks(10) {
                    u.absorb(1, &Payload::Region(c.to_vec())).unwrap();
                }
                (u.rows().to_vec(), u.dropped(), u.region_rows())
            };
            let a = hear(&rows, 4);
            assert_eq!(a, hear(&other, 7));
            assert_eq!(a.1, 20);
        }
    }

    #[test]
    fn sorted_insert_is_union_rows_row_by_row() {
        // Few normals (some with a ±0 component) and offsets within, at and
        // beyond tol: exact duplicates, near duplicates and distinct rows.
        let tol = 1e-3;
        let mut rng = ChaCha8Rng::seed_from_u64(0x9E37_79B9_7F4A_7C15);
        let t = 0.6f64.acos();
        let normals = [
            [1.0, 0.0, 0.0],
            [-0.0, 1.0, 0.0],
            [0.0, -1.0, -0.0],
            [0.6, 0.8, 0.0],
            [0.6, 0.0, 0.8],
            // Within tol of [1, 0, 0] and of [0.6, 0.8, 0], component-wise.
            [0.5e-3f64.cos(), 0.5e-3f64.sin(), 0.0],
            [(t + 0.4e-3).cos(), (t + 0.4e-3).sin(), 0.0],
        ];
        for _ in 0..200 {
            let rows: Vec<Row3> = (0..60)
                .map(|_| {
                    let a = normals[rng.random_range(0..normals.len())];
                    let b = f64::from(rng.random_range(0..4u8))
                        + [0.0, 0.4 * tol, tol, 3.0 * tol][rng.random_range(0..4)];
                    [a[0], a[1], a[2], b]
                })
                .collect();
            // 1000: no cap; 9: the cap evicts rows mid-payload.
            for max_rows in [1000, 9] {
                let cap = RowCap {
                    max_rows,
                    reference: C,
                };
                let mut u = HyperplaneUnion::new(&[], Dissemination::Delta, tol, cap).unwrap();
                let mut reference: Vec<Row3> = Vec::new();
                let mut fresh = Vec::new();
                for chunk in rows.chunks(7) {
                    u.absorb(1, &Payload::Region(chunk.to_vec())).unwrap();
                    for r in chunk {
                        if union_rows(&mut reference, std::slice::from_ref(r), tol) == 1 {
                            fresh.push(*r);
                        }
                    }
                    let kept = most_constraining(&reference, max_rows);
                    assert_eq!(u.rows(), kept.as_slice());
                    assert_eq!(u.dropped(), reference.len() - kept.len());
                }
                let kept = most_constraining(&reference, max_rows);
                fresh.retain(|r| kept.contains(r));
                assert_eq!(u.outgoing(1, usize::MAX), vec![Payload::Region(fresh)]);
            }
        }
    }

    #[test]
    fn exact_union_settled_per_round_is_union_rows_whatever_the_order() {
        // tol = 0 (the agents'): rows are merged at the round's end. Few
        // normals (some with a -0 component, equal to +0 for `same_row`)
        // and few offsets: many exact duplicates, within and across
        // payloads and rounds.
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let normals = [
            [1.0, 0.0, 0.0],
            [1.0, -0.0, 0.0],
            [-0.0, 1.0, -0.0],
            [0.0, 1.0, 0.0],
            [0.6, 0.8, 0.0],
            [0.6, 0.8, -0.0],
            [0.0, -0.6, 0.8],
        ];
        let zero = |r: &Row3| r.map(|v| if v == 0.0 { 0.0 } else { v });
        for _ in 0..200 {
            let rows: Vec<Row3> = (0..80)
                .map(|_| {
                    let a = normals[rng.random_range(0..normals.len())];
                    let b = f64::from(rng.random_range(0..5u8)) * 0.5;
                    [a[0], a[1], a[2], b]
                })
                .collect();
            for max_rows in [1000, 8] {
                let cap = RowCap {
                    max_rows,
                    reference: C,
                };
                // The reference: `union_rows` row by row (its first
                // arrival of ±0 twins made +0), then the cap's selection.
                let mut reference: Vec<Row3> = Vec::new();
                for r in &rows {
                    union_rows(&mut reference, std::slice::from_ref(r), 0.0);
                }
                let reference: Vec<Row3> = {
                    let mut v: Vec<Row3> = reference.iter().map(zero).collect();
                    v.sort_by(lex);
                    v
                };
                let kept = most_constraining(&reference, max_rows);
                let mut seen: Vec<Vec<Row3>> = Vec::new();
                for order in 0..3 {
                    let mut heard = rows.clone();
                    if order == 1 {
                        heard.reverse();
                    } else if order == 2 {
                        heard.rotate_left(rng.random_range(0..80));
                    }
                    let mut u =
                        HyperplaneUnion::new(&heard[..5], Dissemination::Delta, 0.0, cap).unwrap();
                    let mut sent: Vec<Row3> = match &u.outgoing(1, usize::MAX)[..] {
                        [Payload::Region(r)] => r.clone(),
                        other => panic!("{other:?}"),
                    };
                    // Rounds of three payloads of 5 rows, settled at each
                    // round's end.
                    for (k, round) in heard[5..].chunks(15).enumerate() {
                        for p in round.chunks(5) {
                            u.absorb(1, &Payload::Region(p.to_vec())).unwrap();
                        }
                        u.end_round(k as u32 + 1);
                        if let [Payload::Region(r)] = &u.outgoing(k as u32 + 2, usize::MAX)[..] {
                            sent.extend_from_slice(r);
                        }
                    }
                    assert_eq!(u.rows(), kept.as_slice(), "order {order}, cap {max_rows}");
                    assert_eq!(u.dropped(), reference.len() - kept.len());
                    // Every kept row was sent once; a sent row was new.
                    let mut s = sent.clone();
                    s.sort_by(lex);
                    s.dedup();
                    assert_eq!(s.len(), sent.len(), "a row sent twice");
                    assert!(kept.iter().all(|r| s.contains(r)));
                    assert!(s.iter().all(|r| reference.contains(r)));
                    seen.push(u.region_rows());
                }
                assert!(seen.windows(2).all(|w| w[0] == w[1]));
            }
        }
    }

    #[test]
    fn duplicates_once_and_invalid_rejected() {
        let x = [1.0, 0.0, 0.0, 2.0];
        let y = [0.0, 1.0, 0.0, 3.0];
        let cap = |max_rows| RowCap {
            max_rows,
            reference: C,
        };
        let mut u =
            HyperplaneUnion::new(&[y, x, x], Dissemination::Delta, DEFAULT_TOL, cap(100)).unwrap();
        assert_eq!(u.rows(), &[y, x]); // canonical (lexicographic) order
        assert_eq!(u.outgoing(1, usize::MAX), vec![Payload::Region(vec![y, x])]);
        let bad = Payload::Region(vec![[0.0, 0.0, 1.0, 1.0], [2.0, 0.0, 0.0, 1.0]]);
        assert_eq!(u.absorb(1, &bad), Err(Reject::BadPlane));
        let nan = Payload::Region(vec![[f64::NAN, 0.0, 1.0, 1.0]]);
        assert_eq!(u.absorb(1, &nan), Err(Reject::BadPlane));
        assert_eq!(u.rows().len(), 2);
        u.absorb(1, &Payload::Region(vec![x, [0.0, 0.0, 1.0, 1.0]]))
            .unwrap();
        assert_eq!(u.rows().len(), 3);
        assert_eq!(
            u.outgoing(2, usize::MAX),
            vec![Payload::Region(vec![[0.0, 0.0, 1.0, 1.0]])]
        );
        assert!(
            HyperplaneUnion::new(&[[3.0, 0.0, 0.0, 1.0]], Dissemination::Full, 0.0, cap(10))
                .is_err()
        );
    }
}
