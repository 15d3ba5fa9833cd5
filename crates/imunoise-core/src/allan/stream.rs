//! The Allan variance of a log too long to hold in memory, in two passes.
//!
//! Pass 1 ([`Scan`]) reads the rate samples once, chunk by chunk, and keeps
//! one number per part of [`phase::PART`] samples: the part's sum. That
//! fixes the mean and every part's starting phase exactly as
//! [`phase::integrate_rate`] does in memory. Pass 2 ([`Sweep`]) reads the
//! samples again, rebuilds the phase part by part (the same operations
//! in the same order, so the same numbers), and feeds it through a window
//! that keeps only the last `d * m_max + 1` phase values, running the
//! kernels on each new stretch. Memory is that window plus one block per
//! channel, whatever the length of the log; the result equals the
//! in-memory one but for the order of the final additions (1e-13
//! relative).
//!
//! Kinds: `overlapping`, `standard`, `hadamard`, `overlapping_hadamard`,
//! and `modified` and `time`: their sum over a sliding window of `m`
//! second differences needs `3 m` phase values, and is computed as in
//! memory (the window slid by one third difference, recomputed from its
//! definition every `4 m` terms, the squares summed in blocks), so it
//! equals the in-memory result to the last bit but for the final
//! additions. The total variance is the overlapping sum over the middle
//! points plus the reflected ends, from the first `2 m_max + 1` phase
//! values (kept) and the last (still in the window at the end). The
//! noise type of each tau is identified on the way, from the phase at
//! multiples of `m`, with shifted running sums.

use super::kernels::{normaliser, total_edges, BLOCK as TERMS_BLOCK};
use super::phase::{lane_sum, PART};
use super::{edf_for, noise_id, Kind, Point};
use crate::sum::Neumaier;
use crate::Error;

/// Newest phase points one parallel task of [`Sweep::run_overlapping`] covers.
const TASK: usize = 1 << 16;
/// Newest points swept for every factor before moving on, so that the
/// stretches of all factors are read while in cache (as the in-memory
/// fused kernel does: on an octave grid `x[g - 2m]` is the next factor's
/// `x[g - m']`).
const TILE: usize = 1 << 10;

/// Pass 1: part sums of the rate, its mean and the first non-finite sample.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    shift: Option<f64>,
    parts: Vec<f64>,
    pending: Vec<f64>,
    n: usize,
}

impl Scan {
    /// Adds the next chunk of rate samples.
    pub fn push(&mut self, chunk: &[f64]) -> Result<(), Error> {
        if let Some(i) = chunk.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                index: self.n + i,
                value: chunk[i],
            });
        }
        let shift = *self
            .shift
            .get_or_insert(chunk.first().copied().unwrap_or(0.0));
        for &v in chunk {
            self.pending.push(v);
            if self.pending.len() == PART {
                self.parts.push(lane_sum(&self.pending, |v| v - shift));
                self.pending.clear();
            }
        }
        self.n += chunk.len();
        Ok(())
    }

    /// Samples seen so far.
    #[must_use]
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no sample was seen.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The mean and each part's starting phase, for [`Sweep`].
    #[must_use]
    pub fn finish(mut self) -> Phase {
        let shift = self.shift.unwrap_or(0.0);
        if !self.pending.is_empty() {
            self.parts.push(lane_sum(&self.pending, |v| v - shift));
        }
        let excess = if self.n == 0 {
            0.0
        } else {
            crate::sum::sum(self.parts.iter().copied()) / self.n as f64
        };
        let mut start = Vec::with_capacity(self.parts.len());
        let mut acc = Neumaier::default();
        for (k, p) in self.parts.iter().enumerate() {
            start.push(acc.value());
            let len = PART.min(self.n - k * PART) as f64;
            acc.add(p - len * excess);
        }
        Phase {
            mean: shift + excess,
            start,
            n: self.n,
        }
    }
}

/// What pass 1 learnt: enough to rebuild the phase part by part.
#[derive(Debug, Clone)]
pub struct Phase {
    mean: f64,
    start: Vec<f64>,
    n: usize,
}

