//! Sensor time: unwrapping the 24-bit stamp, and mapping sensor time to host
//! time with the transport latency removed.
//!
//! All code here is clock-free: host times are `f64` seconds on any
//! monotonic host clock and are passed in by the caller.
//!
//! # Model
//!
//! The sensor stamps each scan with its 24-bit millisecond timer at step 0
//! (§8.1). Write `s` for that stamp unwrapped to a monotonic count (ms) and
//! `h` for the host time at which the scan was received. Then
//!
//! ```text
//! h = c(s) + L + j,     c(s) = a + r * s / 1000
//! ```
//!
//! where `c` is the host time at which the sensor timer turned to `s` (offset `a`,
//! rate `r` = host seconds per sensor second, 1 +- drift), `L` is the least
//! delay from step 0 to reception (scan time to the last step plus the
//! transport's minimum latency) and `j >= 0` the jitter (scheduling, queues).
//!
//! * [`ClockFilter`] fits the lower envelope of the (s, h) pairs over a
//!   sliding window of 60 s kept as 120 buckets of 0.5 s, each holding only
//!   its lowest pair (least `h - s`), so memory is fixed. A least-squares
//!   line through the bucket minima, refitted without buckets lying more
//!   than 3 MAD above it, gives the rate; the line is then lowered to touch
//!   the lowest bucket. Jitter is positive, so the envelope tracks
//!   `c(s) + L` and ignores late scans however late they are.
//! * `L` cannot be seen in one-way data; the TM exchange (§8.6) measures the
//!   offset directly: the host sends TM1 at `t0` and receives the sensor
//!   time `s1` at `t1`, so the timer turned to `s1` within `[t0 - 1 ms, t1]`
//!   (it reads whole milliseconds). [`TmSync`] keeps the round trips,
//!   starting from the one with the shortest round trip, and intersects
//!   their intervals into an anchor `A = c(s1)` (see [`TmSync`] for the
//!   details). Until the window spans 10 s, host times are the anchor
//!   extrapolated at the nominal rate. Then the filter calibrates
//!   `L = envelope(s1) - A` (again with each scan while the anchor is
//!   younger than 30 s, as the envelope improves; then fixed) and reports
//!
//! ```text
//! host_time(s) = envelope(s) - L
//! ```
//!
//!   which follows offset and drift through the envelope while the latency
//!   stays removed. Without a TM anchor `L` is taken as 0 (the stamps then
//!   carry the fixed latency).

use std::collections::VecDeque;

/// The sensor timer's modulus: 24 bits of milliseconds (§8.1).
pub const STAMP_MODULUS: u64 = 1 << 24;
const STAMP_MASK: u32 = (1 << 24) - 1;
const HALF_RANGE: u32 = 1 << 23;
/// How far a stamp may lie before the last one without counting as a jump.
pub const BACKWARD_TOLERANCE_MS: u64 = 1000;

/// Turns the 24-bit time stamps into a monotonic `u64` of milliseconds.
///
/// A stamp smaller than the previous one is a wrap when the forward
/// distance is under half the range (2^23 ms, 2.3 hours); one at most
/// [`BACKWARD_TOLERANCE_MS`] before the previous one maps just below it
/// (stamps of different answers need not be in order); otherwise the timer
/// went backwards (sensor restart, RS) and [`StampUnwrapper::unwrap`]
/// returns the jump so the caller can resynchronise.
#[derive(Debug, Clone, Default)]
pub struct StampUnwrapper {
    last: Option<(u32, u64)>,
}

/// A time stamp that went backwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StampJump {
    /// The previous raw stamp.
    pub from: u32,
    /// The new raw stamp.
    pub to: u32,
}

impl StampUnwrapper {
    /// A fresh unwrapper: the first stamp maps to itself.
    pub fn new() -> StampUnwrapper {
        StampUnwrapper::default()
    }

