//! How a process wakes for an input: the strategies and the clock-free
//! predictors behind them.
//!
//! An event wake-up costs the cross-core hand-over of the kernel (20-60 us on
//! a 2-core VM, more from an idle state), which is as much as a socket; busy
//! polling costs nothing on the hand-over and a whole core. Sensor streams are
//! periodic, so a process can sleep until shortly before the next sample is
//! due and poll only around that moment ([`Wake::Predictive`]). Streams that
//! come in bursts are better served by polling briefly after each sample
//! before sleeping again ([`Wake::Adaptive`]).
//!
//! Everything here works on nanosecond times passed in by the caller, so it
//! is tested without a clock; [`crate::WaitLoop`] feeds it
//! `CLOCK_MONOTONIC`.

use std::collections::VecDeque;

/// How the [`crate::WaitLoop`] waits for one input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Wake {
    /// Sleep on the input's event until it is notified (the kernel's
    /// wake-up on every sample; no CPU while waiting).
    #[default]
    Event,
    /// Learn the input's period and phase; sleep until shortly before the
    /// next sample is due, then poll its buffer for a window sized from the
    /// observed jitter, and fall back to the event if the sample is not there.
    Predictive,
    /// After each sample, poll for a short window learned from the gaps
    /// between samples, then sleep on the event (for bursty inputs).
    Adaptive,
    /// Poll the buffer without ever sleeping: the latency floor, one core.
    Busy,
}

impl Wake {
    /// Every strategy, in the order of the benchmark's tables.
    pub const ALL: [Wake; 4] = [Wake::Event, Wake::Predictive, Wake::Adaptive, Wake::Busy];

    /// The name in descriptors, flags and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Wake::Event => "event",
            Wake::Predictive => "predictive",
            Wake::Adaptive => "adaptive",
            Wake::Busy => "busy",
        }
    }
}

impl std::fmt::Display for Wake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Wake {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Wake::ALL
            .into_iter()
            .find(|w| w.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown wake strategy {s:?} (expected event, predictive, adaptive or busy)"
                )
            })
    }
}

/// One `--wake INPUT=STRATEGY` choice of a process's command line (clap
/// value parser).
pub fn parse_choice(s: &str) -> Result<(String, Wake), String> {
    let (input, wake) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected INPUT=STRATEGY, e.g. scan=predictive"))?;
    Ok((input.trim().to_string(), wake.trim().parse()?))
}

/// The wake-up strategy of each input of a process, from its `--wake`
/// choices; inputs not named wait on their events.
#[derive(Debug, Clone, Default)]
pub struct WakePlan(Vec<(String, Wake)>);

impl WakePlan {
    /// Checks that every choice names one of `inputs` (the topics this
    /// process can wake for).
    pub fn new(choices: &[(String, Wake)], inputs: &[&str]) -> Result<Self, String> {
        for (name, _) in choices {
            if !inputs.contains(&name.as_str()) {
                return Err(format!(
                    "--wake {name}=...: this process wakes for {}, not {name:?}",
                    inputs.join(", ")
                ));
            }
        }
        Ok(Self(choices.to_vec()))
    }

    /// The strategy of `input` (the last choice naming it wins).
    pub fn of(&self, input: &str) -> Wake {
        self.0
            .iter()
            .rev()
            .find(|(n, _)| n == input)
            .map_or(Wake::Event, |(_, w)| *w)
    }
}

/// How a sample was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Found {
    /// By polling the buffer: the time is within a poll of the arrival.
    Polling,
    /// By the event wake-up: the time is late by the kernel's hand-over.
    Event,
}

/// Counts of where the samples of a predictive input were found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WakeStats {
    /// Found by polling inside the predicted window.
    pub caught: u64,
    /// Came by event before the window opened (the window moves earlier).
    pub early: u64,
    /// The window closed empty; the sample came later by event.
    pub late: u64,
    /// Came by event while the predictor was still learning the period.
    pub learning: u64,
    /// Came by event when its window was due but the process was busy.
    pub busy: u64,
    /// Nanoseconds spent polling in windows.
    pub polled_ns: u64,
}

/// Shortest window margin either side of the predicted arrival. Below this
/// the poll loop's own granularity and the clock read dominate.
pub const MIN_MARGIN_NS: f64 = 15_000.0;
/// The longest window as a share of the period: the polling budget. A
/// stream that jitters more than this is caught less often (the rest come
/// by event, as without prediction), never at more CPU.
pub const WINDOW_SHARE: f64 = 0.01;
/// Longest window margin either side: a stream that jitters more than this
/// is not worth polling for.
const MAX_MARGIN_NS: f64 = 1_000_000.0;
/// Arrivals in a row off the predicted grid before the phase is taken
/// from an event time again.
const REPHASE_AFTER: u32 = 3;
/// Intervals kept for the period estimate.
const INTERVALS_KEPT: usize = 15;
/// Intervals needed before the first prediction.
const INTERVALS_NEEDED: usize = 4;
/// Periods outside this range are not predicted: too fast to be worth a
/// window, or too slow for the phase to hold.
const PERIOD_RANGE_NS: std::ops::RangeInclusive<f64> = 500_000.0..=1_000_000_000.0;

