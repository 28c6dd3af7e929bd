//! Per-tick latency histogram (sensor packet in → torque packet out): fixed bins, no heap after
//! construction, summarised at exit.

/// Bin width (ns).
pub const BIN_NS: u64 = 2_000;
/// Number of bins (the last one collects everything ≥ (BINS − 1) · BIN_NS = 4 ms).
pub const BINS: usize = 2001;

/// The histogram (counts per 2 µs bin, exact max and count).
#[derive(Clone, Copy, Debug)]
pub struct Histogram {
    /// Counts per bin.
    pub counts: [u32; BINS],
    /// Samples.
    pub n: u64,
    /// Largest sample (ns).
    pub max_ns: u64,
    /// Samples above the deadline.
    pub misses: u64,
    /// The deadline (ns).
    pub deadline_ns: u64,
}

/// Quantiles of a histogram (µs; bin upper edges, so ≤ 2 µs pessimistic).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Samples.
    pub n: u64,
    /// Median (µs).
    pub median_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Largest (µs).
    pub max_us: f64,
    /// Ticks over the deadline.
    pub deadline_misses: u64,
    /// The deadline (µs).
    pub deadline_us: f64,
}

impl Histogram {
    /// An empty histogram with a deadline (ns).
    pub fn new(deadline_ns: u64) -> Self {
        Self { counts: [0; BINS], n: 0, max_ns: 0, misses: 0, deadline_ns }
    }

    /// Adds one sample (ns).
    pub fn record(&mut self, ns: u64) {
        let bin = ((ns / BIN_NS) as usize).min(BINS - 1);
        self.counts[bin] = self.counts[bin].saturating_add(1);
        self.n += 1;
        self.max_ns = self.max_ns.max(ns);
        if ns > self.deadline_ns {
            self.misses += 1;
        }
    }

    fn quantile_us(&self, p: f64) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let target = ((p * self.n as f64).ceil() as u64).max(1);
        let mut acc = 0u64;
        for (i, &c) in self.counts.iter().enumerate() {
            acc += u64::from(c);
            if acc >= target {
                let edge = ((i as u64 + 1) * BIN_NS).min(self.max_ns.max(BIN_NS));
                return edge as f64 / 1000.0;
            }
        }
        self.max_ns as f64 / 1000.0
    }

    /// Median, p99, p99.9, max and misses.
    pub fn summary(&self) -> Summary {
        Summary {
            n: self.n,
            median_us: self.quantile_us(0.5),
            p99_us: self.quantile_us(0.99),
            p999_us: self.quantile_us(0.999),
            max_us: self.max_ns as f64 / 1000.0,
            deadline_misses: self.misses,
            deadline_us: self.deadline_ns as f64 / 1000.0,
        }
    }
}
