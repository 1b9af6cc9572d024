//! Latency histograms for profiling runs: spans between trail stages, or between a sample's
//! publication and its use, summarised as percentiles when a process stops.

use core::fmt;
use hdrhistogram::Histogram;

/// Largest span recorded, ns (10 s); longer spans are clamped to it.
const MAX_NS: u64 = 10_000_000_000;

/// One latency series.
pub struct LatencyReport {
    name: &'static str,
    histogram: Histogram<u64>,
}

impl fmt::Debug for LatencyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "LatencyReport({self})")
    }
}

impl LatencyReport {
    /// An empty series named `name`. Allocates its buckets here, never when recording.
    pub fn new(name: &'static str) -> Self {
        let histogram =
            Histogram::new_with_bounds(1, MAX_NS, 3).expect("static histogram bounds are valid");
        Self { name, histogram }
    }

    /// Records a span, ns (clamped to 1 ns ..= 10 s).
    pub fn record(&mut self, span_ns: u64) {
        self.histogram.saturating_record(span_ns.clamp(1, MAX_NS));
    }

    /// Records `now - then` if `then` is a stamp (non-zero and not in the future).
    pub fn record_since(&mut self, then_ns: u64, now_ns: u64) {
        if then_ns != 0 && now_ns >= then_ns {
            self.record(now_ns - then_ns);
        }
    }

    /// Spans recorded.
    pub fn count(&self) -> u64 {
        self.histogram.len()
    }

    /// The span at `quantile` (0..=1), ns.
    pub fn quantile_ns(&self, quantile: f64) -> u64 {
        self.histogram.value_at_quantile(quantile)
    }

    /// The longest span, ns.
    pub fn max_ns(&self) -> u64 {
        self.histogram.max()
    }

    /// count, p50_us, p99_us, p999_us and max_us as a JSON object.
    pub fn summary_json(&self) -> serde_json::Value {
        let us = |ns: u64| ns as f64 / 1000.0;
        serde_json::json!({
            "count": self.count(),
            "p50_us": us(self.quantile_ns(0.5)),
            "p99_us": us(self.quantile_ns(0.99)),
            "p999_us": us(self.quantile_ns(0.999)),
            "max_us": us(self.max_ns()),
        })
    }

    /// Counts in consecutive buckets `width_ns` wide from 0 up to the longest span:
    /// (bucket start, ns; count). Allocates: for reports, never on a real-time path.
    pub fn buckets(&self, width_ns: u64) -> Vec<(u64, u64)> {
        let width = width_ns.max(1);
        self.histogram
            .iter_linear(width)
            .enumerate()
            .map(|(k, v)| (k as u64 * width, v.count_since_last_iteration()))
            .collect()
    }
}

impl fmt::Display for LatencyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.count() == 0 {
            return write!(f, "{}: no samples", self.name);
        }
        let us = |ns: u64| ns as f64 / 1000.0;
        write!(
            f,
            "{}: n={} p50={:.1}us p99={:.1}us p99.9={:.1}us max={:.1}us",
            self.name,
            self.count(),
            us(self.quantile_ns(0.5)),
            us(self.quantile_ns(0.99)),
            us(self.quantile_ns(0.999)),
            us(self.histogram.max())
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_series() {
        let mut r = LatencyReport::new("span");
        assert_eq!(r.to_string(), "span: no samples");
        for ns in 1..=1000u64 {
            r.record(ns * 1000);
        }
        r.record_since(0, 5);
        r.record_since(10, 5);
        assert_eq!(r.count(), 1000);
        let p50 = r.quantile_ns(0.5);
        assert!((499_000..=501_000).contains(&p50), "{p50}");
        assert!(r.to_string().starts_with("span: n=1000 p50=50"), "{r}");
        let buckets = r.buckets(100_000);
        assert_eq!(buckets.iter().map(|b| b.1).sum::<u64>(), 1000);
        assert_eq!(buckets[0].0, 0);
        assert_eq!(buckets[1].0, 100_000);
        assert!((99..=101).contains(&buckets[3].1), "{buckets:?}");
    }
}
