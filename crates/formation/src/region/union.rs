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
    let lex = |p: &Row3, q: &Row3| {
        p.iter()
            .zip(q)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    if !known.is_sorted_by(|p, q| lex(p, q).is_le()) {
        known.sort_by(lex);
    }
    let mut added = 0;
    for r in incoming {
        let finite = r.iter().all(|v| v.is_finite());
        let norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        if !finite || (norm - 1.0).abs() > 1e-6 {
            continue;
        }
        // Sorted by the first component first: a row within `tol` of `r`
        // has its first component in `[r₀ − tol, r₀ + tol]`.
        let from = known.partition_point(|k| k[0] < r[0] - tol);
        let duplicate = known[from..]
            .iter()
            .take_while(|k| k[0] <= r[0] + tol)
            .any(|k| same_row(k, r, tol));
        if !duplicate {
            let at = known.partition_point(|k| lex(k, r).is_lt());
            known.insert(at, *r);
            added += 1;
        }
    }
    added
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The definition: append what no known row matches, then sort.
    fn reference(known: &mut Vec<Row3>, incoming: &[Row3], tol: f64) -> usize {
        let mut added = 0;
        for r in incoming {
            let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            if r.iter().all(|v| v.is_finite())
                && (n - 1.0).abs() <= 1e-6
                && !known.iter().any(|k| same_row(k, r, tol))
            {
                known.push(*r);
                added += 1;
            }
        }
        known.sort_by(|p, q| {
            p.iter()
                .zip(q)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap()
        });
        added
    }

    #[test]
    fn matches_the_definition_with_near_duplicates() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let tol = 1e-3;
        for _ in 0..300 {
            // Few distinct normals, so that duplicates and near-duplicates
            // (within and just beyond tol) are frequent.
            let base: Vec<Row3> = (0..8)
                .map(|_| {
                    let a: [f64; 3] = [
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        0.5,
                    ];
                    let n: f64 = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                    [a[0] / n, a[1] / n, a[2] / n, rng.random_range(-5.0..5.0)]
                })
                .collect();
            let rows: Vec<Row3> = (0..40)
                .map(|_| {
                    let mut r = base[rng.random_range(0..base.len())];
                    match rng.random_range(0..3) {
                        0 => {}
                        1 => r[3] += rng.random_range(-0.5..0.5) * tol,
                        _ => r[3] += 3.0 * tol,
                    }
                    r
                })
                .collect();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for chunk in rows.chunks(7) {
                assert_eq!(
                    union_rows(&mut a, chunk, tol),
                    reference(&mut b, chunk, tol)
                );
                assert_eq!(a, b);
            }
        }
    }
}
