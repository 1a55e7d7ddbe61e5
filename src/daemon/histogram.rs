//! A histogram of durations with fixed bucket bounds, counted lock-free
//! where the time is measured and read by `/metrics` in Prometheus's
//! exposition format (cumulative buckets, `_sum`, `_count`).

use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};

#[derive(Debug)]
pub struct Histogram {
    /// Upper bounds, seconds, increasing.
    bounds: Vec<f64>,
    /// Per bucket, not cumulative; the last one is above every bound.
    counts: Vec<AtomicU64>,
    sum_us: AtomicU64,
}

impl Default for Histogram {
    /// One bucket: a count and a sum.
    fn default() -> Histogram {
        Histogram::new(Vec::new())
    }
}

impl Histogram {
    pub fn new(bounds: Vec<f64>) -> Histogram {
        let counts = (0..=bounds.len()).map(|_| AtomicU64::new(0)).collect();
        Histogram {
            bounds,
            counts,
            sum_us: AtomicU64::new(0),
        }
    }

    /// Ten buckets a decade (the R10 series) from `lo` up to `hi` seconds:
    /// any quantile read from them is within 13 %.
    pub fn decades(lo: f64, hi: f64) -> Histogram {
        let (a, b) = (
            (lo.log10() * 10.0).round() as i32,
            (hi.log10() * 10.0).round() as i32,
        );
        let r10 = |k: i32| {
            let x = 10f64.powf(f64::from(k) / 10.0);
            // Three significant digits, as the series is written.
            let scale = 10f64.powi(2 - x.log10().floor() as i32);
            (x * scale).round() / scale
        };
        Histogram::new((a..=b).map(r10).collect())
    }

    pub fn observe(&self, seconds: f64) {
        let k = self
            .bounds
            .iter()
            .position(|b| seconds <= *b)
            .unwrap_or(self.bounds.len());
        self.counts[k].fetch_add(1, Ordering::Relaxed);
        self.sum_us
            .fetch_add((seconds * 1e6) as u64, Ordering::Relaxed);
    }

    pub fn count(&self) -> u64 {
        self.counts.iter().map(|c| c.load(Ordering::Relaxed)).sum()
    }

    /// `name`'s HELP, TYPE, buckets, sum and count.
    pub fn render(&self, name: &str, help: &str, out: &mut String) {
        let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} histogram");
        let mut cumulative = 0;
        for (bound, count) in self.bounds.iter().zip(&self.counts) {
            cumulative += count.load(Ordering::Relaxed);
            let _ = writeln!(out, "{name}_bucket{{le=\"{bound}\"}} {cumulative}");
        }
        let count = self.count();
        let sum = self.sum_us.load(Ordering::Relaxed) as f64 / 1e6;
        let _ = writeln!(
            out,
            "{name}_bucket{{le=\"+Inf\"}} {count}\n{name}_sum {sum}\n{name}_count {count}"
        );
    }
}

/// The `q` quantile of a histogram read back from its cumulative buckets
/// `(upper bound, count)`, interpolated within the bucket as Prometheus's
/// `histogram_quantile` does; None without observations.
pub fn quantile(buckets: &[(f64, u64)], q: f64) -> Option<f64> {
    let total = buckets.last()?.1;
    if total == 0 {
        return None;
    }
    let rank = q * total as f64;
    let mut below = (0.0, 0u64);
    for &(bound, cumulative) in buckets {
        if cumulative as f64 >= rank {
            if bound.is_infinite() {
                return Some(below.0);
            }
            let inside = (cumulative - below.1) as f64;
            let t = if inside > 0.0 {
                (rank - below.1 as f64) / inside
            } else {
                1.0
            };
            return Some(below.0 + t * (bound - below.0));
        }
        below = (bound, cumulative);
    }
    Some(below.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn r10_buckets_run_ten_a_decade() {
        let h = Histogram::decades(0.001, 0.01);
        assert_eq!(
            h.bounds,
            vec![
                0.001, 0.00126, 0.00158, 0.002, 0.00251, 0.00316, 0.00398, 0.00501, 0.00631,
                0.00794, 0.01
            ]
        );
    }

    #[test]
    fn what_is_observed_reads_back_as_prometheus_buckets_and_quantiles() {
        let h = Histogram::new(vec![0.1, 0.2, 0.5]);
        for s in [0.05, 0.15, 0.15, 0.3, 9.0] {
            h.observe(s);
        }
        let mut out = String::new();
        h.render("x_seconds", "X.", &mut out);
        assert!(out.contains("x_seconds_bucket{le=\"0.1\"} 1\nx_seconds_bucket{le=\"0.2\"} 3\nx_seconds_bucket{le=\"0.5\"} 4\nx_seconds_bucket{le=\"+Inf\"} 5\n"));
        assert!(out.contains("x_seconds_count 5\n"));
        let buckets = [(0.1, 1), (0.2, 3), (0.5, 4), (f64::INFINITY, 5)];
        // The median, 2.5 of 5, lies three quarters into (0.1, 0.2].
        assert!((quantile(&buckets, 0.5).unwrap() - 0.175).abs() < 1e-12);
        // Past the last bound: the last bound is all that is known.
        assert_eq!(quantile(&buckets, 0.99), Some(0.5));
        assert_eq!(quantile(&[(0.1, 0), (f64::INFINITY, 0)], 0.5), None);
    }
}
