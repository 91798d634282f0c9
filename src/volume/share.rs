//! How processes share out a pass over a volume's voxels ([`Share`]): each
//! takes its part, and the parts' results are combined by reductions, so
//! that the result is the one pass's. One process ([`Alone`]) takes the
//! whole and its reductions change nothing.

/// A pass shared among `count` processes, this one being `rank`.
///
/// Every process calls the reductions in the same order; one that fails
/// its part returns its error before them, so an implementation across
/// processes must end the others when any fails (the CLI's ranks abort the
/// MPI job on a rank's error) rather than leave them waiting.
pub trait Share {
    /// This process' number and how many share the pass.
    fn rank(&self) -> (usize, usize);
    /// Every process' `values` combined element by element, in place.
    fn min(&self, values: &mut [f64]);
    fn max(&self, values: &mut [f64]);
    fn sum(&self, values: &mut [u64]);

    /// This process' part of `n` items: `[n·rank/count, n·(rank+1)/count)`.
    fn part(&self, n: u64) -> std::ops::Range<u64> {
        let (rank, count) = self.rank();
        let at = |r: usize| (u128::from(n) * r as u128 / count.max(1) as u128) as u64;
        at(rank)..at(rank + 1)
    }
}

/// One process: the whole pass.
#[derive(Debug, Clone, Copy, Default)]
pub struct Alone;

impl Share for Alone {
    fn rank(&self) -> (usize, usize) {
        (0, 1)
    }
    fn min(&self, _: &mut [f64]) {}
    fn max(&self, _: &mut [f64]) {}
    fn sum(&self, _: &mut [u64]) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Of(usize, usize);
    impl Share for Of {
        fn rank(&self) -> (usize, usize) {
            (self.0, self.1)
        }
        fn min(&self, _: &mut [f64]) {}
        fn max(&self, _: &mut [f64]) {}
        fn sum(&self, _: &mut [u64]) {}
    }

    /// One process is rank 0 of 1, takes every item, and its reductions
    /// leave the values as they are.
    #[test]
    fn alone_takes_the_whole_pass() {
        assert_eq!(Alone.rank(), (0, 1));
        assert_eq!(Alone.part(10), 0..10);
        let mut values = [1.0, -2.0];
        Alone.min(&mut values);
        Alone.max(&mut values);
        assert_eq!(values, [1.0, -2.0]);
    }

    /// Parts cover every item once, in order, within one of each other's size.
    #[test]
    fn parts_tile_the_items() {
        for (n, count) in [(10u64, 3usize), (2, 4), (0, 2), (u64::MAX, 7)] {
            let parts: Vec<_> = (0..count).map(|r| Of(r, count).part(n)).collect();
            assert_eq!(parts[0].start, 0);
            assert_eq!(parts[count - 1].end, n);
            assert!(parts.windows(2).all(|w| w[0].end == w[1].start));
            let sizes: Vec<u64> = parts.iter().map(|p| p.end - p.start).collect();
            let (lo, hi) = (sizes.iter().min(), sizes.iter().max());
            assert!(
                hi.zip(lo).is_some_and(|(h, l)| h - l <= 1),
                "{n} {count}: {sizes:?}"
            );
        }
        assert_eq!(Alone.part(5), 0..5);
    }
}