impl Phase {
    /// Number of rate samples (the phase has one more point).
    #[must_use]
    pub fn samples(&self) -> usize {
        self.n
    }
}

/// Streamed lag-1 autocorrelation sums of one differencing level.
#[derive(Debug, Clone, Default)]
struct Lag1 {
    /// The first value pushed (the shift), once `count > 0`.
    shift: f64,
    count: usize,
    sum: f64,
    sq: f64,
    cross: f64,
    first: f64,
    last: f64,
}

impl Lag1 {
    fn push(&mut self, u: f64) {
        if self.count == 0 {
            self.shift = u;
        }
        let v = u - self.shift;
        if self.count > 0 {
            self.cross += self.last * v;
        } else {
            self.first = v;
        }
        self.sum += v;
        self.sq += v * v;
        self.last = v;
        self.count += 1;
    }

    /// r1 with the mean removed, from the shifted sums.
    fn r1(&self) -> f64 {
        let n = self.count as f64;
        let mu = self.sum / n;
        let den = self.sq - n * mu * mu;
        let num = self.cross - mu * (2.0 * self.sum - self.first - self.last) + (n - 1.0) * mu * mu;
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }
}

/// Noise identification of one factor, streamed (see [`noise_id`]).
#[derive(Debug, Clone, Default)]
struct NoiseStream {
    /// The last phase values at multiples of m: x_{(k-3)m} .. x_{km}
    /// (the first `len`, oldest first).
    hist: [f64; 4],
    len: usize,
    levels: [Lag1; 3],
}

impl NoiseStream {
    fn push(&mut self, x: f64) {
        if self.len < 4 {
            self.hist[self.len] = x;
            self.len += 1;
        } else {
            self.hist = [self.hist[1], self.hist[2], self.hist[3], x];
        }
        let h = &self.hist[..self.len];
        let k = h.len();
        if k >= 2 {
            self.levels[0].push(h[k - 1] - h[k - 2]);
        }
        if k >= 3 {
            self.levels[1].push(h[k - 1] - 2.0 * h[k - 2] + h[k - 3]);
        }
        if k >= 4 {
            self.levels[2].push(h[k - 1] - 3.0 * h[k - 2] + 3.0 * h[k - 3] - h[k - 4]);
        }
    }

    fn alpha(&self) -> Option<i32> {
        if self.levels[0].count < noise_id::MIN_POINTS {
            return None;
        }
        for (d, level) in self.levels.iter().enumerate() {
            let r1 = level.r1();
            let delta = r1 / (1.0 + r1);
            if delta < 0.25 || d >= noise_id::D_MAX {
                return Some((-(2.0 * delta).round_ties_even() - 2.0 * d as f64) as i32);
            }
        }
        None
    }
}

/// The modified variance's running state at one factor (see [`Sweep::run_modified`]).
#[derive(Debug, Clone, Default)]
struct Sliding {
    /// The window sum of `m` second differences at the current term.
    window: Neumaier,
    /// Squares of the current block of terms.
    block: f64,
    /// Blocks summed so far.
    total: Neumaier,
    /// The next term to take.
    next: usize,
}

/// Phase values a kind's terms span, in units of `m` (plus one).
fn span(kind: Kind) -> usize {
    match kind {
        Kind::Modified | Kind::Time => 3,
        _ => kind.difference_order() as usize,
    }
}

/// Pass 2: the phase rebuilt and swept through a bounded window.
#[derive(Debug, Clone)]
pub struct Sweep {
    phase: Phase,
    kind: Kind,
    ms: Vec<usize>,
    terms: Vec<usize>,
    /// The next term start of each factor (non-overlapping kinds).
    next: Vec<usize>,
    sums: Vec<Neumaier>,
    noise: Vec<NoiseStream>,
    next_noise: Vec<usize>,
    sliding: Vec<Sliding>,
    /// The first phase values (the total variance's left reflection), up to `head_len`.
    head: Vec<f64>,
    head_len: usize,
    /// Ring of the last `capacity` phase values: global index g at g % capacity.
    ring: Vec<f64>,
    capacity: usize,
    /// Phase values written so far (the global index of the next one).
    end: usize,
    /// `end` when the kernels last ran.
    ran: usize,
    pending: Vec<f64>,
    seen: usize,
}