    /// Forgets the history (after a reconnect or restart).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The unwrapped value of `raw` (only its lower 24 bits are used).
    /// Equal stamps map to the same value.
    pub fn unwrap(&mut self, raw: u32) -> Result<u64, StampJump> {
        let raw = raw & STAMP_MASK;
        let Some((last_raw, last)) = self.last else {
            self.last = Some((raw, u64::from(raw)));
            return Ok(u64::from(raw));
        };
        let forward = raw.wrapping_sub(last_raw) & STAMP_MASK;
        if forward >= HALF_RANGE {
            let backward = u64::from((1u32 << 24) - forward);
            // A stamp a little older than the last one is not a restart: a
            // GD answer carries the latest complete scan, older than a TM
            // reply or a streamed scan just received.
            if backward <= BACKWARD_TOLERANCE_MS && backward <= last {
                return Ok(last - backward);
            }
            return Err(StampJump {
                from: last_raw,
                to: raw,
            });
        }
        let value = last + u64::from(forward);
        self.last = Some((raw, value));
        Ok(value)
    }

    /// Peeks at what `raw` would unwrap to, without recording it.
    pub fn peek(&self, raw: u32) -> Option<u64> {
        let raw = raw & STAMP_MASK;
        match self.last {
            None => Some(u64::from(raw)),
            Some((last_raw, last)) => {
                let forward = raw.wrapping_sub(last_raw) & STAMP_MASK;
                if forward < HALF_RANGE {
                    return Some(last + u64::from(forward));
                }
                let backward = u64::from((1u32 << 24) - forward);
                (backward <= BACKWARD_TOLERANCE_MS && backward <= last).then(|| last - backward)
            }
        }
    }
}

/// One TM1 round trip (§8.6): host send time, host receive time, sensor
/// time (unwrapped, ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TmSample {
    /// Host time just before TM1 was written, s.
    pub host_send: f64,
    /// Host time just after the reply was complete, s.
    pub host_recv: f64,
    /// The sensor's time in the reply, ms (unwrapped).
    pub sensor_ms: u64,
}

impl TmSample {
    /// The round-trip time, s.
    pub fn round_trip(&self) -> f64 {
        self.host_recv - self.host_send
    }

    /// The host time at which the sensor read its timer, assuming equal
    /// delays both ways: the midpoint (error at most half the round trip).
    pub fn host_mid(&self) -> f64 {
        0.5 * (self.host_send + self.host_recv)
    }
}

/// Where the sensor's timer stood on the host clock, from TM (§8.6): the
/// host time at which the timer turned to `sensor_ms`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TmAnchor {
    /// A sensor time, ms.
    pub sensor_ms: u64,
    /// The host time at which the sensor timer turned to `sensor_ms`, s.
    pub host_time: f64,
    /// Half the width of the interval the true value lies in, s.
    pub uncertainty: f64,
}

/// Collects TM1 round trips and turns them into a [`TmAnchor`].
///
/// The timer counts whole milliseconds, so one reply says only that the
/// timer turned to its value `s` within the millisecond before the sensor
/// read it, and the sensor read it between the host's send and receive
/// times: `c(s)` lies in `[t0 - 1 ms, t1]`. The round trip with the
/// smallest time gives the narrowest such interval; the intervals of all
/// round trips (shifted to one reference with the nominal rate, the
/// exchange lasting well under a second) are intersected and the middle of
/// the intersection is the anchor. Should the intersection be empty (a
/// clock step during the exchange), the shortest round trip alone is used:
/// its midpoint less half a millisecond.
#[derive(Debug, Clone, Default)]
pub struct TmSync {
    samples: Vec<TmSample>,
}

/// The largest number of round trips [`TmSync`] keeps.
pub const MAX_TM_SAMPLES: usize = 64;

impl TmSync {
    /// An empty collection.
    pub fn new() -> TmSync {
        TmSync::default()
    }

