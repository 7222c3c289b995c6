//! The layout of an agent's cost row on the swarm bus (Alg. 3.1).
//!
//! One [`consensus::CostRow`] carries both rows of
//! [`formation::step::direction_rows`] for `m` headings, as sparse
//! `(bin, cost)` pairs over `2m` bins:
//!
//! * bins `0 … m−1`: the own row (eq. 3-4 from where the agent is), its
//!   nonzero costs;
//! * bins `m … 2m−1`: the passage row (the same from its reachable
//!   position), only where it differs from the own row.
//!
//! In open space both rows are zero and the row is empty; where the agent
//! cannot be brought closer to the centre the passage part is empty. The
//! max-consensus treats the row as one vector of `2m` bins, so it agrees on
//! both rows at once.

use formation::step::DirectionRows;

/// Bins of a cost row for `m` headings.
pub fn bins(m: usize) -> usize {
    2 * m
}

/// The sparse row of `rows` (both of length `m`).
pub fn encode(rows: &DirectionRows) -> Vec<(u16, f64)> {
    let m = rows.own.len();
    let own = rows
        .own
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 0.0)
        .map(|(j, &c)| (j as u16, c));
    let passage = rows.passage.iter().flat_map(|p| {
        p.iter()
            .zip(&rows.own)
            .enumerate()
            .filter(|(_, (p, o))| p.to_bits() != o.to_bits())
            .map(move |(j, (&c, _))| ((m + j) as u16, c))
    });
    own.chain(passage).collect()
}

/// The two rows of a sparse row for `m` headings (bins beyond `2m` are
/// ignored; the consensus rejects them).
pub fn decode(bins: &[(u16, f64)], m: usize) -> DirectionRows {
    let mut own = vec![0.0; m];
    let mut differs: Vec<(usize, f64)> = Vec::new();
    for &(j, c) in bins {
        let j = usize::from(j);
        if j < m {
            own[j] = c;
        } else if j < 2 * m {
            differs.push((j - m, c));
        }
    }
    let passage = (!differs.is_empty()).then(|| {
        let mut p = own.clone();
        for (j, c) in differs {
            p[j] = c;
        }
        p
    });
    DirectionRows { own, passage }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_rows_come_back_and_only_differences_travel() {
        let own = vec![0.0, 2.0, f64::INFINITY, 0.0, 1.5];
        // The passage row is free where the own row prices a wall (bin 1),
        // and prices what the own row does not see (bin 3).
        let passage = vec![0.0, 0.0, f64::INFINITY, 0.5, 1.5];
        let rows = DirectionRows {
            own: own.clone(),
            passage: Some(passage.clone()),
        };
        let sparse = encode(&rows);
        assert_eq!(
            sparse,
            vec![(1, 2.0), (2, f64::INFINITY), (4, 1.5), (6, 0.0), (8, 0.5)]
        );
        let back = decode(&sparse, 5);
        assert_eq!(back.own, own);
        assert_eq!(back.passage, Some(passage));
        // The same row twice: nothing more travels, and nothing differs.
        let same = DirectionRows {
            own: own.clone(),
            passage: None,
        };
        let sparse = encode(&same);
        assert_eq!(sparse.len(), 3);
        assert_eq!(decode(&sparse, 5), same);
        // Open space: an empty row.
        let open = DirectionRows {
            own: vec![0.0; 5],
            passage: Some(vec![0.0; 5]),
        };
        assert!(encode(&open).is_empty());
        assert_eq!(decode(&[], 5).passage, None);
    }
}
