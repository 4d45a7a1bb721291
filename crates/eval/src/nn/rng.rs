//! Batch order for training the evaluation networks, from the workspace's seeded generator (the same
//! seed gives the same order on every platform).

use splitmix::SplitMix64;

/// Fisher–Yates shuffle of `items`.
pub fn shuffle<T>(rng: &mut SplitMix64, items: &mut [T]) {
    for i in (1..items.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        items.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seeded_permutation() {
        let mut order: Vec<usize> = (0..10).collect();
        shuffle(&mut SplitMix64::new(7), &mut order);
        let mut again: Vec<usize> = (0..10).collect();
        shuffle(&mut SplitMix64::new(7), &mut again);
        assert_eq!(order, again);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>());
        assert_ne!(order, sorted);
    }
}
