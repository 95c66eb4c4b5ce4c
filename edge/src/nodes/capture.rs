//! The capture node of one V4L2 device: the driver's mmap buffers into the device's frame stream,
//! each frame written once into shared memory. A camera's MJPEG goes out as sent (for the
//! recorder) and its luma is decoded straight into the grey sample; YUYV gives its Y bytes, GREY
//! is taken as it is. The grabber's frame is cropped to the B-mode rectangle and made grey on the
//! way in (resized when the calibration's output size differs from the rectangle).
//!
//! Stamps come from the buffer (CLOCK_MONOTONIC), brought to the start of exposure as the buffer
//! flags say, minus the calibrated latency. Gaps in the buffer sequence are counted as frames the
//! device dropped. A device that fails or vanishes is reopened with backoff, logged, never fatal.
//!
//! The frame rate is the mode the driver applied (its frame interval after `set_params`),
//! logged and reported with the rate the frames actually come at, measured from their stamps
//! ([`FrameRateMeter`], as every node downstream measures it; see [`crate::capture`]).

use std::path::PathBuf;
use std::time::Duration;

use opencv::core::{Mat, Size};
use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::Nanos;
use v4l::io::traits::CaptureStream;

use super::{NodeError, Stop};
use crate::bus::{monotonic_ns, node, BusQos, FrameHeader, FramePublisher, Stream, FLAG_UNREADABLE, FORMAT_GREY, FORMAT_MJPEG};
use crate::capture::{check_applied, choose_mode, exposure_start_ns, CaptureError, FrameRateMeter, Mode, Role, SequenceGaps, V4l2Device};
use crate::jpeg;

/// Which device feeds which stream.
#[derive(Clone, Debug)]
pub struct CaptureConfig {
    pub device: PathBuf,
    pub stream: Stream,
}

/// What a capture node did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CaptureReport {
    pub device: String,
    pub mode: String,
    /// The frame rate of the mode the driver applied, and the one measured from the stamps.
    pub negotiated_fps: f64,
    pub measured_fps: f64,
    pub frames: u64,
    pub device_dropped: u64,
    pub unreadable: u64,
    pub reopened: u64,
}

/// How a raw buffer becomes the grey frame.
#[derive(Clone, Copy, Debug)]
pub struct Conversion {
    pub fourcc: [u8; 4],
    pub width: u32,
    pub height: u32,
    /// The rectangle taken (x, y, w, h) and the size it is brought to.
    pub crop: (u32, u32, u32, u32),
    pub output: (u32, u32),
}

/// The grey output of one raw buffer, written into `out` (`output` size, packed); returns
/// [`FLAG_UNREADABLE`] when the buffer holds no frame of the expected format.
pub fn to_grey(c: &Conversion, raw: &[u8], out: &mut [u8]) -> u32 {
    let (cx, cy, cw, ch) = c.crop;
    let full = (cx, cy, cw, ch) == (0, 0, c.width, c.height) && c.output == (c.width, c.height);
    let luma_at = |plane: &dyn Fn(usize) -> u8, out: &mut [u8]| {
        for (r, row) in out.chunks_exact_mut(cw as usize).enumerate() {
            for (k, px) in row.iter_mut().enumerate() {
                *px = plane((cy as usize + r) * c.width as usize + cx as usize + k);
            }
        }
    };
    let resized = c.output != (cw, ch);
    let mut cropped = if resized { vec![0u8; (cw * ch) as usize] } else { Vec::new() };
    {
        let target: &mut [u8] = if resized { &mut cropped } else { out };
        match &c.fourcc {
            b"GREY" if raw.len() >= (c.width * c.height) as usize => luma_at(&|i| raw[i], target),
            b"YUYV" if raw.len() >= (2 * c.width * c.height) as usize => luma_at(&|i| raw[2 * i], target),
            b"MJPG" if full => {
                if jpeg::decode_luma_into(raw, c.width, c.height, target).is_err() {
                    return FLAG_UNREADABLE;
                }
            }
            b"MJPG" => {
                let mut whole = vec![0u8; (c.width * c.height) as usize];
                if jpeg::decode_luma_into(raw, c.width, c.height, &mut whole).is_err() {
                    return FLAG_UNREADABLE;
                }
                luma_at(&|i| whole[i], target);
            }
            _ => return FLAG_UNREADABLE,
        }
    }
    if resized {
        let ok = (|| -> opencv::Result<()> {
            let src = Mat::new_rows_cols_with_data(ch as i32, cw as i32, &cropped)?;
            let mut dst = Mat::new_rows_cols_with_data_mut(c.output.1 as i32, c.output.0 as i32, out)?;
            opencv::imgproc::resize(&src, &mut dst, Size::new(c.output.0 as i32, c.output.1 as i32), 0.0, 0.0, opencv::imgproc::INTER_AREA)
        })();
        if ok.is_err() {
            return FLAG_UNREADABLE;
        }
    }
    0
}

