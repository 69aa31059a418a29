//! Incremental min/max decimation of a growing trace for the live plots: each line of each run
//! keeps the minimum and maximum of every chunk of rows already seen, and a new frame only
//! summarises the rows that arrived since the last one (when the chunks outnumber what the
//! plot's width can show, neighbours are merged and the chunk doubles). A frame's cost no longer
//! grows with the history, and peaks survive as in [`super::plots::decimate`].

use sim_core::trace::TraceRow;

/// The minimum and maximum of one chunk, as (time, value), in the order they occur.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Chunk {
    lo: (f64, f64),
    hi: (f64, f64),
    /// Index of the row of `lo` is before that of `hi`.
    lo_first: bool,
}

impl Chunk {
    fn of(rows: &[TraceRow], start: usize, end: usize, value: &impl Fn(usize) -> f64) -> Self {
        let (mut lo, mut hi) = (start, start);
        let (mut vlo, mut vhi) = (value(start), value(start));
        for k in start + 1..end {
            let v = value(k);
            if v < vlo {
                (lo, vlo) = (k, v);
            }
            if v > vhi {
                (hi, vhi) = (k, v);
            }
        }
        Self {
            lo: (rows[lo].time_s, vlo),
            hi: (rows[hi].time_s, vhi),
            lo_first: lo <= hi,
        }
    }

    fn merge(a: Self, b: Self) -> Self {
        let lo = if b.lo.1 < a.lo.1 { b.lo } else { a.lo };
        let hi = if b.hi.1 > a.hi.1 { b.hi } else { a.hi };
        Self {
            lo,
            hi,
            lo_first: lo.0 <= hi.0,
        }
    }

    fn push_points(&self, out: &mut Vec<[f64; 2]>) {
        let (a, b) = if self.lo_first {
            (self.lo, self.hi)
        } else {
            (self.hi, self.lo)
        };
        out.push([a.0, a.1]);
        if a != b {
            out.push([b.0, b.1]);
        }
    }
}

/// One line's summaries.
#[derive(Debug, Default)]
pub struct LineCache {
    /// Rows per chunk (a power of two).
    chunk: usize,
    chunks: Vec<Chunk>,
    /// Rows summarised (a multiple of `chunk`).
    rows_done: usize,
}

impl LineCache {
    /// The points to draw for `rows` (the same trace, grown or not since the last call): at
    /// most about `4 * buckets + 2`, the min and max of each chunk and of the rows after them.
    pub fn points(&mut self, rows: &[TraceRow], buckets: usize, value: impl Fn(usize) -> f64) -> Vec<[f64; 2]> {
        let max_chunks = 2 * buckets.max(1);
        if rows.len() <= 2 * max_chunks {
            *self = Self::default();
            return rows.iter().enumerate().map(|(k, r)| [r.time_s, value(k)]).collect();
        }
        // Rebuilt when the trace is not the one summarised (shorter: a new run), or when the
        // plot grew so wide that the chunks are far coarser than it can show.
        if self.chunk == 0 || rows.len() < self.rows_done || (self.chunk > 1 && self.chunks.len() < max_chunks / 4) {
            *self = Self {
                chunk: (rows.len() / max_chunks).max(1).next_power_of_two(),
                ..Self::default()
            };
        }
        while self.rows_done + self.chunk <= rows.len() {
            let start = self.rows_done;
            self.chunks.push(Chunk::of(rows, start, start + self.chunk, &value));
            self.rows_done += self.chunk;
            if self.chunks.len() > max_chunks {
                self.coarsen();
            }
        }
        let mut out = Vec::with_capacity(2 * self.chunks.len() + 2);
        for c in &self.chunks {
            c.push_points(&mut out);
        }
        if self.rows_done < rows.len() {
            Chunk::of(rows, self.rows_done, rows.len(), &value).push_points(&mut out);
        }
        out
    }

    /// Merges neighbouring chunks: the chunk doubles (an odd last one is summarised again).
    fn coarsen(&mut self) {
        if self.chunks.len() % 2 == 1 {
            self.chunks.pop();
            self.rows_done -= self.chunk;
        }
        self.chunks = self.chunks.chunks(2).map(|p| Chunk::merge(p[0], p[1])).collect();
        self.chunk *= 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> Vec<TraceRow> {
        (0..n)
            .map(|i| TraceRow {
                time_s: i as f64 * 1e-3,
                force_n: if i == 77_777 { 99.0 } else { (i as f64 * 0.01).sin() },
                ..TraceRow::default()
            })
            .collect()
    }

    /// Growing a trace frame by frame gives bounded, time-ordered points with every peak, and
    /// the same extremes as summarising the whole trace at once.
    #[test]
    fn incremental_points_keep_the_peaks_and_match_a_rebuild() {
        let all = rows(200_000);
        let mut cache = LineCache::default();
        let mut n = 0;
        let mut last = Vec::new();
        while n < all.len() {
            n = (n + 1_733).min(all.len());
            last = cache.points(&all[..n], 400, |k| all[k].force_n);
            assert!(last.len() <= 4 * 400 + 2, "{} points at {n} rows", last.len());
            assert!(last.windows(2).all(|w| w[0][0] <= w[1][0]), "time order at {n} rows");
        }
        assert!(last.iter().any(|p| p[1] == 99.0), "the spike survives");
        let fresh = LineCache::default().points(&all, 400, |k| all[k].force_n);
        let extremes = |p: &[[f64; 2]]| {
            p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q[1]), hi.max(q[1]))
            })
        };
        assert_eq!(extremes(&last), extremes(&fresh));
        assert!(
            last.last().unwrap()[0] > all[all.len() - 2000].time_s,
            "the newest rows are drawn"
        );
        // A shorter trace (a reset) is summarised from scratch.
        let short = cache.points(&all[..5000], 400, |k| all[k].force_n + 1.0);
        assert!(short.iter().all(|p| p[0] <= all[4999].time_s));
        assert!(short.iter().all(|p| p[1] >= -1e-12), "values of the new line (sin + 1)");
    }

    /// A short trace is drawn as it is.
    #[test]
    fn a_short_trace_is_not_decimated() {
        let r = rows(1000);
        assert_eq!(LineCache::default().points(&r, 400, |k| r[k].force_n).len(), 1000);
    }
}
