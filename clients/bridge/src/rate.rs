//! The per-topic rate limit of samples sent out.

/// Lets samples through at no more than a rate on average, whatever the
/// input rate and its jitter.
///
/// A sample is admitted when it arrives no earlier than a tenth of a period
/// before its slot; the next slot is one period after the current one, or
/// one period after now when the input fell behind by more than a period
/// (so a pause does not earn a burst). The tenth absorbs arrival jitter: a
/// 4 Hz input limited to 2 Hz gives exactly every second sample, although
/// half the gaps are a little short of 500 ms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimit {
    period_ns: Option<u64>,
    next_slot_ns: Option<u64>,
}

impl RateLimit {
    /// At most `max_rate_hz` samples a second (`None`: every sample).
    pub fn new(max_rate_hz: Option<f64>) -> Self {
        Self {
            period_ns: max_rate_hz.map(|r| (1e9 / r).round() as u64),
            next_slot_ns: None,
        }
    }

    /// Whether the sample arriving at `now_ns` goes out.
    pub fn admit(&mut self, now_ns: u64) -> bool {
        let Some(period) = self.period_ns else {
            return true;
        };
        let slot = match self.next_slot_ns {
            None => now_ns,
            Some(slot) => {
                if now_ns + period / 10 < slot {
                    return false;
                }
                slot
            }
        };
        self.next_slot_ns = Some(if now_ns > slot + period {
            now_ns + period
        } else {
            slot + period
        });
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn admitted(rate: Option<f64>, arrivals: impl Iterator<Item = u64>) -> usize {
        let mut l = RateLimit::new(rate);
        arrivals.filter(|t| l.admit(*t)).count()
    }

    #[test]
    fn the_average_rate_is_the_limit_under_jitter() {
        const MS: u64 = 1_000_000;
        // 4 Hz with +-20 ms of jitter, 100 s, limited to 2 Hz: 200 samples.
        let jittered = (0..400u64).map(|i| i * 250 * MS + if i % 2 == 0 { 20 * MS } else { 0 });
        assert_eq!(admitted(Some(2.0), jittered), 200);
        // 40 Hz limited to 10 Hz: every fourth.
        assert_eq!(admitted(Some(10.0), (0..400u64).map(|i| i * 25 * MS)), 100);
        // 40 Hz limited to 30 Hz: 30 a second on average, not 20.
        assert_eq!(admitted(Some(30.0), (0..400u64).map(|i| i * 25 * MS)), 300);
        // Slower than the limit: all of them.
        assert_eq!(admitted(Some(10.0), (0..50u64).map(|i| i * 200 * MS)), 50);
        assert_eq!(admitted(None, (0..50u64).map(|i| i * MS)), 50);
    }

    #[test]
    fn a_pause_earns_no_burst() {
        const MS: u64 = 1_000_000;
        let mut l = RateLimit::new(Some(2.0));
        assert!(l.admit(0));
        // Silent for 10 s, then 40 Hz: one now, the next 500 ms later.
        let burst: Vec<bool> = (0..21u64)
            .map(|i| l.admit(10_000 * MS + i * 25 * MS))
            .collect();
        assert_eq!(burst.iter().filter(|a| **a).count(), 2, "{burst:?}");
        // The second within a tenth of a period of its slot (450 ms).
        let second = burst.iter().rposition(|a| *a).unwrap();
        assert!(burst[0] && second >= 18, "{burst:?}");
    }
}