/// Phase values the kernels wait for between runs: large runs keep the
/// per-run cost (one call per factor) negligible.
const RUN: usize = 1 << 20;

impl Sweep {
    /// A sweep of `kind` at the factors `ms` (those without terms for the
    /// log's length are dropped); `max_window` bounds the phase values
    /// kept, and a factor needing more is an error that says so.
    pub fn new(phase: Phase, kind: Kind, ms: &[usize], max_window: usize) -> Result<Sweep, Error> {
        let n_phase = phase.n + 1;
        let mut ms: Vec<usize> = ms
            .iter()
            .copied()
            .filter(|&m| kind.terms(n_phase, m).is_some())
            .collect();
        ms.sort_unstable();
        ms.dedup();
        if ms.is_empty() {
            return Err(Error::TooShort {
                samples: phase.n,
                needed: 3,
                what: format!("the {} variance at the shortest tau asked for", kind.name()),
            });
        }
        let keep = span(kind) * ms[ms.len() - 1] + 1;
        if keep > max_window {
            return Err(Error::InvalidParameter(format!(
                "averaging factor {} needs a window of {keep} phase values, beyond the {} \
                 allowed; drop the longest taus or allow more memory",
                ms[ms.len() - 1],
                max_window
            )));
        }
        let terms = ms
            .iter()
            .map(|&m| kind.terms(n_phase, m).unwrap_or(0))
            .collect();
        let count = ms.len();
        Ok(Sweep {
            phase,
            kind,
            ms,
            terms,
            next: vec![0; count],
            sums: vec![Neumaier::default(); count],
            noise: vec![NoiseStream::default(); count],
            next_noise: vec![0; count],
            sliding: vec![Sliding::default(); count],
            head: vec![0.0],
            head_len: if kind == Kind::Total {
                keep.min(n_phase)
            } else {
                1
            },
            ring: vec![0.0; (keep + RUN).min(n_phase)],
            capacity: (keep + RUN).min(n_phase),
            end: 1, // x_0 = 0 is already in place
            ran: 0,
            pending: Vec::with_capacity(PART),
            seen: 0,
        })
    }

    /// Adds the next chunk of rate samples (the same samples, in the same
    /// order, as pass 1 saw).
    pub fn push(&mut self, chunk: &[f64]) -> Result<(), Error> {
        for &v in chunk {
            self.pending.push(v);
            if self.pending.len() == PART {
                self.block()?;
            }
        }
        Ok(())
    }

    /// Integrates the pending part into the window and runs the kernels.
    fn block(&mut self) -> Result<(), Error> {
        let b = self.seen / PART;
        let base = *self.phase.start.get(b).ok_or_else(|| {
            Error::InvalidParameter(
                "pass 2 was given more samples than pass 1; feed both the same log".into(),
            )
        })?;
        let mean = self.phase.mean;
        let mut local = 0.0;
        let c = self.capacity;
        let mut pos = self.end % c;
        for v in &self.pending {
            local += v - mean;
            self.ring[pos] = base + local;
            pos += 1;
            if pos == c {
                pos = 0;
            }
        }
        let wanted = self.head_len.saturating_sub(self.head.len());
        if wanted > 0 {
            // The phase just written, again: the first values of the log.
            let mut local = 0.0;
            for v in self.pending.iter().take(wanted) {
                local += v - mean;
                self.head.push(base + local);
            }
        }
        self.end += self.pending.len();
        self.seen += self.pending.len();
        self.pending.clear();
        if self.end - self.ran >= RUN {
            self.run();
        }
        Ok(())
    }

    /// `f(slices)` over global term starts `lo .. hi`, with one slice per
    /// offset in `offsets`, cut where any of them wraps around the ring.
    fn pieces(&self, lo: usize, hi: usize, offsets: &[usize], f: &mut dyn FnMut(&[&[f64]])) {
        let c = self.capacity;
        let mut cur = lo;
        while cur < hi {
            let step = offsets
                .iter()
                .map(|o| c - (cur + o) % c)
                .fold(hi - cur, usize::min);
            let slices: Vec<&[f64]> = offsets
                .iter()
                .map(|o| {
                    let p = (cur + o) % c;
                    &self.ring[p..p + step]
                })
                .collect();
            f(&slices);
            cur += step;
        }
    }

