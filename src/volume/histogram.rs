//! A volume's value histogram: the percentiles and the Otsu threshold the
//! default windows, transfer functions and iso value are chosen from.

use super::{Share, Volume, Voxels};
use crate::error::Result;

/// Bins over the value range: fine enough that a percentile is within
/// 1/4096 of the range of the exact order statistic.
const BINS: usize = 4096;

#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub lo: f64,
    pub hi: f64,
    counts: Vec<u64>,
    total: u64,
}

impl Histogram {
    pub fn of(volume: &Volume) -> Histogram {
        let mut h = Histogram::over(volume.value_range());
        h.add(&volume.data);
        h
    }

    /// The histogram of a volume wherever its voxels are, a layer at a
    /// time, shared out by `share` (each process its layers, the counts summed).
    pub fn of_voxels(volume: &dyn Voxels, share: &dyn Share) -> Result<Histogram> {
        let mut h = Histogram::over(volume.value_range());
        volume.shared_layers(share, &mut |_, values| h.add(values))?;
        h.counts.push(h.total);
        share.sum(&mut h.counts);
        h.total = h.counts.pop().unwrap_or(0);
        Ok(h)
    }

    /// No voxels yet, binned over `[lo, hi]`.
    fn over((lo, hi): (f64, f64)) -> Histogram {
        Histogram {
            lo,
            hi,
            counts: vec![0u64; BINS],
            total: 0,
        }
    }

    /// Counts `values` (each within the range).
    fn add(&mut self, values: &[f32]) {
        let (lo, hi) = (self.lo, self.hi);
        // A constant volume (hi = lo) has every voxel at lo: bin 0.
        let scale = BINS as f64 / (hi - lo).max(f64::MIN_POSITIVE);
        for &v in values {
            let b = ((v as f64 - lo) * scale) as usize;
            self.counts[b.min(BINS - 1)] += 1;
        }
        self.total += values.len() as u64;
    }

    fn bin_value(&self, b: f64) -> f64 {
        self.lo + (self.hi - self.lo) * b / BINS as f64
    }

    /// The value below which a fraction `p` ∈ [0, 1] of the voxels lie
    /// (interpolated within its bin).
    pub fn percentile(&self, p: f64) -> f64 {
        let target = p.clamp(0.0, 1.0) * self.total as f64;
        let mut below = 0.0;
        for (b, &c) in self.counts.iter().enumerate() {
            let c = c as f64;
            if below + c >= target && c > 0.0 {
                return self.bin_value(b as f64 + (target - below) / c);
            }
            below += c;
        }
        self.hi
    }

