//! A borrowed 8-bit grey image: how frames reach algorithms (from a decoder, a shared-memory
//! sample or a file) without being copied. Rows may be padded (`stride >= width`).

/// Why a buffer is not an image of the size it claims.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "std", derive(thiserror::Error))]
pub enum ImageError {
    #[cfg_attr(feature = "std", error("image of {width}x{height}: expected a non-empty size"))]
    Empty { width: u32, height: u32 },
    #[cfg_attr(
        feature = "std",
        error("image of width {width} with a row stride of {stride} bytes: the stride must be at least the width")
    )]
    Stride { width: u32, stride: u32 },
    #[cfg_attr(feature = "std", error("image of {width}x{height} (stride {stride}) needs {needed} bytes, the buffer has {found}"))]
    Size { width: u32, height: u32, stride: u32, needed: usize, found: usize },
}

/// An 8-bit grey image over borrowed bytes.
#[derive(Clone, Copy, Debug)]
pub struct GrayView<'a> {
    pub width: u32,
    pub height: u32,
    pub stride: u32,
    pub data: &'a [u8],
}

impl<'a> GrayView<'a> {
    /// Checks that `data` holds `height` rows of `stride` bytes with `width` pixels each.
    pub fn new(width: u32, height: u32, stride: u32, data: &'a [u8]) -> Result<Self, ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::Empty { width, height });
        }
        if stride < width {
            return Err(ImageError::Stride { width, stride });
        }
        let needed = stride as usize * (height as usize - 1) + width as usize;
        if data.len() < needed {
            return Err(ImageError::Size { width, height, stride, needed, found: data.len() });
        }
        Ok(GrayView { width, height, stride, data })
    }

    /// A packed image (`stride == width`).
    pub fn packed(width: u32, height: u32, data: &'a [u8]) -> Result<Self, ImageError> {
        Self::new(width, height, width, data)
    }

    /// Pixel `(x, y)`; panics outside the image.
    #[inline]
    pub fn at(&self, x: u32, y: u32) -> u8 {
        self.data[y as usize * self.stride as usize + x as usize]
    }

    pub fn row(&self, y: u32) -> &'a [u8] {
        let start = y as usize * self.stride as usize;
        &self.data[start..start + self.width as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_checked() {
        let buf = [0u8; 12];
        assert!(GrayView::packed(4, 3, &buf).is_ok());
        assert_eq!(GrayView::packed(4, 4, &buf).unwrap_err(), ImageError::Size { width: 4, height: 4, stride: 4, needed: 16, found: 12 });
        assert_eq!(GrayView::new(4, 2, 3, &buf).unwrap_err(), ImageError::Stride { width: 4, stride: 3 });
        assert_eq!(GrayView::packed(0, 2, &buf).unwrap_err(), ImageError::Empty { width: 0, height: 2 });
        // The last row needs no padding.
        let v = GrayView::new(3, 2, 8, &buf[..11]).unwrap();
        assert_eq!(v.row(1).len(), 3);
    }
}