    /// Kernels over every term whose points are all written: the
    /// overlapping kinds all factors at once ([`Sweep::run_overlapping`]),
    /// the others factor by factor; then the noise identification.
    fn run(&mut self) {
        let end = self.end;
        let d = self.kind.difference_order() as usize;
        let overlapping = matches!(
            self.kind,
            Kind::Overlapping | Kind::OverlappingHadamard | Kind::Total
        );
        if overlapping {
            self.run_overlapping(end);
        }
        for (j, &m) in self.ms.clone().iter().enumerate() {
            let ready = end.saturating_sub(d * m);
            if matches!(self.kind, Kind::Modified | Kind::Time) {
                self.run_modified(j, m, end);
            } else if !overlapping {
                let hi = ready.min(self.terms[j] * m);
                let mut i = self.next[j];
                let c = self.capacity;
                while i < hi {
                    let at = |k: usize| self.ring[(i + k * m) % c];
                    let v = if d == 2 {
                        at(2) - 2.0 * at(1) + at(0)
                    } else {
                        at(3) - 3.0 * at(2) + 3.0 * at(1) - at(0)
                    };
                    self.sums[j].add(v * v);
                    i += m;
                }
                self.next[j] = i;
            }
        }
        self.identify(end);
        self.ran = end;
    }

    /// Noise identification: each factor's phase values at multiples of
    /// its `m` written before `end`.
    fn identify(&mut self, end: usize) {
        let (ring, c) = (&self.ring, self.capacity);
        for ((noise, next), &m) in self
            .noise
            .iter_mut()
            .zip(&mut self.next_noise)
            .zip(&self.ms)
        {
            let mut g = *next;
            let mut pos = g % c;
            while g < end {
                noise.push(ring[pos]);
                g += m;
                pos += m; // m < c: the window holds 2 m + 1 values at least
                if pos >= c {
                    pos -= c;
                }
            }
            *next = g;
        }
    }

    /// The overlapping kinds' terms (the total variance's middle) whose
    /// newest point `g = i + d m` was written since the last run
    /// (`ran .. end`): `sum (d-th difference)^2` of `x[g - d m], .., x[g]`,
    /// every factor tile by tile, tasks of [`TASK`] points in parallel,
    /// their sums added in order (the same result whatever the threads).
    fn run_overlapping(&mut self, end: usize) {
        use rayon::prelude::*;
        let d = self.kind.difference_order() as usize;
        let (ring, c, ms) = (&self.ring, self.capacity, &self.ms);
        // The stretch of `len` ring values from global index `at`, copied
        // into `buf` where it wraps around the end of the ring.
        let stretch = |at: usize, len: usize, buf: &mut Vec<f64>| -> (usize, bool) {
            let p = at % c;
            if p + len <= c {
                return (p, false);
            }
            buf.clear();
            buf.extend_from_slice(&ring[p..]);
            buf.extend_from_slice(&ring[..len - (c - p)]);
            (0, true)
        };
        let starts: Vec<usize> = (self.ran..end).step_by(TASK).collect();
        let partial: Vec<Vec<f64>> = starts
            .par_iter()
            .map(|&t0| {
                let t1 = (t0 + TASK).min(end);
                let mut out = vec![0.0; ms.len()];
                let mut bufs: [Vec<f64>; 4] = Default::default();
                let mut g0 = t0;
                while g0 < t1 {
                    let g1 = (g0 + TILE).min(t1);
                    for (j, &m) in ms.iter().enumerate() {
                        let lo = g0.max(d * m);
                        if lo >= g1 {
                            continue;
                        }
                        let len = g1 - lo;
                        let mut at = [(0, false); 4];
                        for (k, slot) in at.iter_mut().enumerate().take(d + 1) {
                            *slot = stretch(lo - (d - k) * m, len, &mut bufs[k]);
                        }
                        let x: Vec<&[f64]> = at
                            .iter()
                            .take(d + 1)
                            .enumerate()
                            .map(|(k, &(p, copied))| {
                                if copied {
                                    &bufs[k][..len]
                                } else {
                                    &ring[p..p + len]
                                }
                            })
                            .collect();
                        out[j] += if d == 2 {
                            super::simd::dispatch_second(x[0], x[1], x[2])
                        } else {
                            super::simd::dispatch_third(x[0], x[1], x[2], x[3])
                        };
                    }
                    g0 = g1;
                }
                out
            })
            .collect();
        for (j, sum) in self.sums.iter_mut().enumerate() {
            let mut total = Neumaier::default();
            for p in &partial {
                total.add(p[j]);
            }
            sum.add(total.value());
        }
    }