    /// Adds a round trip; ones with a negative or non-finite round trip are
    /// ignored, and at most [`MAX_TM_SAMPLES`] are kept.
    pub fn add(&mut self, sample: TmSample) {
        let rtt = sample.round_trip();
        if !rtt.is_finite() || rtt < 0.0 || self.samples.len() >= MAX_TM_SAMPLES {
            return;
        }
        self.samples.push(sample);
    }

    /// The round trip with the shortest time.
    pub fn best(&self) -> Option<TmSample> {
        self.samples
            .iter()
            .copied()
            .min_by(|a, b| a.round_trip().total_cmp(&b.round_trip()))
    }

    /// The anchor: see the type's documentation.
    pub fn anchor(&self) -> Option<TmAnchor> {
        let best = self.best()?;
        let s_ref = best.sensor_ms;
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for t in &self.samples {
            let shift = ms_diff(t.sensor_ms, s_ref) / 1000.0;
            lo = lo.max(t.host_send - 0.001 - shift);
            hi = hi.min(t.host_recv - shift);
        }
        if lo <= hi {
            Some(TmAnchor {
                sensor_ms: s_ref,
                host_time: 0.5 * (lo + hi),
                uncertainty: 0.5 * (hi - lo),
            })
        } else {
            Some(TmAnchor {
                sensor_ms: s_ref,
                host_time: best.host_mid() - 0.0005,
                uncertainty: 0.5 * best.round_trip() + 0.0005,
            })
        }
    }

    /// Number of round trips added.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether none were added.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

/// Settings of [`ClockFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterConfig {
    /// Width of one bucket of the sliding window, sensor ms. Each bucket
    /// keeps only its lowest pair (least `h - s`), which bounds memory and
    /// lets the window span a long baseline for the rate.
    pub bucket_ms: u64,
    /// Number of buckets in the sliding window (120 x 0.5 s = 60 s).
    pub buckets: usize,
    /// Number of pairs needed before the latency is calibrated against the
    /// TM anchor and the fitted rate is trusted over the nominal 1 (80 pairs
    /// are 2 s at 40 Hz).
    pub calibration_samples: usize,
    /// The window must span this long (sensor ms) before its rate is trusted
    /// and the latency calibrated; until then host times come from the TM
    /// anchor at the nominal rate (a rate fitted over a few seconds of
    /// jittery receive times is worse than assuming 1).
    pub min_rate_span_ms: u64,
    /// For this long after the anchor (sensor ms) the latency is
    /// recalibrated with every pair, as the envelope improves; after it, it
    /// stays fixed (extrapolating the envelope further back to the anchor
    /// would add the rate's error).
    pub calibration_span_ms: u64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            bucket_ms: 500,
            buckets: 120,
            calibration_samples: 80,
            min_rate_span_ms: 10_000,
            calibration_span_ms: 30_000,
        }
    }
}

/// A line `h = h_ref + rate * (s - s_ref) / 1000`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockLine {
    /// Reference sensor time, ms.
    pub s_ref: u64,
    /// Host time at `s_ref`, s.
    pub h_ref: f64,
    /// Host seconds per sensor second (1 + drift of the host against the
    /// sensor).
    pub rate: f64,
}

impl ClockLine {
    /// The host time of sensor time `s` (ms) on this line.
    pub fn at(&self, s: u64) -> f64 {
        self.h_ref + self.rate * ms_diff(s, self.s_ref) / 1000.0
    }
}

fn ms_diff(a: u64, b: u64) -> f64 {
    if a >= b {
        (a - b) as f64
    } else {
        -((b - a) as f64)
    }
}

#[derive(Debug, Clone, Copy)]
struct Bucket {
    index: u64,
    s: u64,
    h: f64,
}

impl Bucket {
    fn key(s: u64, h: f64) -> f64 {
        h - s as f64 / 1000.0
    }
}

