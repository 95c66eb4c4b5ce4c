//! What a recording holds, per topic: message count, schema, first and last capture stamp,
//! frame rate, and the frames a device lost (gaps in its sequence numbers) — the figures a user
//! checks first after a scan.

use std::collections::BTreeMap;

use super::Session;
use crate::Nanos;

/// One topic's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicSummary {
    pub topic: String,
    pub schema: String,
    pub messages: usize,
    pub first_log_time: Nanos,
    pub last_log_time: Nanos,
    /// Messages per second of log time (NaN for fewer than two messages).
    pub rate_hz: f64,
    /// Sequence numbers skipped between consecutive messages: frames the device dropped.
    pub sequence_gaps: u64,
    /// Consecutive messages whose sequence did not increase (a device restart, or a writer
    /// that does not count).
    pub sequence_resets: u64,
}

/// One topic's figures gathered a message at a time, in file order: what a streaming reader
/// (`inspect` on an hour-long session) keeps per topic instead of the messages.
#[derive(Clone, Debug, Default)]
pub struct TopicStats {
    messages: usize,
    first: Option<Nanos>,
    last: Option<Nanos>,
    sequence: Option<u32>,
    gaps: u64,
    resets: u64,
}

impl TopicStats {
    pub fn push(&mut self, m: &super::RawMessage) {
        self.messages += 1;
        self.first = Some(self.first.map_or(m.log_time, |t| t.min(m.log_time)));
        self.last = Some(self.last.map_or(m.log_time, |t| t.max(m.log_time)));
        match self.sequence {
            Some(a) if m.sequence > a => self.gaps += (m.sequence - a - 1) as u64,
            Some(_) => self.resets += 1,
            None => {}
        }
        self.sequence = Some(m.sequence);
    }

    pub fn summary(&self, topic: &str, schema: &str) -> TopicSummary {
        let (first, last) = (self.first.unwrap_or(0), self.last.unwrap_or(0));
        let n = self.messages;
        let rate = if n > 1 && last > first { (n - 1) as f64 / ((last - first) as f64 * 1e-9) } else { f64::NAN };
        TopicSummary {
            topic: topic.to_string(),
            schema: schema.to_string(),
            messages: n,
            first_log_time: first,
            last_log_time: last,
            rate_hz: rate,
            sequence_gaps: self.gaps,
            sequence_resets: self.resets,
        }
    }
}

/// Figures for every topic of a session, sorted by topic name.
pub fn summarize(session: &Session) -> Vec<TopicSummary> {
    let mut by_topic: BTreeMap<&str, TopicStats> = BTreeMap::new();
    for c in session.channels.values() {
        by_topic.entry(c.topic.as_str()).or_default();
    }
    for m in &session.messages {
        if let Some(c) = session.channels.get(&m.channel) {
            by_topic.entry(c.topic.as_str()).or_default().push(m);
        }
    }
    by_topic
        .into_iter()
        .map(|(topic, stats)| stats.summary(topic, session.channel_by_topic(topic).map_or("", |c| c.schema_name.as_str())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::msgs::{Header, PoseStamped};
    use super::super::SessionWriter;
    use super::*;

    #[test]
    fn counts_rates_and_dropped_frames() {
        let mut w = SessionWriter::new(std::io::Cursor::new(Vec::new()), "mem").unwrap();
        let pose = nalgebra::Isometry3::identity();
        // 30 Hz with frames 3 and 7 lost.
        for seq in (0..11u32).filter(|s| *s != 3 && *s != 7) {
            let t = 1_000_000_000 + seq as i64 * 33_333_333;
            w.write("/cam", &PoseStamped { header: Header::new(t, "x"), pose }, t, t, Some(seq)).unwrap();
        }
        let bytes = w.finish().unwrap().into_inner();
        let s = Session::read_recovering(&bytes, "mem").session;
        let sum = summarize(&s);
        assert_eq!(sum.len(), 1);
        assert_eq!(sum[0].messages, 9);
        assert_eq!(sum[0].sequence_gaps, 2);
        assert_eq!(sum[0].sequence_resets, 0);
        assert!((sum[0].rate_hz - 8.0 / (10.0 * 0.033333333)).abs() < 1e-3);
        assert_eq!(sum[0].schema, "geometry_msgs/msg/PoseStamped");
    }
}