    /// The modified variance's terms at factor `m` (index `j`) whose phase
    /// values are all written (before `end`): term `t` is the square of
    /// `w_t = sum_{i=t}^{t+m-1} (x_{i+2m} - 2 x_{i+m} + x_i)`, with
    /// `w_t = w_{t-1} + (x_{t-1+3m} - 3 x_{t-1+2m} + 3 x_{t-1+m} - x_{t-1})`
    /// but for `t` a multiple of `4 m`, where it is summed afresh: the
    /// operations of the in-memory kernel, in its order.
    fn run_modified(&mut self, j: usize, m: usize, end: usize) {
        let ready = (end + 1).saturating_sub(3 * m).min(self.terms[j]);
        let mut st = std::mem::take(&mut self.sliding[j]);
        let c = self.capacity;
        let ring = &self.ring;
        let afresh = |t: usize| {
            let mut w = Neumaier::default();
            for i in t..t + m {
                w.add(ring[(i + 2 * m) % c] - 2.0 * ring[(i + m) % c] + ring[i % c]);
            }
            w
        };
        let refresh = 4 * m;
        let take = |st: &mut Sliding, t: usize, slide: Option<f64>| {
            match slide {
                Some(v) if !t.is_multiple_of(refresh) => st.window.add(v),
                _ => st.window = afresh(t),
            }
            let w = st.window.value();
            st.block += w * w;
            if t % TERMS_BLOCK == TERMS_BLOCK - 1 {
                st.total.add(st.block);
                st.block = 0.0;
            }
            st.next = t + 1;
        };
        if st.next == 0 && ready > 0 {
            take(&mut st, 0, None);
        }
        // Terms t >= 1 slide by the third difference at k = t - 1.
        let lo = st.next.saturating_sub(1);
        let hi = ready.saturating_sub(1).max(lo);
        self.pieces(lo, hi, &[0, m, 2 * m, 3 * m], &mut |sl| {
            let (x0, x1, x2, x3) = (sl[0], sl[1], sl[2], sl[3]);
            for q in 0..x0.len() {
                let v = x3[q] - 3.0 * x2[q] + 3.0 * x1[q] - x0[q];
                let t = st.next;
                take(&mut st, t, Some(v));
            }
        });
        self.sliding[j] = st;
    }