fn stream_once(
    config: &CaptureConfig,
    cal: &Calibration,
    publishers: &mut (FramePublisher, Option<FramePublisher>),
    report: &mut CaptureReport,
    stop: &Stop,
) -> Result<(), CaptureError> {
    let name = config.device.display().to_string();
    let device = V4l2Device::open(&config.device)?;
    let (role, calibrated, latency, readout, exposure) = match config.stream {
        Stream::Us => (
            Role::Grabber,
            ("ultrasound.grabber_width/height", cal.ultrasound.grabber_width, cal.ultrasound.grabber_height),
            cal.latency_ns.us,
            0,
            0,
        ),
        s => {
            let (key, c, l) = if s == Stream::CamLeft {
                ("cameras.left.width/height", &cal.cameras["left"], cal.latency_ns.cam_left)
            } else {
                ("cameras.right.width/height", &cal.cameras["right"], cal.latency_ns.cam_right)
            };
            (Role::Camera, (key, c.width, c.height), l, c.line_time_ns * c.height as i64, c.exposure_ns)
        }
    };
    let mode: Mode = choose_mode(&name, role, &device.modes()?)?;
    let applied = device.apply(&mode)?;
    check_applied(&name, &mode, &applied, Some(calibrated))?;
    report.mode = applied.to_string();
    report.negotiated_fps = applied.fps;
    let conversion = match config.stream {
        Stream::Us => {
            let u = &cal.ultrasound;
            Conversion {
                fourcc: applied.fourcc,
                width: applied.width,
                height: applied.height,
                crop: (u.crop.x, u.crop.y, u.crop.width, u.crop.height),
                output: (u.output_width, u.output_height),
            }
        }
        _ => Conversion {
            fourcc: applied.fourcc,
            width: applied.width,
            height: applied.height,
            crop: (0, 0, applied.width, applied.height),
            output: (applied.width, applied.height),
        },
    };
    tracing::info!(device = %name, mode = %applied, "streaming");
    let mut stream = device.mmap_stream(4)?;
    // A device that stops delivering is as good as gone: it is reopened.
    stream.set_timeout(Duration::from_secs(2));
    let mut gaps = SequenceGaps::default();
    let mut rate = FrameRateMeter::new(FrameRateMeter::INTERVALS);
    while !stop.requested() {
        let (raw, meta) = stream.next().map_err(|source| CaptureError::Io { device: name.clone(), source })?;
        let raw = &raw[..(meta.bytesused as usize).min(raw.len())];
        let device_ns: Nanos = meta.timestamp.sec * 1_000_000_000 + meta.timestamp.usec * 1_000;
        let header = FrameHeader {
            device_sequence: meta.sequence as u64,
            capture_ns: exposure_start_ns(device_ns, meta.flags.bits(), readout, exposure) - latency,
            device_ns,
            arrival_ns: monotonic_ns(),
            width: conversion.output.0,
            height: conversion.output.1,
            stride: conversion.output.0,
            pixel_format: FORMAT_GREY,
            ..Default::default()
        };
        report.device_dropped += gaps.observe(meta.sequence);
        if rate.fps().is_none() {
            if let Some(fps) = rate.observe(meta.sequence as u64, device_ns) {
                report.measured_fps = fps;
                if (report.measured_fps - applied.fps).abs() > 0.1 * applied.fps {
                    tracing::warn!(device = %name, negotiated = applied.fps, measured = report.measured_fps, "frames come at another rate than the mode's");
                } else {
                    tracing::info!(device = %name, fps = report.measured_fps, "frame rate");
                }
            }
        }
        let bus = |e: crate::bus::BusError| CaptureError::Io { device: name.clone(), source: std::io::Error::other(e.to_string()) };
        if let (Some(mjpeg), b"MJPG") = (&mut publishers.1, &conversion.fourcc) {
            mjpeg.publish(FrameHeader { pixel_format: FORMAT_MJPEG, width: 0, height: 0, stride: 0, ..header }, raw).map_err(bus)?;
        }
        let len = (conversion.output.0 * conversion.output.1) as usize;
        let mut unreadable = false;
        publishers
            .0
            .publish_with(header, len, |out| {
                let f = to_grey(&conversion, raw, out);
                unreadable = f != 0;
                f
            })
            .map_err(bus)?;
        report.frames += 1;
        report.unreadable += unreadable as u64;
    }
    Ok(())
}

