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

/// Figures for every topic of a session, sorted by topic name.
pub fn summarize(session: &Session) -> Vec<TopicSummary> {
    let mut by_topic: BTreeMap<&str, Vec<&super::RawMessage>> = BTreeMap::new();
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
        .map(|(topic, msgs)| {
            let schema = session.channel_by_topic(topic).map(|c| c.schema_name.clone()).unwrap_or_default();
            let first = msgs.iter().map(|m| m.log_time).min().unwrap_or(0);
            let last = msgs.iter().map(|m| m.log_time).max().unwrap_or(0);
            let rate = if msgs.len() > 1 && last > first { (msgs.len() - 1) as f64 / ((last - first) as f64 * 1e-9) } else { f64::NAN };
            let (mut gaps, mut resets) = (0u64, 0u64);
            for w in msgs.windows(2) {
                let (a, b) = (w[0].sequence, w[1].sequence);
                if b > a {
                    gaps += (b - a - 1) as u64;
                } else {
                    resets += 1;
                }
            }
            TopicSummary {
                topic: topic.to_string(),
                schema,
                messages: msgs.len(),
                first_log_time: first,
                last_log_time: last,
                rate_hz: rate,
                sequence_gaps: gaps,
                sequence_resets: resets,
            }
        })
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
