//! Metrics of chapters 4 and 5 computed from the flight log.

use serde::{Deserialize, Serialize};

/// `{mean, median, p99, max}` of a sample set (DESIGN §8 timing fields,
/// plus the median the speed goals are stated in).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Arithmetic mean.
    pub mean: f64,
    /// Median (nearest rank; absent in files written before it was added).
    #[serde(default)]
    pub median: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Stats of `values` (non-finite values ignored; all zero when empty).
    pub fn of(values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        Self {
            mean,
            median: percentile_sorted(&v, 0.5),
            p99: percentile_sorted(&v, 0.99),
            max: v[v.len() - 1],
        }
    }
}

/// Nearest-rank percentile `q ∈ [0, 1]` of sorted, non-empty `v`.
pub fn percentile_sorted(v: &[f64], q: f64) -> f64 {
    let rank = (q * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// Median of `values` (NaN-free), 0 when empty.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    percentile_sorted(&v, 0.5)
}

/// Length of a polyline (m).
pub fn path_length(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| {
            ((w[1][0] - w[0][0]).powi(2)
                + (w[1][1] - w[0][1]).powi(2)
                + (w[1][2] - w[0][2]).powi(2))
            .sqrt()
        })
        .sum()
}

/// Distance of `p` from the line through `a` and `b` in the XY plane (m):
/// the lateral deviation of chapter 5's δ_t.
pub fn lateral_deviation(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 1e-12 {
        return ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2)).sqrt();
    }
    ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len
}

/// Chapter 5's per-step averages: δ_t (lateral deviation of the formation
/// centre from the start–goal line), δ_s (|s − s_pref|), δ_r (|θ|), each
/// averaged over the (group, step) rows given as `(centre, size, rotation)`.
pub fn deltas(
    rows: &[([f64; 3], f64, f64)],
    start: [f64; 3],
    goal: [f64; 3],
    s_pref: f64,
) -> (f64, f64, f64) {
    if rows.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    let n = rows.len() as f64;
    let dt = rows
        .iter()
        .map(|(c, _, _)| lateral_deviation(*c, start, goal))
        .sum::<f64>()
        / n;
    let ds = rows.iter().map(|(_, s, _)| (s - s_pref).abs()).sum::<f64>() / n;
    let dr = rows.iter().map(|(_, _, r)| r.abs()).sum::<f64>() / n;
    (dt, ds, dr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_one_to_hundred() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = Stats::of(&v);
        assert_eq!(s.mean, 50.5);
        assert_eq!(s.p99, 99.0);
        assert_eq!(s.max, 100.0);
        assert_eq!(median(&v), 50.0);
        assert_eq!(s.median, 50.0);
        assert_eq!(Stats::of(&[]), Stats::default());
    }

    #[test]
    fn path_and_deviation() {
        assert_eq!(
            path_length(&[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 2.0]]),
            7.0
        );
        assert_eq!(
            lateral_deviation([3.0, 7.0, 1.0], [0.0, 0.0, 0.0], [0.0, 10.0, 0.0]),
            3.0
        );
        let (dt, ds, dr) = deltas(
            &[([1.0, 5.0, 0.0], 1.2, -0.2), ([-3.0, 6.0, 0.0], 1.4, 0.0)],
            [0.0, 0.0, 0.0],
            [0.0, 9.0, 0.0],
            1.4,
        );
        assert!((dt - 2.0).abs() < 1e-12 && (ds - 0.1).abs() < 1e-12 && (dr - 0.1).abs() < 1e-12);
    }
}