/// Estimates host time from sensor time; see the module documentation.
#[derive(Debug, Clone)]
pub struct ClockFilter {
    config: FilterConfig,
    window: VecDeque<Bucket>,
    last_s: Option<u64>,
    samples: usize,
    envelope: Option<ClockLine>,
    anchor: Option<TmAnchor>,
    latency: Option<f64>,
}

impl Default for ClockFilter {
    fn default() -> Self {
        ClockFilter::new(FilterConfig::default())
    }
}

impl ClockFilter {
    /// An empty filter (settings clamped to at least 1 ms buckets, 2
    /// buckets and 2 calibration samples).
    pub fn new(config: FilterConfig) -> ClockFilter {
        let config = FilterConfig {
            bucket_ms: config.bucket_ms.max(1),
            buckets: config.buckets.max(2),
            calibration_samples: config.calibration_samples.max(2),
            min_rate_span_ms: config.min_rate_span_ms,
            calibration_span_ms: config.calibration_span_ms,
        };
        ClockFilter {
            config,
            window: VecDeque::with_capacity(config.buckets),
            last_s: None,
            samples: 0,
            envelope: None,
            anchor: None,
            latency: None,
        }
    }

    /// The settings in force.
    pub fn config(&self) -> FilterConfig {
        self.config
    }

    /// Forgets everything (sensor restarted, new connection).
    pub fn reset(&mut self) {
        self.clear_window();
        self.anchor = None;
    }

    fn clear_window(&mut self) {
        self.window.clear();
        self.last_s = None;
        self.samples = 0;
        self.envelope = None;
        self.latency = None;
    }

    /// Sets the TM anchor (from [`TmSync::anchor`]); the window is emptied
    /// and the latency is calibrated again from the next scans.
    pub fn set_anchor(&mut self, anchor: TmAnchor) {
        self.clear_window();
        self.anchor = Some(anchor);
    }

    /// The TM anchor in use.
    pub fn anchor(&self) -> Option<TmAnchor> {
        self.anchor
    }

    /// Adds a scan's stamp (unwrapped, ms) and its host receive time (s).
    /// Pairs whose stamp is not after the last one, or whose time is not
    /// finite, are ignored.
    pub fn add(&mut self, sensor_ms: u64, host_recv: f64) {
        if !host_recv.is_finite() || self.last_s.is_some_and(|last| sensor_ms <= last) {
            return;
        }
        self.last_s = Some(sensor_ms);
        self.samples = self.samples.saturating_add(1);
        let index = sensor_ms / self.config.bucket_ms;
        let key = Bucket::key(sensor_ms, host_recv);
        match self.window.back_mut() {
            Some(b) if b.index == index => {
                if key < Bucket::key(b.s, b.h) {
                    b.s = sensor_ms;
                    b.h = host_recv;
                }
            }
            _ => {
                if self.window.len() == self.config.buckets {
                    self.window.pop_front();
                }
                self.window.push_back(Bucket {
                    index,
                    s: sensor_ms,
                    h: host_recv,
                });
            }
        }
        self.envelope = lower_envelope(&self.window);
        if let (Some(anchor), Some(env)) = (self.anchor, self.envelope) {
            let young =
                sensor_ms.saturating_sub(anchor.sensor_ms) <= self.config.calibration_span_ms;
            if self.rate_ready() && (self.latency.is_none() || young) {
                self.latency = Some(env.at(anchor.sensor_ms) - anchor.host_time);
            }
        }
    }

    /// Number of pairs added since the last reset or anchor.
    pub fn len(&self) -> usize {
        self.samples
    }

    /// Whether no pair was added since the last reset or anchor.
    pub fn is_empty(&self) -> bool {
        self.samples == 0
    }

    /// Whether the envelope's rate is trusted: enough pairs, a long enough
    /// span, and a rate within 0.1 % of nominal (any real clock).
    fn rate_ready(&self) -> bool {
        let span = match (self.window.front(), self.window.back()) {
            (Some(a), Some(b)) => b.s - a.s,
            _ => 0,
        };
        self.samples >= self.config.calibration_samples
            && span >= self.config.min_rate_span_ms
            && self.envelope.is_some_and(|e| (e.rate - 1.0).abs() < 1e-3)
    }