    /// The variance at every factor; `noise` fixes the EDF's noise type, or
    /// identifies it (None); `edf` whether to compute the EDF at all.
    pub fn finish(mut self, rate: f64, noise: Option<i32>, edf: bool) -> Result<Vec<Point>, Error> {
        if !self.pending.is_empty() {
            self.block()?;
        }
        self.run();
        if self.seen != self.phase.n {
            return Err(Error::InvalidParameter(format!(
                "pass 2 saw {} samples, pass 1 {}; feed both the same log",
                self.seen, self.phase.n
            )));
        }
        if matches!(self.kind, Kind::Modified | Kind::Time) {
            for (sum, st) in self.sums.iter_mut().zip(&self.sliding) {
                *sum = st.total;
                sum.add(st.block);
            }
        }
        let n_phase = self.phase.n + 1;
        let tau0 = 1.0 / rate;
        let d = self.kind.difference_order() as i32;
        let mut last = 0;
        Ok(self
            .ms
            .iter()
            .enumerate()
            .map(|(j, &m)| {
                let n = self.terms[j];
                let mean_square = if self.kind == Kind::Total {
                    let (head, ring, c) = (&self.head, &self.ring, self.capacity);
                    let x = |i: usize| if i < head.len() { head[i] } else { ring[i % c] };
                    total_edges(n_phase, m, self.sums[j].value(), x)
                } else {
                    self.sums[j].value() / n as f64
                };
                let mut var = mean_square / normaliser(self.kind, m);
                if self.kind == Kind::Time {
                    let tau = m as f64 * tau0;
                    var *= tau * tau / 3.0;
                }
                let alpha = edf.then(|| {
                    let a = noise.or_else(|| self.noise[j].alpha()).unwrap_or(last);
                    last = a;
                    a.clamp(2 - 2 * d, 2)
                });
                Point {
                    m,
                    tau: m as f64 * tau0,
                    n,
                    var,
                    alpha,
                    edf: alpha.and_then(|a| edf_for(self.kind, a, m, n_phase)),
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allan::phase::BLOCK;
    use crate::allan::{analyze, Input, NoiseChoice, Options};
    use ndarray::Array1;

    fn series(n: usize) -> Vec<f64> {
        let mut s: u64 = 7;
        let mut walk = 0.0;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let u = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                walk += 1e-3 * u;
                300.0 + u + walk
            })
            .collect()
    }

    fn streamed(y: &[f64], chunk: usize, kind: Kind, ms: &[usize]) -> Vec<Point> {
        let mut scan = Scan::default();
        for c in y.chunks(chunk) {
            scan.push(c).unwrap();
        }
        let mut sweep = Sweep::new(scan.finish(), kind, ms, usize::MAX).unwrap();
        for c in y.chunks(chunk) {
            sweep.push(c).unwrap();
        }
        sweep.finish(1.0, None, true).unwrap()
    }

    #[test]
    fn equals_the_in_memory_result() {
        let y = series(3 * BLOCK + 1234);
        let ms: Vec<usize> = (0..15).map(|k| 1 << k).chain([3, 77, 1000]).collect();
        for kind in [
            Kind::Overlapping,
            Kind::Standard,
            Kind::Hadamard,
            Kind::OverlappingHadamard,
            Kind::Modified,
            Kind::Time,
            Kind::Total,
        ] {
            let opts = Options {
                kind,
                input: Input::Rate,
                rate: 1.0,
                noise: NoiseChoice::Auto,
                edf: true,
            };
            let want = analyze(Array1::from(y.clone()).view(), &ms, &opts).unwrap();
            for chunk in [1000, BLOCK, 3 * BLOCK + 1234] {
                let got = streamed(&y, chunk, kind, &ms);
                assert_eq!(got.len(), want.len(), "{kind:?}");
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!((g.m, g.n), (w.m, w.n), "{kind:?}");
                    assert!(
                        (g.var - w.var).abs() <= 1e-12 * w.var,
                        "{kind:?} m={}: {} vs {}",
                        g.m,
                        g.var,
                        w.var
                    );
                    assert_eq!(g.alpha, w.alpha, "{kind:?} m={}", g.m);
                }
            }
        }
    }

    #[test]
    fn the_ring_wraps_without_changing_anything() {
        // Longer than the ring (window + RUN), so every factor's stretches
        // wrap around it several times.
        let y = series(2 * RUN + 77_777);
        let ms = [1, 2, 7, 1000, 4096, 30_000];
        for kind in [
            Kind::Overlapping,
            Kind::Standard,
            Kind::OverlappingHadamard,
            Kind::Modified,
            Kind::Total,
        ] {
            let opts = Options {
                kind,
                input: Input::Rate,
                rate: 1.0,
                noise: NoiseChoice::Auto,
                edf: true,
            };
            let want = analyze(Array1::from(y.clone()).view(), &ms, &opts).unwrap();
            let got = streamed(&y, 50_000, kind, &ms);
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g.n, w.n);
                assert!((g.var - w.var).abs() <= 1e-12 * w.var, "{kind:?} m={}", g.m);
                assert_eq!(g.alpha, w.alpha);
            }
        }
    }

