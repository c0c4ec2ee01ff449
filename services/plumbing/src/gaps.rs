//! Samples a subscriber never saw, told from the publishers' sequence
//! numbers.
//!
//! A [`crate::Publisher`] numbers its samples 0, 1, 2, ... When a
//! subscriber's buffer is full, iceoryx2 overwrites the oldest sample
//! (the stack's publishers never wait for a slow reader), so the loss is
//! silent on the wire; it shows as a jump in the numbers of one publisher.
//! The numbers are kept per publisher port: two publishers of a topic (a
//! restarted driver, a replay beside a simulator) each count from their
//! own start, and interleaving them is not a loss.

/// The last sequence number seen from each recent publisher, and the
/// samples skipped between consecutive ones.
#[derive(Debug, Clone, Default)]
pub struct SequenceGaps<Id> {
    /// (publisher, last sequence number), most recently heard last.
    last: Vec<(Id, u64)>,
    missed: u64,
}

/// Publishers remembered at once; the one heard from longest ago is
/// forgotten first (a topic has one or two publishers in practice, more
/// only when processes come and go).
const PUBLISHERS_KEPT: usize = 16;

impl<Id: Copy + Eq> SequenceGaps<Id> {
    /// Nothing seen yet.
    pub fn new() -> Self {
        SequenceGaps {
            last: Vec::new(),
            missed: 0,
        }
    }

    /// Notes sample `seq` of publisher `id`; returns how many of that
    /// publisher's samples were skipped since the previous one seen. A
    /// number at or below the previous one (the publisher renumbered, as a
    /// replay does when it restarts) is a new start, not a loss.
    pub fn observe(&mut self, id: Id, seq: u64) -> u64 {
        let skipped = match self.last.iter().position(|(p, _)| *p == id) {
            Some(i) => {
                let (_, prev) = self.last.remove(i);
                seq.saturating_sub(prev).saturating_sub(1)
            }
            None => {
                if self.last.len() == PUBLISHERS_KEPT {
                    self.last.remove(0);
                }
                0
            }
        };
        self.last.push((id, seq));
        self.missed += skipped;
        skipped
    }

    /// Samples skipped in total.
    pub fn missed(&self) -> u64 {
        self.missed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jump_in_one_publishers_numbers_is_counted() {
        let mut g = SequenceGaps::new();
        for s in [0, 1, 2, 5, 6] {
            g.observe(1u8, s);
        }
        assert_eq!(g.missed(), 2);
        assert_eq!(g.observe(1, 10), 3);
        assert_eq!(g.missed(), 5);
    }

    #[test]
    fn the_first_sample_heard_is_not_a_loss() {
        // A subscriber that joins late starts at whatever number comes.
        let mut g = SequenceGaps::new();
        assert_eq!(g.observe(7u8, 1000), 0);
        assert_eq!(g.observe(7, 1001), 0);
        assert_eq!(g.missed(), 0);
    }

    #[test]
    fn interleaved_publishers_are_counted_apart() {
        let mut g = SequenceGaps::new();
        for (id, s) in [(1u8, 0), (2, 100), (1, 1), (2, 101), (1, 2), (2, 103)] {
            g.observe(id, s);
        }
        assert_eq!(g.missed(), 1);
    }

    #[test]
    fn renumbering_is_a_new_start() {
        let mut g = SequenceGaps::new();
        for s in [10, 11, 12, 0, 1, 1] {
            g.observe(3u8, s);
        }
        assert_eq!(g.missed(), 0);
    }

    #[test]
    fn a_forgotten_publisher_starts_afresh() {
        let mut g = SequenceGaps::new();
        g.observe(0u8, 0);
        for id in 1..=PUBLISHERS_KEPT as u8 {
            g.observe(id, 0);
        }
        // Publisher 0 was heard from longest ago and forgotten.
        assert_eq!(g.observe(0, 50), 0);
        // The most recent ones are still known.
        assert_eq!(g.observe(PUBLISHERS_KEPT as u8, 2), 1);
    }
}