/// Learns the period and phase of a periodic input from its arrivals and
/// says when to poll for the next sample.
///
/// The period is the median of the last intervals (each divided by the number
/// of periods it spans, so a dropped sample does not halve the rate); the
/// phase comes from the last arrival. The window's margins start at
/// [`MIN_MARGIN_NS`] plus twice the mean absolute residual of the
/// arrivals found by polling, double (up to 1 ms) when a sample comes
/// outside them and shrink back by 1/16 per caught sample. A window never
/// covers more than 1 % of the period ([`WINDOW_SHARE`]), so polling costs at
/// most 1 % of a core per input, on a stream that is not periodic at all too.
#[derive(Debug, Clone)]
pub struct ArrivalPredictor {
    intervals: VecDeque<f64>,
    period_ns: Option<f64>,
    last_ns: Option<u64>,
    /// The next predicted arrival.
    next_ns: Option<u64>,
    early_ns: f64,
    late_ns: f64,
    jitter_ns: f64,
    /// The last window closed empty.
    window_missed: bool,
    /// The last arrival found by polling.
    last_polled_ns: Option<u64>,
    /// Arrivals in a row found by event since the last polled one.
    off_grid: u32,
    stats: WakeStats,
}

impl Default for ArrivalPredictor {
    fn default() -> Self {
        Self::new()
    }
}

impl ArrivalPredictor {
    /// A predictor with nothing learned.
    pub fn new() -> Self {
        Self {
            intervals: VecDeque::with_capacity(INTERVALS_KEPT),
            period_ns: None,
            last_ns: None,
            next_ns: None,
            early_ns: 4.0 * MIN_MARGIN_NS,
            late_ns: 4.0 * MIN_MARGIN_NS,
            jitter_ns: 0.0,
            window_missed: false,
            last_polled_ns: None,
            off_grid: 0,
            stats: WakeStats::default(),
        }
    }

    /// The learned period, once there is one.
    pub fn period_ns(&self) -> Option<f64> {
        self.period_ns
    }

    /// The window's margins before and after the predicted arrival, ns.
    pub fn margins_ns(&self) -> (f64, f64) {
        (self.early_ns, self.late_ns)
    }

    /// Where the samples were found so far.
    pub fn stats(&self) -> WakeStats {
        self.stats
    }

    /// The polling window `[open, close]` for the next sample, or `None`
    /// while the period is unknown.
    pub fn window(&self) -> Option<(u64, u64)> {
        let (next, period) = (self.next_ns?, self.period_ns?);
        let cap = period * WINDOW_SHARE;
        let early = self.early_ns.min(cap * 0.6);
        let late = self.late_ns.min(cap - early);
        Some((
            next.saturating_sub(early as u64),
            next.saturating_add(late as u64),
        ))
    }

    /// A sample arrived at `t_ns`, found as `how`.
    pub fn arrived(&mut self, t_ns: u64, how: Found) {
        let missed = std::mem::take(&mut self.window_missed);
        match (self.window(), how) {
            (None, _) => self.stats.learning += 1,
            // The window closed empty and the sample came after it.
            (Some(_), Found::Event) if missed => {
                self.stats.late += 1;
                self.late_ns = (self.late_ns * 2.0).min(MAX_MARGIN_NS);
            }
            (Some((open, _)), Found::Event) if t_ns < open => {
                self.stats.early += 1;
                self.early_ns = (self.early_ns * 2.0).min(MAX_MARGIN_NS);
            }
            // Due while the process was busy with another input: no news
            // about the stream.
            (Some(_), Found::Event) => self.stats.busy += 1,
            (Some(_), Found::Polling) => {
                self.stats.caught += 1;
                let next = self.next_ns.unwrap_or(t_ns);
                let residual = (t_ns as f64 - next as f64).abs();
                self.jitter_ns += (residual - self.jitter_ns) / 16.0;
                let target = MIN_MARGIN_NS + 2.0 * self.jitter_ns;
                self.early_ns += (target - self.early_ns) / 16.0;
                self.late_ns += (target - self.late_ns) / 16.0;
            }
        }
        self.learn_interval(t_ns, how);
        self.last_ns = Some(t_ns);
        if how == Found::Polling {
            self.last_polled_ns = Some(t_ns);
            self.off_grid = 0;
        } else {
            self.off_grid += 1;
        }
        self.next_ns = match (self.period_ns, self.next_ns) {
            // An event time is late by the wake-up: keep the grid of the
            // last precise arrival, unless samples keep coming off it (the
            // sender's phase moved).
            (Some(p), Some(next)) if how == Found::Event && self.off_grid < REPHASE_AFTER => {
                let mut next = next;
                while (next as f64) < t_ns as f64 + p / 2.0 {
                    next += p as u64;
                }
                Some(next)
            }
            (Some(p), _) => Some(t_ns + p as u64),
            (None, _) => None,
        };
    }