    /// The fitted lower envelope (host receive time of a scan without
    /// jitter), once there is a pair.
    pub fn envelope(&self) -> Option<ClockLine> {
        self.envelope
    }

    /// The calibrated latency `L` from step 0 to reception, s.
    pub fn latency(&self) -> Option<f64> {
        self.latency
    }

    /// The current sensor-to-host mapping (latency removed), if one exists:
    /// the envelope shifted by `L` once calibrated; before that, the TM
    /// anchor with the nominal rate; with neither, the envelope as is.
    pub fn mapping(&self) -> Option<ClockLine> {
        let envelope = self.envelope.filter(|_| self.rate_ready());
        match (envelope, self.latency, self.anchor) {
            (Some(env), Some(l), _) => Some(ClockLine {
                h_ref: env.h_ref - l,
                ..env
            }),
            (_, _, Some(anchor)) => Some(ClockLine {
                s_ref: anchor.sensor_ms,
                h_ref: anchor.host_time,
                rate: self.rate(),
            }),
            (_, _, None) => self.envelope,
        }
    }

    /// The host time (s) at which the sensor's timer turned to `sensor_ms`,
    /// with the latency removed; `None` before any anchor or scan.
    pub fn host_time(&self, sensor_ms: u64) -> Option<f64> {
        self.mapping().map(|m| m.at(sensor_ms))
    }

    /// The host time (s) of an event the sensor stamped `sensor_ms`: the
    /// middle of that millisecond, [`ClockFilter::host_time`] + 0.5 ms (the
    /// stamp truncates to whole milliseconds).
    pub fn event_time(&self, sensor_ms: u64) -> Option<f64> {
        self.host_time(sensor_ms).map(|h| h + 0.0005)
    }

    /// The estimated rate (host seconds per sensor second); 1 until enough
    /// scans were seen.
    pub fn rate(&self) -> f64 {
        match self.envelope {
            Some(env) if self.rate_ready() && self.window.len() >= 2 => env.rate,
            _ => 1.0,
        }
    }
}

/// The lower envelope of the bucket minima (sorted by increasing `s`): a
/// least-squares line through them, refitted without the buckets lying far
/// above it (every scan of such a bucket was late), then lowered to touch
/// the lowest remaining bucket.
fn lower_envelope(points: &VecDeque<Bucket>) -> Option<ClockLine> {
    let first = points.front()?;
    let last = points.back()?;
    let s0 = first.s;
    if points.len() < 2 || last.s == s0 {
        return Some(ClockLine {
            s_ref: last.s,
            h_ref: last.h,
            rate: 1.0,
        });
    }
    // x = s - s0 in ms; y = h - x / 1000 - h0 in s, so that the fit is of
    // the small deviation from the nominal rate (well conditioned).
    let h0 = first.h;
    let pts: Vec<(f64, f64)> = points
        .iter()
        .map(|b| {
            let x = (b.s - s0) as f64;
            (x, b.h - h0 - x / 1000.0)
        })
        .collect();
    let mut used = vec![true; pts.len()];
    let mut line = fit(&pts, &used)?;
    for _ in 0..2 {
        let mut residuals: Vec<f64> = pts
            .iter()
            .zip(&used)
            .filter(|(_, u)| **u)
            .map(|(&(x, y), _)| y - (line.0 + line.1 * x))
            .collect();
        residuals.sort_by(f64::total_cmp);
        let median = residuals[residuals.len() / 2];
        let mut deviations: Vec<f64> = residuals.iter().map(|r| (r - median).abs()).collect();
        deviations.sort_by(f64::total_cmp);
        let mad = deviations[deviations.len() / 2];
        // Keep everything within 3 MAD above the median (and 100 us, so that
        // a window of near-identical points is not thinned needlessly).
        let limit = median + (3.0 * mad).max(1e-4);
        let mut changed = false;
        for (u, &(x, y)) in used.iter_mut().zip(&pts) {
            let keep = y - (line.0 + line.1 * x) <= limit;
            changed |= *u != keep;
            *u = keep;
        }
        if !changed {
            break;
        }
        match fit(&pts, &used) {
            Some(l) => line = l,
            None => break,
        }
    }
    let lowest = pts
        .iter()
        .zip(&used)
        .filter(|(_, u)| **u)
        .map(|(&(x, y), _)| y - (line.0 + line.1 * x))
        .fold(f64::INFINITY, f64::min);
    Some(ClockLine {
        s_ref: s0,
        h_ref: h0 + line.0 + lowest,
        rate: 1.0 + line.1 * 1000.0,
    })
}

