//! MJPEG frames to luma, written where the caller says: straight into a shared-memory sample.
//! The decoder is OpenCV's (libjpeg), asked for grayscale, so it stops at the Y plane and never
//! converts colour; the same decoder `process` reads recordings with, so the pixels are the same.

use opencv::core::Mat;
use opencv::prelude::*;

/// Why a frame could not be decoded.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum JpegError {
    #[error("not a baseline or progressive JPEG (no SOF marker before the scan)")]
    NoFrameHeader,
    #[error("JPEG is {width}x{height}, the output holds {expected_width}x{expected_height}")]
    WrongSize { width: u32, height: u32, expected_width: u32, expected_height: u32 },
    #[error("JPEG decode failed: {0}")]
    Decode(String),
}

/// Width and height from the frame header (SOF0..SOF15 except DHT/JPG/DAC), without decoding.
pub fn dimensions(jpeg: &[u8]) -> Result<(u32, u32), JpegError> {
    let mut i = 2;
    if jpeg.get(..2) != Some(&[0xFF, 0xD8]) {
        return Err(JpegError::NoFrameHeader);
    }
    while i + 4 <= jpeg.len() {
        if jpeg[i] != 0xFF {
            return Err(JpegError::NoFrameHeader);
        }
        let marker = jpeg[i + 1];
        if marker == 0xFF {
            i += 1;
            continue;
        }
        let len = u16::from_be_bytes([jpeg[i + 2], jpeg[i + 3]]) as usize;
        let is_sof = (0xC0..=0xCF).contains(&marker) && ![0xC4, 0xC8, 0xCC].contains(&marker);
        if is_sof {
            let b = jpeg.get(i + 5..i + 9).ok_or(JpegError::NoFrameHeader)?;
            let height = u16::from_be_bytes([b[0], b[1]]) as u32;
            let width = u16::from_be_bytes([b[2], b[3]]) as u32;
            return Ok((width, height));
        }
        if marker == 0xDA {
            break;
        }
        i += 2 + len;
    }
    Err(JpegError::NoFrameHeader)
}

/// Decodes `jpeg`'s luma into `out` (`width * height` bytes, rows packed).
pub fn decode_luma_into(jpeg: &[u8], width: u32, height: u32, out: &mut [u8]) -> Result<(), JpegError> {
    let (w, h) = dimensions(jpeg)?;
    if (w, h) != (width, height) || out.len() != (width * height) as usize {
        return Err(JpegError::WrongSize { width: w, height: h, expected_width: width, expected_height: height });
    }
    let e = |e: opencv::Error| JpegError::Decode(e.message);
    let input = Mat::from_slice(jpeg).map_err(e)?;
    let target = out.as_ptr();
    let mut dst = Mat::new_rows_cols_with_data_mut(height as i32, width as i32, out).map_err(e)?;
    let decoded = opencv::imgcodecs::imdecode_to(&input, opencv::imgcodecs::IMREAD_GRAYSCALE, &mut dst).map_err(e)?;
    // The decoder writes into a matching destination in place; anything else is not what we asked.
    if decoded.empty() || dst.data() != target || dst.rows() != height as i32 || dst.cols() != width as i32 {
        return Err(JpegError::Decode("the decoder did not write into the given buffer".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, Vector, CV_8UC3};

    fn encoded(width: i32, height: i32) -> Vec<u8> {
        let mut img = Mat::new_rows_cols_with_default(height, width, CV_8UC3, Scalar::new(40.0, 120.0, 200.0, 0.0)).unwrap();
        opencv::imgproc::circle(&mut img, opencv::core::Point::new(20, 15), 9, Scalar::all(250.0), -1, opencv::imgproc::LINE_8, 0).unwrap();
        let mut buf = Vector::<u8>::new();
        opencv::imgcodecs::imencode(".jpg", &img, &mut buf, &Vector::new()).unwrap();
        buf.to_vec()
    }

    #[test]
    fn luma_in_place_equals_opencv_grayscale_decode() {
        let jpeg = encoded(64, 48);
        assert_eq!(dimensions(&jpeg).unwrap(), (64, 48));
        let mut out = vec![0u8; 64 * 48];
        decode_luma_into(&jpeg, 64, 48, &mut out).unwrap();
        let reference = opencv::imgcodecs::imdecode(&Vector::from_slice(&jpeg), opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
        assert_eq!(out, reference.data_bytes().unwrap());
    }

    #[test]
    fn wrong_size_and_garbage_are_errors() {
        let jpeg = encoded(64, 48);
        let mut out = vec![0u8; 32 * 48];
        assert!(matches!(decode_luma_into(&jpeg, 32, 48, &mut out), Err(JpegError::WrongSize { width: 64, .. })));
        assert_eq!(dimensions(b"not a jpeg"), Err(JpegError::NoFrameHeader));
        let mut cut = jpeg.clone();
        cut.truncate(40);
        assert!(decode_luma_into(&cut, 64, 48, &mut vec![0; 64 * 48]).is_err());
    }
}