    /// A window closed with no sample: look again one period later if none
    /// comes by event meanwhile (a dropped sample keeps the phase).
    pub fn window_missed(&mut self, now_ns: u64) {
        if let (Some(next), Some(p)) = (self.next_ns, self.period_ns) {
            let mut next = next;
            while next <= now_ns {
                next += p as u64;
            }
            self.next_ns = Some(next);
            self.window_missed = true;
        }
    }

    /// Adds the poll time of one window to the statistics.
    pub fn polled(&mut self, ns: u64) {
        self.stats.polled_ns += ns;
    }

    fn learn_interval(&mut self, t_ns: u64, how: Found) {
        // Once the period is known, only intervals between two polled
        // arrivals (both precise) refine it: an event time is late by a
        // wake-up, which would shorten the next interval as much.
        let last = match (self.period_ns, how) {
            (None, _) => self.last_ns,
            (Some(_), Found::Polling) => self.last_polled_ns,
            (Some(_), Found::Event) => None,
        };
        let Some(last) = last else { return };
        let mut interval = t_ns.saturating_sub(last) as f64;
        if let Some(p) = self.period_ns {
            // A dropped sample spans two periods; a wake-up late by the
            // kernel's hand-over is a fraction of one.
            let periods = (interval / p).round();
            if periods < 1.0 {
                return;
            }
            interval /= periods;
        }
        if self.intervals.len() == INTERVALS_KEPT {
            self.intervals.pop_front();
        }
        self.intervals.push_back(interval);
        if self.intervals.len() >= INTERVALS_NEEDED {
            let mut sorted: Vec<f64> = self.intervals.iter().copied().collect();
            sorted.sort_by(f64::total_cmp);
            let median = sorted[sorted.len() / 2];
            self.period_ns = PERIOD_RANGE_NS.contains(&median).then_some(median);
        }
    }
}

/// Longest poll after a sample for [`Wake::Adaptive`].
pub const ADAPTIVE_MAX_SPIN_NS: u64 = 200_000;
/// Gaps remembered by [`AdaptiveSpin`].
const GAPS_KEPT: usize = 32;

/// Learns how long to poll after a sample before sleeping: long enough to
/// catch three quarters of the gaps that are shorter than
/// [`ADAPTIVE_MAX_SPIN_NS`], and not at all when fewer than half of the gaps
/// are that short (a 40 Hz stream then costs nothing but its events).
#[derive(Debug, Clone, Default)]
pub struct AdaptiveSpin {
    gaps: VecDeque<u64>,
    last_ns: Option<u64>,
    /// Samples found by polling / by event.
    pub caught: u64,
    /// Samples that came by event.
    pub by_event: u64,
}

impl AdaptiveSpin {
    /// A sample arrived at `t_ns`.
    pub fn arrived(&mut self, t_ns: u64, how: Found) {
        match how {
            Found::Polling => self.caught += 1,
            Found::Event => self.by_event += 1,
        }
        if let Some(last) = self.last_ns {
            if self.gaps.len() == GAPS_KEPT {
                self.gaps.pop_front();
            }
            self.gaps.push_back(t_ns.saturating_sub(last));
        }
        self.last_ns = Some(t_ns);
    }