    /// The share of the voxels in the lowest bin (within 1/4096 of the
    /// range above the minimum): a background at the data minimum.
    pub fn lowest_share(&self) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        self.counts[0] as f64 / self.total as f64
    }

    /// Otsu's threshold: the value that best splits the voxels into two
    /// classes (largest between-class variance), e.g. air from tissue.
    pub fn otsu(&self) -> f64 {
        let total = self.total as f64;
        let sum: f64 = self
            .counts
            .iter()
            .enumerate()
            .map(|(b, &c)| b as f64 * c as f64)
            .sum();
        let (mut weight, mut partial, mut best) = (0.0, 0.0, (f64::NEG_INFINITY, 0usize));
        for (b, &c) in self.counts.iter().enumerate() {
            weight += c as f64;
            partial += b as f64 * c as f64;
            let rest = total - weight;
            if weight == 0.0 || rest == 0.0 {
                continue;
            }
            let (m0, m1) = (partial / weight, (sum - partial) / rest);
            let between = weight * rest * (m0 - m1) * (m0 - m1);
            if between > best.0 {
                best = (between, b);
            }
        }
        self.bin_value(best.1 as f64 + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::DType;

    fn volume(data: Vec<f32>) -> Volume {
        let n = data.len() as u32;
        Volume::new([n, 1, 1], [1.0; 3], DType::F32, data).unwrap_or_else(|e| panic!("{e}"))
    }

    /// 0, 1, …, 999: the p-th percentile is p·999 to within a bin (999/4096).
    #[test]
    fn percentiles_of_a_uniform_ramp() {
        let h = Histogram::of(&volume((0..1000).map(|v| v as f32).collect()));
        for p in [0.005, 0.25, 0.5, 0.995] {
            let v = h.percentile(p);
            assert!((v - p * 1000.0).abs() <= 1.0, "p{p}: {v}");
        }
        assert_eq!(h.percentile(1.0), 999.0);
    }

    /// 100 voxels at 0 and 100 at 1: the 25th percentile lies halfway
    /// through bin 0 (50 of its 100), 0.5/4096 of the range; the 75th
    /// halfway through the last bin, 1 − 0.5/4096.
    #[test]
    fn percentiles_interpolate_within_a_bin() {
        let data: Vec<f32> = [0.0f32; 100].into_iter().chain([1.0; 100]).collect();
        let h = Histogram::of(&volume(data));
        let half_bin = 0.5 / BINS as f64;
        assert!(
            (h.percentile(0.25) - half_bin).abs() < 1e-12,
            "{}",
            h.percentile(0.25)
        );
        assert!(
            (h.percentile(0.75) - (1.0 - half_bin)).abs() < 1e-12,
            "{}",
            h.percentile(0.75)
        );
    }

    /// Two clusters, 0–9 and 100–109: Otsu splits between them.
    #[test]
    fn otsu_splits_two_clusters() {
        let data: Vec<f32> = (0..10).chain(100..110).map(|v| v as f32).collect();
        let t = Histogram::of(&volume(data)).otsu();
        assert!(t > 9.0 && t < 100.0, "{t}");
    }

    /// The same clusters at 1000–1009 and 1100–1109 (range 109 from a
    /// minimum that is not 0): every split between them has the same
    /// between-class variance and the first is kept. 1009 falls in bin
    /// ⌊9 · 4096/109⌋ = 338, so the threshold is bin 339's lower edge,
    /// 1000 + 109 · 339/4096 = 1009.0212.
    #[test]
    fn otsu_takes_the_first_best_split_above_the_minimum() {
        let data: Vec<f32> = (1000..1010).chain(1100..1110).map(|v| v as f32).collect();
        let t = Histogram::of(&volume(data)).otsu();
        let want = 1000.0 + 109.0 * 339.0 / BINS as f64;
        assert!((t - want).abs() < 1e-9, "{t}, want {want}");
    }

    /// 50 voxels at 0, 20 at 25, 5 at 100: {0} against {25, 100} splits
    /// with between-class variance 50 · 25 · (40 − 0)² = 2.0e6, {0, 25}
    /// against {100} with 70 · 5 · (100 − 500/70)² = 3.02e6 (in values;
    /// bins scale both alike), so the threshold is the lower edge of the bin
    /// after 25's (bin 1024): 1025 · 100/4096.
    #[test]
    fn otsu_weighs_each_class_by_its_count() {
        let data: Vec<f32> = [(0.0, 50), (25.0, 20), (100.0, 5)]
            .into_iter()
            .flat_map(|(v, n)| std::iter::repeat_n(v, n))
            .collect();
        let t = Histogram::of(&volume(data)).otsu();
        let want = 1025.0 * 100.0 / BINS as f64;
        assert!((t - want).abs() < 1e-12, "{t}, want {want}");
    }

    /// 300 of 1000 voxels at the minimum, 1 just inside the lowest bin
    /// (within 1/4096 of the range), the rest above it: 0.301; a constant
    /// volume is all background.
    #[test]
    fn lowest_share_counts_the_lowest_bin() {
        let mut data = vec![0.0f32; 300];
        data.push(4096.0f32.recip() * 0.5 * 1000.0);
        data.extend((0..699).map(|i| 1.0 + i as f32));
        let h = Histogram::of(&volume(data));
        assert_eq!(h.hi, 699.0);
        assert!(
            (h.lowest_share() - 0.301).abs() < 1e-12,
            "{}",
            h.lowest_share()
        );
        assert_eq!(Histogram::of(&volume(vec![5.0; 10])).lowest_share(), 1.0);
    }
}