/// Least squares `y = a + b x` over the points marked used (at least two
/// distinct x).
fn fit(pts: &[(f64, f64)], used: &[bool]) -> Option<(f64, f64)> {
    let chosen = || pts.iter().zip(used).filter(|(_, u)| **u).map(|(p, _)| *p);
    let n = chosen().count() as f64;
    if n < 2.0 {
        return None;
    }
    let mx = chosen().map(|p| p.0).sum::<f64>() / n;
    let my = chosen().map(|p| p.1).sum::<f64>() / n;
    let sxx = chosen().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    if sxx <= 0.0 {
        return None;
    }
    let sxy = chosen().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>();
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift64*), so the tests need no
    /// crate and always see the same numbers.
    struct Rng(u64);
    impl Rng {
        fn next_f64(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
            (v >> 11) as f64 / (1u64 << 53) as f64
        }
        fn exp(&mut self, mean: f64) -> f64 {
            -mean * (1.0 - self.next_f64()).ln()
        }
    }

    #[test]
    fn unwraps_across_the_24_bit_boundary() {
        let mut u = StampUnwrapper::new();
        assert_eq!(u.unwrap(16_777_000), Ok(16_777_000));
        assert_eq!(u.unwrap(16_777_215), Ok(16_777_215));
        assert_eq!(u.unwrap(10), Ok(16_777_226));
        assert_eq!(u.unwrap(10), Ok(16_777_226));
        assert_eq!(u.unwrap(5_000_000), Ok(16_777_216 + 5_000_000));
        assert_eq!(u.unwrap(4_999_990), Ok(16_777_216 + 4_999_990));
        assert_eq!(u.unwrap(5_000_001), Ok(16_777_216 + 5_000_001));
        assert_eq!(
            u.unwrap(4_000_000),
            Err(StampJump {
                from: 5_000_001,
                to: 4_000_000
            })
        );
    }

    #[test]
    fn tm_sync_keeps_shortest_round_trip() {
        let mut tm = TmSync::new();
        tm.add(TmSample {
            host_send: 0.0,
            host_recv: 0.010,
            sensor_ms: 5,
        });
        tm.add(TmSample {
            host_send: 1.0,
            host_recv: 1.002,
            sensor_ms: 1001,
        });
        tm.add(TmSample {
            host_send: 2.0,
            host_recv: 1.0,
            sensor_ms: 2000,
        });
        assert_eq!(tm.len(), 2);
        assert_eq!(tm.best().unwrap().sensor_ms, 1001);
        // The two intervals, referred to sensor time 1001 ms: [0.995, 1.006]
        // from the first and [0.999, 1.002] from the second.
        let a = tm.anchor().unwrap();
        assert_eq!(a.sensor_ms, 1001);
        assert!((a.host_time - 1.0005).abs() < 1e-9, "{a:?}");
        assert!((a.uncertainty - 0.0015).abs() < 1e-9, "{a:?}");
    }

    #[test]
    fn envelope_ignores_positive_outliers() {
        let mut pts = VecDeque::new();
        for i in 0..100u64 {
            let late = if i % 7 == 3 { 0.5 } else { 0.0 };
            pts.push_back(Bucket {
                index: i,
                s: 1000 + 25 * i,
                h: 10.0 + 0.025 * i as f64 * 1.0001 + late,
            });
        }
        let line = lower_envelope(&pts).unwrap();
        assert!((line.rate - 1.0001).abs() < 1e-9, "{}", line.rate);
        assert!((line.at(1000) - 10.0).abs() < 1e-9);
    }

    /// The full estimator against a simulated sensor with an injected clock
    /// offset and drift: TM round trips with jittered delays, then 40 Hz
    /// scans timed by the sensor's clock (with a little motor jitter), each
    /// received after a fixed latency plus exponential jitter and the odd
    /// long stall. After convergence the host time of every scan's step 0 is
    /// within 1 ms of the truth, and the rate within 5 ppm.
    #[test]
    fn converges_to_injected_offset_and_drift() {
        for (seed, offset_ms, drift) in [
            (1u64, 1_234_567.0, 80e-6),
            (7, 16_700_000.0, -120e-6),
            (11, 42.0, 3e-6),
        ] {
            let mut rng = Rng(seed);
            // Sensor timer at true host time t: offset + (1 + drift) * t ms.
            let sensor = |t: f64| offset_ms + (1.0 + drift) * t * 1000.0;
            let true_host = |s_ms: f64| (s_ms - offset_ms) / (1.0 + drift) / 1000.0;
            let mut unwrap = StampUnwrapper::new();
            let mut tm = TmSync::new();
            let mut t = 1.0;
            for _ in 0..10 {
                let up = 0.0002 + rng.exp(0.0005);
                let down = 0.0002 + rng.exp(0.0005);
                let s = unwrap.unwrap(sensor(t + up) as u32 % (1 << 24)).unwrap();
                tm.add(TmSample {
                    host_send: t,
                    host_recv: t + up + down,
                    sensor_ms: s,
                });
                t += 0.0101;
            }
            let anchor = tm.anchor().unwrap();
            let mut filter = ClockFilter::default();
            filter.set_anchor(anchor);
            let latency = 0.01875 + 0.0003;
            let first_scan = sensor(1.2);
            let mut worst: f64 = 0.0;
            for k in 0..24_000 {
                // 600 s of scans, every 25 ms of sensor time.
                let s_true = first_scan + 25.0 * k as f64 + 0.3 * (rng.next_f64() - 0.5);
                let t_scan = true_host(s_true);
                let s = unwrap.unwrap(s_true.floor() as u32 % (1 << 24)).unwrap();
                let mut jitter = rng.exp(0.002);
                if k % 50 == 0 {
                    jitter += 0.2; // the odd long stall in the host
                }
                filter.add(s, t_scan + latency + jitter);
                let err = filter.event_time(s).unwrap() - t_scan;
                // Judged after 40 s, once the envelope spans enough buckets.
                if k >= 1600 {
                    worst = worst.max(err.abs());
                }
            }
            assert!(worst < 0.001, "seed {seed}: worst error {worst} s");
            let rate_truth = 1.0 / (1.0 + drift);
            assert!(
                (filter.rate() - rate_truth).abs() < 5e-6,
                "seed {seed}: rate {} vs {}",
                filter.rate(),
                rate_truth
            );
            let l = filter.latency().unwrap();
            assert!((l - latency).abs() < 0.001, "seed {seed}: latency {l}");
        }
    }

    #[test]
    fn without_anchor_the_envelope_is_used() {
        let mut f = ClockFilter::default();
        assert_eq!(f.host_time(0), None);
        for k in 0..100u64 {
            f.add(k * 25, 5.0 + k as f64 * 0.025 + 0.01);
        }
        assert!((f.host_time(0).unwrap() - 5.01).abs() < 1e-9);
    }
}
