//! The serial pose link: the fused US image pose out, the probe holder's events in, over a serial
//! port (a USB CDC-ACM microcontroller, a UART) in the framing of [`sonotrack_shared::wire`].
//!
//! [`SerialLink`] works over anything that reads and writes bytes: a port opened with
//! [`open_port`], or in tests one end of a pseudo-terminal pair. Reads never block for longer than
//! the port's timeout; damaged frames are counted in [`SerialLink::stats`], never passed on.

use std::io::{ErrorKind, Read, Write};
use std::path::Path;
use std::time::Duration;

use sonotrack_shared::wire::{encode, FrameDecoder, HolderEvent, ImagePose, LinkStats, Message};

/// A serial link that failed.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("serial port {port}: {source}")]
    Open { port: String, source: serialport::Error },
    #[error("serial port {port}: {source}")]
    Io { port: String, source: std::io::Error },
}

impl LinkError {
    /// A write that did not finish within the port's time-out (the other end is not reading):
    /// the frame is lost, the link is not.
    pub fn is_write_timeout(&self) -> bool {
        matches!(self, LinkError::Io { source, .. } if matches!(source.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock))
    }
}

/// Opens `path` at `baud`, 8N1, with reads that return after `timeout` when no byte comes.
pub fn open_port(path: &Path, baud: u32, timeout: Duration) -> Result<Box<dyn serialport::SerialPort>, LinkError> {
    serialport::new(path.to_string_lossy(), baud)
        .timeout(timeout)
        .open()
        .map_err(|source| LinkError::Open { port: path.display().to_string(), source })
}

/// One end of the pose link.
pub struct SerialLink<P: Read + Write> {
    port: P,
    name: String,
    decoder: FrameDecoder,
    buf: [u8; 256],
}

impl<P: Read + Write> SerialLink<P> {
    /// `name` is the port's path, for errors.
    pub fn new(port: P, name: impl Into<String>) -> Self {
        SerialLink { port, name: name.into(), decoder: FrameDecoder::new(), buf: [0; 256] }
    }

    fn io(&self, source: std::io::Error) -> LinkError {
        LinkError::Io { port: self.name.clone(), source }
    }

    /// Sends one message.
    pub fn send(&mut self, message: &Message) -> Result<(), LinkError> {
        let frame = encode(message);
        self.port.write_all(&frame).and_then(|_| self.port.flush()).map_err(|e| self.io(e))
    }

    /// Sends the pose of one US frame.
    pub fn send_pose(&mut self, pose: &ImagePose) -> Result<(), LinkError> {
        self.send(&Message::ImagePose(*pose))
    }

    /// The messages that have arrived (reading until the port has nothing more within its
    /// timeout). A port that fails (unplugged) is an error naming it.
    pub fn receive(&mut self) -> Result<Vec<Message>, LinkError> {
        let mut out = Vec::new();
        loop {
            let n = match self.port.read(&mut self.buf) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted) => break,
                Err(e) => return Err(self.io(e)),
            };
            for &b in &self.buf[..n] {
                if let Some(Ok(m)) = self.decoder.push(b) {
                    out.push(m);
                }
            }
        }
        Ok(out)
    }

    /// The holder events among what has arrived.
    pub fn events(&mut self) -> Result<Vec<HolderEvent>, LinkError> {
        Ok(self
            .receive()?
            .into_iter()
            .filter_map(|m| match m {
                Message::HolderEvent(e) => Some(e),
                Message::ImagePose(_) | Message::NodeRestarted(_) => None,
            })
            .collect())
    }

    /// What the decoder has counted since the link opened.
    pub fn stats(&self) -> LinkStats {
        self.decoder.stats
    }

    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }
}