/// Captures until `stop`, reopening the device whenever it fails.
pub fn run(config: &CaptureConfig, cal: &Calibration, qos: &BusQos, stop: &Stop) -> Result<CaptureReport, NodeError> {
    let node = node(&format!("sonotrack-capture-{}", config.stream.service_name().trim_start_matches("sonotrack/")))?;
    let mut publishers = (
        FramePublisher::create(&node, config.stream, qos)?,
        config.stream.mjpeg().map(|m| FramePublisher::create(&node, m, qos)).transpose()?,
    );
    let mut report = CaptureReport { device: config.device.display().to_string(), ..Default::default() };
    let mut backoff = Duration::from_millis(250);
    while !stop.requested() {
        match stream_once(config, cal, &mut publishers, &mut report, stop) {
            Ok(()) => break,
            Err(e) => {
                tracing::error!(error = %e, retry_in_ms = backoff.as_millis() as u64, "capture failed; reopening");
                report.reopened += 1;
                let until = std::time::Instant::now() + backoff;
                while std::time::Instant::now() < until && !stop.requested() {
                    std::thread::sleep(Duration::from_millis(20));
                }
                backoff = (backoff * 2).min(Duration::from_secs(4));
            }
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yuyv_and_grey_give_their_luma_cropped() {
        // 4x2 YUYV: Y at even bytes.
        let yuyv: Vec<u8> = (0..16).map(|i| if i % 2 == 0 { i as u8 * 10 } else { 128 }).collect();
        let c = Conversion { fourcc: *b"YUYV", width: 4, height: 2, crop: (1, 0, 2, 2), output: (2, 2) };
        let mut out = [0u8; 4];
        assert_eq!(to_grey(&c, &yuyv, &mut out), 0);
        assert_eq!(out, [20, 40, 100, 120]);
        let grey: Vec<u8> = (0..8).collect();
        let c = Conversion { fourcc: *b"GREY", width: 4, height: 2, crop: (0, 0, 4, 2), output: (4, 2) };
        let mut out = [0u8; 8];
        assert_eq!(to_grey(&c, &grey, &mut out), 0);
        assert_eq!(out.to_vec(), grey);
    }

    #[test]
    fn a_short_buffer_or_another_format_is_unreadable_not_garbage() {
        let c = Conversion { fourcc: *b"YUYV", width: 4, height: 2, crop: (0, 0, 4, 2), output: (4, 2) };
        assert_eq!(to_grey(&c, &[0; 10], &mut [0; 8]), FLAG_UNREADABLE);
        let c = Conversion { fourcc: *b"H264", ..c };
        assert_eq!(to_grey(&c, &[0; 16], &mut [0; 8]), FLAG_UNREADABLE);
        let c = Conversion { fourcc: *b"MJPG", ..c };
        assert_eq!(to_grey(&c, b"\xff\xd8garbage", &mut [0; 8]), FLAG_UNREADABLE);
    }

    #[test]
    fn a_crop_is_resized_to_the_output() {
        let grey = vec![100u8; 8 * 4];
        let c = Conversion { fourcc: *b"GREY", width: 8, height: 4, crop: (0, 0, 8, 4), output: (4, 2) };
        let mut out = [0u8; 8];
        assert_eq!(to_grey(&c, &grey, &mut out), 0);
        assert_eq!(out, [100; 8]);
    }
}