    #[test]
    fn window_is_bounded_and_checked() {
        let y = series(2 * BLOCK);
        let mut scan = Scan::default();
        scan.push(&y).unwrap();
        let phase = scan.finish();
        assert!(Sweep::new(phase.clone(), Kind::Overlapping, &[1, 1000], 100).is_err());
        // The modified variance spans 3 m + 1 phase values.
        assert!(Sweep::new(phase.clone(), Kind::Modified, &[100], 300).is_err());
        assert!(Sweep::new(phase.clone(), Kind::Modified, &[100], 301).is_ok());
        let sweep = Sweep::new(phase, Kind::Overlapping, &[1, 2, 4], usize::MAX).unwrap();
        assert!(sweep.ring.len() <= 9 + RUN);
    }

    #[test]
    fn non_finite_sample_is_reported_with_its_global_index() {
        let mut scan = Scan::default();
        scan.push(&[1.0, 2.0]).unwrap();
        match scan.push(&[3.0, f64::NAN]) {
            Err(Error::NonFinite { index, .. }) => assert_eq!(index, 3),
            other => panic!("{other:?}"),
        }
    }
}

/// [`Scan`] of every column of `(n, channels)` chunks, the channels in parallel.
#[derive(Debug, Clone, Default)]
pub struct MultiScan {
    scans: Vec<Scan>,
}

/// `f(item, column)` for each channel's item and its column of `chunk`,
/// the channels in parallel; the first error, wrapped with its channel.
fn per_column<T: Send>(
    items: &mut [T],
    chunk: ndarray::ArrayView2<'_, f64>,
    f: impl Fn(&mut T, &[f64]) -> Result<(), Error> + Sync,
) -> Result<(), Error> {
    use rayon::prelude::*;
    if chunk.ncols() != items.len() {
        return Err(Error::InvalidParameter(format!(
            "a chunk has {} channels, the first had {}",
            chunk.ncols(),
            items.len()
        )));
    }
    let cols: Vec<Vec<f64>> = chunk.columns().into_iter().map(|c| c.to_vec()).collect();
    items
        .par_iter_mut()
        .zip(cols.par_iter())
        .enumerate()
        .try_for_each(|(c, (item, col))| {
            f(item, col).map_err(|e| Error::InChannel {
                channel: c,
                source: Box::new(e),
            })
        })
}

impl MultiScan {
    /// Adds the next `(rows, channels)` chunk.
    pub fn push(&mut self, chunk: ndarray::ArrayView2<'_, f64>) -> Result<(), Error> {
        if self.scans.is_empty() {
            self.scans = vec![Scan::default(); chunk.ncols()];
        }
        per_column(&mut self.scans, chunk, Scan::push)
    }

    /// Samples seen per channel.
    #[must_use]
    pub fn len(&self) -> usize {
        self.scans.first().map_or(0, Scan::len)
    }

    /// Whether nothing was seen.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pass 2 over the same chunks, with `max_window` phase values a channel.
    pub fn sweep(self, kind: Kind, ms: &[usize], max_window: usize) -> Result<MultiSweep, Error> {
        let sweeps = self
            .scans
            .into_iter()
            .map(|s| Sweep::new(s.finish(), kind, ms, max_window))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(MultiSweep { sweeps })
    }
}

/// [`Sweep`] of every channel.
#[derive(Debug, Clone)]
pub struct MultiSweep {
    sweeps: Vec<Sweep>,
}

impl MultiSweep {
    /// Adds the next `(rows, channels)` chunk (the same as pass 1's).
    pub fn push(&mut self, chunk: ndarray::ArrayView2<'_, f64>) -> Result<(), Error> {
        per_column(&mut self.sweeps, chunk, Sweep::push)
    }

    /// Every channel's points (see [`Sweep::finish`]).
    pub fn finish(
        self,
        rate: f64,
        noise: Option<i32>,
        edf: bool,
    ) -> Result<Vec<Vec<Point>>, Error> {
        self.sweeps
            .into_iter()
            .map(|s| s.finish(rate, noise, edf))
            .collect()
    }
}