    /// How long to poll after the sample just handled (0: sleep at once).
    pub fn spin_ns(&self) -> u64 {
        let short: Vec<u64> = {
            let mut v: Vec<u64> = self
                .gaps
                .iter()
                .copied()
                .filter(|g| *g <= ADAPTIVE_MAX_SPIN_NS)
                .collect();
            v.sort_unstable();
            v
        };
        // Until gaps are known, a probe of the cap: bursts show at once.
        if self.gaps.len() < 4 {
            return ADAPTIVE_MAX_SPIN_NS / 4;
        }
        if short.len() * 2 < self.gaps.len() {
            return 0;
        }
        let p75 = short[(short.len() * 3 / 4).min(short.len() - 1)];
        (p75 + p75 / 4).min(ADAPTIVE_MAX_SPIN_NS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 25_000_000; // 40 Hz

    /// Feeds arrivals at `times`, each found by polling when it falls in
    /// the window the predictor gave, by event otherwise; returns the stats.
    fn run(times: impl IntoIterator<Item = u64>) -> ArrivalPredictor {
        let mut p = ArrivalPredictor::new();
        for t in times {
            let how = match p.window() {
                Some((open, close)) if (open..=close).contains(&t) => Found::Polling,
                Some((_, close)) if t > close => {
                    p.window_missed(close);
                    Found::Event
                }
                _ => Found::Event,
            };
            p.arrived(t, how);
        }
        p
    }

    /// A deterministic jitter in [-amp, amp] (no RNG needed for the shape).
    fn jitter(i: u64, amp: u64) -> i64 {
        let x = (i.wrapping_mul(2_654_435_761) % 2001) as i64 - 1000;
        x * amp as i64 / 1000
    }

    #[test]
    fn learns_a_40_hz_stream_and_catches_almost_every_sample() {
        let times = (0..400u64).map(|i| (1_000_000_000 + i * P) as i64 + jitter(i, 20_000));
        let p = run(times.map(|t| t as u64));
        let s = p.stats();
        assert!((p.period_ns().unwrap() - P as f64).abs() < 30_000.0);
        assert!(s.caught >= 380, "{s:?}");
        let (open, close) = p.window().unwrap();
        // The window stays a few times the jitter wide, far below the cap.
        assert!(
            close - open < 200_000,
            "window {} us",
            (close - open) / 1000
        );
    }

    #[test]
    fn a_dropped_sample_keeps_period_and_phase() {
        let times: Vec<u64> = (0..100u64).filter(|i| *i != 50).map(|i| i * P).collect();
        let p = run(times);
        assert_eq!(p.period_ns().unwrap() as u64, P);
        assert!(p.stats().caught >= 90, "{:?}", p.stats());
    }

    #[test]
    fn a_phase_jump_is_followed_after_a_few_samples() {
        // The sender restarts 7 ms out of phase at sample 100.
        let times = (0..200u64).map(|i| if i < 100 { i * P } else { i * P + 7_000_000 });
        let p = run(times);
        let s = p.stats();
        assert!(s.caught >= 185, "{s:?}");
    }

    #[test]
    fn irregular_input_costs_at_most_one_percent_of_the_period() {
        // Gaps between 10 and 40 ms at random: the median is a period, the
        // window is capped, most samples come by event.
        let mut t = 0u64;
        let mut p = ArrivalPredictor::new();
        for i in 0..300u64 {
            t += 10_000_000 + (i.wrapping_mul(2_654_435_761) % 30_000_000);
            p.arrived(t, Found::Event);
            if let (Some((open, close)), Some(period)) = (p.window(), p.period_ns()) {
                assert!((close - open) as f64 <= period * WINDOW_SHARE + 1.0);
            }
        }
    }

    #[test]
    fn too_fast_or_too_slow_is_not_predicted() {
        let fast = run((0..50u64).map(|i| i * 100_000));
        assert_eq!(fast.window(), None);
        let slow = run((0..50u64).map(|i| i * 2_000_000_000));
        assert_eq!(slow.window(), None);
    }

    #[test]
    fn adaptive_polls_for_bursts_and_not_for_a_steady_40_hz() {
        let mut a = AdaptiveSpin::default();
        for i in 0..40u64 {
            a.arrived(i * P, Found::Event);
        }
        assert_eq!(a.spin_ns(), 0);
        let mut b = AdaptiveSpin::default();
        for i in 0..40u64 {
            // Bursts of 4 samples 30 us apart, every 25 ms.
            b.arrived((i / 4) * P + (i % 4) * 30_000, Found::Event);
        }
        let spin = b.spin_ns();
        assert!((30_000..=ADAPTIVE_MAX_SPIN_NS).contains(&spin), "{spin}");
    }

    #[test]
    fn wake_choices_name_known_inputs() {
        let choices = vec![
            parse_choice("scan=predictive").unwrap(),
            parse_choice("odom = busy").unwrap(),
        ];
        let plan = WakePlan::new(&choices, &["scan", "odom"]).unwrap();
        assert_eq!(plan.of("scan"), Wake::Predictive);
        assert_eq!(plan.of("odom"), Wake::Busy);
        assert_eq!(plan.of("gnss"), Wake::Event);
        let e = WakePlan::new(&choices, &["scan"]).unwrap_err();
        assert!(e.contains("odom"), "{e}");
        assert!(parse_choice("scan").unwrap_err().contains("INPUT=STRATEGY"));
    }

    #[test]
    fn names_round_trip() {
        for w in Wake::ALL {
            assert_eq!(w.as_str().parse::<Wake>().unwrap(), w);
        }
        assert!("spin".parse::<Wake>().unwrap_err().contains("predictive"));
    }
}
