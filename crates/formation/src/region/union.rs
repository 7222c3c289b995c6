//! Hyperplane union of Alg. 3.4 (eq. 3-12): append the rows of another
//! region that are not already present.

/// One hyperplane `aᵀ x ≤ b` as `[a_x, a_y, a_z, b]` with `‖a‖ = 1` (the
/// wire form of a region row).
pub type Row3 = [f64; 4];

/// True when two unit-normal rows describe the same half-space within `tol`
/// (max-norm on `[a, b]`).
pub fn same_row(p: &Row3, q: &Row3, tol: f64) -> bool {
    p.iter().zip(q).all(|(x, y)| (x - y).abs() <= tol)
}

/// Alg. 3.4 step 6: `A_i ← A_i ∪ A_j` without duplicates. Rows of `incoming`
/// that are not finite or whose normal is not unit length (±1e-6) are
/// ignored. Returns the number of rows added. The result is kept in the
/// canonical (lexicographic) order, so that every agent that received the
/// same set holds bit-identical rows whatever the arrival order.
pub fn union_rows(known: &mut Vec<Row3>, incoming: &[Row3], tol: f64) -> usize {
    let mut added = 0;
    for r in incoming {
        let finite = r.iter().all(|v| v.is_finite());
        let norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        if !finite || (norm - 1.0).abs() > 1e-6 {
            continue;
        }
        if !known.iter().any(|k| same_row(k, r, tol)) {
            known.push(*r);
            added += 1;
        }
    }
    if added > 0 {
        known.sort_by(|p, q| {
            p.iter()
                .zip(q)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
    }
    added
}
