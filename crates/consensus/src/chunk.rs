//! Greedy packing of a round's items into parts that fit one envelope.

/// Splits `items` (in order) into consecutive groups whose summed
/// `size` stays ≤ `budget`. An item larger than `budget` goes alone into its
/// own group (callers check the budget first). Always returns at least one
/// group, possibly empty: a round's message is sent even when there is
/// nothing new, so that neighbours know the round is complete.
pub(crate) fn pack<T: Clone>(
    items: &[T],
    size: impl Fn(&T) -> usize,
    budget: usize,
) -> Vec<Vec<T>> {
    let mut out: Vec<Vec<T>> = Vec::new();
    let mut cur: Vec<T> = Vec::new();
    let mut used = 0usize;
    for it in items {
        let s = size(it);
        if !cur.is_empty() && used.saturating_add(s) > budget {
            out.push(std::mem::take(&mut cur));
            used = 0;
        }
        used = used.saturating_add(s);
        cur.push(it.clone());
    }
    if !cur.is_empty() || out.is_empty() {
        out.push(cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::pack;

    #[test]
    fn packs_below_budget() {
        let items = [3usize, 3, 3, 5, 1, 9];
        let parts = pack(&items, |&s| s, 6);
        assert_eq!(parts, vec![vec![3, 3], vec![3], vec![5, 1], vec![9]]);
        assert_eq!(pack::<usize>(&[], |&s| s, 6), vec![Vec::<usize>::new()]);
    }
}
